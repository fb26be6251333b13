// furrow — bed preparation: a floor, grains dropped from random positions and velocities, settled.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include "furrow/contact_law.h"
#include "world_impl.h"

namespace furrow {

namespace {

/// Uniform double in [0, 1) from the top 53 bits: the same sequence on every platform.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

}  // namespace

void World::prepareBed(const ProgressFn& progress) {
    auto& impl = *impl_;
    auto& state = impl.state;
    const auto& scene = impl.model.scene;
    const double length = scene.domain.length;
    const double p = scene.grains.polydispersity;
    std::mt19937_64 rng(scene.preparation.seed);
    auto randomRadius = [&] { return 0.5 * (1.0 - p + 2.0 * p * uniform01(rng)); };

    // Floor: frozen grains of the same size distribution, centred on y = 0, spread evenly over L.
    std::vector<double> floorRadius;
    if (scene.domain.floor == FloorKind::frozenGrains) {
        double used = 0;
        while (used < length) {
            floorRadius.push_back(randomRadius());
            used += 2 * floorRadius.back();
        }
    }
    const bool explicitGrains = !scene.grains.explicitGrains.empty();
    state = State{};
    state.grainCount = explicitGrains ? static_cast<int>(scene.grains.explicitGrains.size()) : scene.grains.count;
    state.floorCount = static_cast<int>(floorRadius.size());
    state.plowDiskCount = 0;
    state.avalancheAngle = scene.measurement.defaultAvalancheAngle;
    impl.resizeBodies();
    {
        double sumDiameter = 0;
        for (double r : floorRadius) sumDiameter += 2 * r;
        const double scale = length / std::max(sumDiameter, 1e-12);
        double cursor = 0;
        for (int k = 0; k < state.floorCount; ++k) {
            const int b = state.grainCount + k;
            state.radius[b] = floorRadius[k];
            state.x[b] = (cursor + floorRadius[k]) * scale;
            state.y[b] = 0.0;
            cursor += 2 * floorRadius[k];
        }
    }
    const double floorTop = scene.domain.floor == FloorKind::frozenGrains ? 0.5 * (1 + p) : 0.0;

    if (explicitGrains) {
        for (int i = 0; i < state.grainCount; ++i) {
            const auto& g = scene.grains.explicitGrains[i];
            state.x[i] = g.x;
            state.y[i] = g.y;
            state.radius[i] = g.radius;
            state.vx[i] = g.vx;
            state.vy[i] = g.vy;
            state.spin[i] = g.spin;
            state.grainId[i] = i;
        }
        // Overlapping explicit grains would start with a violent force: refuse them.
        for (int i = 0; i < state.grainCount; ++i)
            for (int j = i + 1; j < state.grainCount; ++j) {
                double dx = state.x[i] - state.x[j];
                dx -= length * std::nearbyint(dx / length);
                const double dy = state.y[i] - state.y[j];
                const double reach = state.radius[i] + state.radius[j];
                if (dx * dx + dy * dy < reach * reach * (1 - 1e-9)) {
                    const auto& grain = scene.grains.explicitGrains[static_cast<size_t>(j)];
                    std::ostringstream subject, rule;
                    subject << "grains.explicitGrains[" << j << "].x = " << grain.x;
                    rule << "listed grain " << j << " overlaps listed grain " << i << " by "
                         << reach - std::sqrt(dx * dx + dy * dy) << " d: move them apart";
                    throw ParameterError(ParamField::ofGrain(scene, j, grain.x), subject.str(), rule.str());
                }
            }
        // So would a grain that overlaps the flat wall (y = 0) by more than it sinks resting on it.
        if (scene.domain.floor == FloorKind::flatWall)
            for (int i = 0; i < state.grainCount; ++i)
                if (state.y[i] < state.radius[i] * 0.99) {  // 1 %: a grain resting under its weight sinks ~1e-4 r
                    std::ostringstream subject, rule;
                    subject << "grains.explicitGrains[" << i << "].y = " << state.y[i];
                    rule << "the grain overlaps the flat wall by " << state.radius[i] - state.y[i]
                         << " d; raise y to at least its radius " << state.radius[i];
                    throw ParameterError(ParamField::ofGrain(scene, i, scene.grains.explicitGrains[static_cast<size_t>(i)].y),
                                         subject.str(), rule.str());
                }
        impl.deriveGrainConstants();
        impl.computeForces();
        state.bedSurfaceHeight = impl.measureSurfaceHeight();
        resetLedger();
        return;
    }

    // Random grains on a loose jittered lattice (no overlaps), with random velocities.
    for (int i = 0; i < state.grainCount; ++i) state.radius[i] = randomRadius();
    const double meanArea = std::numbers::pi / 4.0 * (1.0 + p * p / 3.0);
    const double pitch = std::max(std::sqrt(meanArea / scene.preparation.dropPackingFraction), 1.05 * (1 + p));
    const int columns = std::max(1, static_cast<int>(std::floor(length / pitch)));
    const double pitchX = length / columns;
    for (int i = 0; i < state.grainCount; ++i) {
        const int row = i / columns, column = i % columns;
        const double r = state.radius[i];
        const double freeX = std::max(0.0, pitchX - 2 * r), freeY = std::max(0.0, pitch - 2 * r);
        state.x[i] = column * pitchX + r + freeX * uniform01(rng);
        state.y[i] = floorTop + row * pitch + r + freeY * uniform01(rng) + 0.05;
        const double angle = 2 * std::numbers::pi * uniform01(rng);
        const double speed = scene.preparation.dropSpeed * uniform01(rng);
        state.vx[i] = speed * std::cos(angle);
        state.vy[i] = speed * std::sin(angle);
        state.spin[i] = 0.0;
        state.grainId[i] = i;
    }
    impl.deriveGrainConstants();
    impl.computeForces();

    // Settle: run until the mean kinetic energy per grain is below the threshold (after the fall).
    const double rows = std::ceil(static_cast<double>(state.grainCount) / columns);
    const double fallTime = scene.domain.gravity > 0 ? std::sqrt(2.0 * rows * pitch / scene.domain.gravity) : 0.0;
    const double threshold = scene.preparation.settledKineticEnergy;
    const std::int64_t checkEvery = 200;
    for (;;) {
        step(checkEvery);
        const auto& o = impl.observables;
        const double perGrain = (o.translationalKinetic + o.rotationalKinetic) / state.grainCount;
        const bool fallen = state.time > fallTime;
        if (progress) {
            std::ostringstream status;
            status << "settling: t = " << state.time << ", kinetic energy per grain " << perGrain << " (target "
                   << threshold << ")";
            const double fraction = fallen ? std::clamp(std::log(perGrain) / std::log(threshold), 0.0, 1.0)
                                           : 0.5 * state.time / fallTime;
            progress(std::clamp(fraction, 0.0, 1.0), status.str());
        }
        if (fallen && perGrain < threshold) break;
        if (state.time > scene.preparation.maxSettleTime) {
            const ParamField field = ParamField::of(scene, scene.preparation.maxSettleTime);
            std::ostringstream subject, rule;
            subject << "preparation.maxSettleTime = " << scene.preparation.maxSettleTime;
            if (!fallen) {
                rule << "is shorter than the time the grains take to fall onto the bed (" << fallTime << "): raise it";
                throw ParameterError(field, subject.str(), rule.str());
            }
            rule << "the bed did not settle within this time (kinetic energy per grain " << perGrain << " > " << threshold
                 << "): raise it, or the settled kinetic energy";
            throw ParameterError(field, subject.str(), rule.str());
        }
    }
    // The prepared bed is the new origin of time.
    state.time = 0;
    state.step = 0;
    state.bedSurfaceHeight = impl.measureSurfaceHeight();
    state.bedPackingFraction = impl.measurePackingFraction(state.bedSurfaceHeight);
    resetLedger();
}

double World::Impl::measureSurfaceHeight() const {
    // Median over columns of width 1 d of the highest grain top: robust to a few loose grains.
    const double length = model.scene.domain.length;
    const int columns = std::max(1, static_cast<int>(std::floor(length)));
    std::vector<double> top(static_cast<size_t>(columns), -1e300);
    bool any = false;
    for (int i = 0; i < state.grainCount; ++i) {
        double x = state.x[i] - length * std::floor(state.x[i] / length);
        const int c = std::min(columns - 1, static_cast<int>(x / length * columns));
        top[c] = std::max(top[c], state.y[i] + state.radius[i]);
        any = true;
    }
    if (!any) return 0.0;
    std::vector<double> filled;
    for (double t : top)
        if (t > -1e299) filled.push_back(t);
    std::nth_element(filled.begin(), filled.begin() + filled.size() / 2, filled.end());
    return filled[filled.size() / 2];
}

double World::Impl::measurePackingFraction(double surface) const {
    // Area of the grains whose centres lie in a band away from floor and surface, over the band's area.
    const double p = model.scene.grains.polydispersity;
    double low = 0.5 * (1 + p) + 2.0, high = surface - 2.0;
    if (high - low < 2.0) {
        low = 0.0;
        high = surface;
    }
    if (high <= low) return 0.0;
    double area = 0;
    for (int i = 0; i < state.grainCount; ++i)
        if (state.y[i] >= low && state.y[i] < high) area += std::numbers::pi * state.radius[i] * state.radius[i];
    return area / (model.scene.domain.length * (high - low));
}

}  // namespace furrow
