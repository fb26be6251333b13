// furrow — adaptive activity against all grains, from one state: runs the paper scene's cached mound
// state (bench-cache/paper_plow.state, bench/paper_scene.h) for T time units with numerics.activity =
// MODE and prints the means of F_L, F_D and the plowed mass (area and momentum methods) over the run,
// with block-average errors (the analysis library), the mean awake fraction, the ledger's residual and
// the wall time.   furrow_activity_accuracy STATE_FILE TIME THREADS all|adaptive [blocks] [SCENE.toml]
// With SCENE.toml the state is that scene's (a run folder's checkpoint_G.state) instead of the paper
// scene's. Run both modes from the same state; bench/RESULTS.md ("Adaptive activity") records the comparison.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bed_file.h"
#include "furrow/analysis/statistics.h"
#include "furrow/world.h"
#include "paper_scene.h"
#include "scene_file.h"

int main(int argc, char** argv) {
    if (argc < 5) {
        std::fprintf(stderr, "usage: %s STATE_FILE TIME THREADS all|adaptive [blocks] [SCENE.toml]\n", argv[0]);
        return 2;
    }
    const furrow::State start = furrow::loadState(argv[1]);
    const double duration = std::atof(argv[2]);
    const std::string mode = argv[4];
    const int blocks = argc > 5 ? std::atoi(argv[5]) : 10;
    if (duration <= 0 || (mode != "all" && mode != "adaptive")) {
        std::fprintf(stderr, "TIME must be > 0 and the mode all or adaptive\n");
        return 2;
    }
    furrow::SceneParams scene = furrow::bench::paperScene();
    int every = 50;  // as paper.toml's run.sample_interval
    if (argc > 6) {
        const furrow::Scene file = furrow::loadSceneFile(argv[6]);
        scene = file.params;
        every = static_cast<int>(file.run.sampleInterval);
    }
    scene.numerics.threads = std::atoi(argv[3]);
    scene.numerics.activity = mode == "adaptive" ? furrow::ActivityMode::adaptive : furrow::ActivityMode::all;
    scene.plow.enabled = start.plowDiskCount > 0;
    furrow::bench::applyActivityOverrides(scene.numerics);  // FURROW_SLEEP_SPEED and the others
    furrow::World world(scene);
    world.restoreState(start);
    const auto steps = static_cast<long>(duration / world.model().timeStep);
    std::vector<double> lift, drag, massArea, massMomentum, awake;
    const auto begin = std::chrono::steady_clock::now();
    for (long done = 0; done < steps; done += every) {
        world.step(every);
        const auto& o = world.observables();
        lift.push_back(o.liftForce);
        drag.push_back(o.dragForce);
        massArea.push_back(o.plowedMassArea);
        massMomentum.push_back(o.plowedMassMomentum);
        awake.push_back(o.awakeFraction);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    if (std::getenv("FURROW_AWAKE_HISTOGRAM")) {  // where the awake grains are: 10 d columns from the tip
        const auto& s = world.state();
        std::vector<int> awakeIn(50, 0), all(50, 0), fast1(50, 0), fast2(50, 0), fast3(50, 0);
        for (int i = 0; i < s.grainCount; ++i) {
            double ahead = s.x[i] - s.plow.tipX;
            ahead -= 500.0 * std::floor(ahead / 500.0);
            const int bin = std::min(49, static_cast<int>(ahead / 10.0));
            ++all[bin];
            if (!s.quietSteps.empty() && s.quietSteps[i] != furrow::kAsleep) ++awakeIn[bin];
            const double v = std::sqrt(s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.radius[i] * s.spin[i] * s.radius[i] * s.spin[i]);
            fast1[bin] += v > 0.02;
            fast2[bin] += v > 0.05;
            fast3[bin] += v > 0.1;
        }
        for (int b = 0; b < 50; ++b)
            std::fprintf(stderr, "%4d awake %5d/%5d  v>0.02 %5d v>0.05 %5d v>0.1 %5d\n", b * 10, awakeIn[b], all[b], fast1[b], fast2[b], fast3[b]);
    }
    auto print = [&](const char* name, const std::vector<double>& values, bool last) {
        const auto b = furrow::blockAverage(values, blocks);
        std::printf("\"%s\": {\"mean\": %.6g, \"error\": %.3g}%s", name, b.mean, b.error, last ? "" : ", ");
    };
    const auto& o = world.observables();
    std::printf("{\"mode\": \"%s\", \"sleep_speed\": %g, \"sleep_time\": %g, \"wake_speed\": %g, \"wake_distance\": %g, ",
                mode.c_str(), scene.numerics.sleepSpeed, scene.numerics.sleepTime, scene.numerics.wakeSpeed,
                scene.numerics.wakeDistance);
    std::printf("\"wake_acceleration\": %g, ", scene.numerics.wakeAcceleration);
    std::printf("\"time\": %.1f, \"steps\": %ld, \"threads\": %d, \"wall_seconds\": %.1f, ", duration, steps,
                scene.numerics.threads, seconds);
    print("lift_force", lift, false);
    print("drag_force", drag, false);
    print("plowed_mass_area", massArea, false);
    print("plowed_mass_momentum", massMomentum, false);
    print("awake_fraction", awake, false);
    std::printf("\"awake_fraction_last\": %.4g, ", o.awakeFraction);
    std::printf("\"energy_residual\": %.4g, \"injected_work\": %.4g, \"sleep_dissipation\": %.4g}\n", o.energyResidual,
                o.injectedWork, o.sleepDissipation);
    return 0;
}
