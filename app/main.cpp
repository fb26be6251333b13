// furrow — command-line entry. Until the app and scene files exist, the main job is a headless run
// of the small default plow scene that prints lift, drag and plowed mass as it goes.
#include <chrono>
#include <cstdio>
#include <exception>

#include "furrow/world.h"

int main() {
    try {
        furrow::SceneParams scene;
        scene.name = "default";
        scene.grains.count = 1200;
        scene.domain.length = 60;
        scene.plow.bladeLength = 10;
        scene.plow.tipDepth = 3;
        scene.numerics.threads = 2; scene.numerics.maxOverlapFraction = 1.0;
        furrow::World world(scene);
        std::printf("furrow: preparing a bed of %d grains (L = %g d)\n", scene.grains.count, scene.domain.length);
        auto t0 = std::chrono::steady_clock::now();
        world.prepareBed();
        world.placePlow();
        std::printf("bed surface %.2f d, packing fraction %.3f, dt/tau %.3g\n", world.state().bedSurfaceHeight,
                    world.state().bedPackingFraction, scene.numerics.timeStepOverTau);
        std::printf("%8s %8s %8s %8s %9s %9s %9s %7s\n", "t", "tipY", "lift", "drag", "M_area", "M_mom", "M_geo", "l");
        const double total = 60.0;
        const auto stepsPerReport = static_cast<long>(1.0 / world.model().timeStep);
        while (world.state().time < total) {
            world.step(stepsPerReport);
            const auto& o = world.observables();
            std::printf("%8.2f %8.2f %8.2f %8.2f %9.2f %9.2f %9.2f %7.2f %6.3f %8.3g\n", o.time, o.plowTipY, o.liftForce,
                        o.dragForce, o.plowedMassArea, o.plowedMassMomentum, o.plowedMassGeometric, o.contactLength, o.maxOverlapFraction, o.energyResidual);
            std::fflush(stdout);
        }
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("done in %.1f s; energy residual %.3g of injected work %.3g\n", seconds,
                    world.observables().energyResidual, world.observables().injectedWork);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "furrow: %s\n", e.what());
        return 1;
    }
}
