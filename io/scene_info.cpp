// furrow — `furrow info` (see scene_info.h).
#include "scene_info.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "bed.h"
#include "command.h"
#include "furrow/coarse_grain.h"
#include "furrow/contact_law.h"
#include "furrow/simd.h"
#include "furrow/stability.h"

namespace furrow {

namespace {

/// Throughput assumed by `furrow info --no-calibrate` (particle-steps per second per thread; the
/// calibration measures the scene instead). Measured: default scene, Release, shared 2-core machine.
constexpr double kParticleStepsPerSecondPerThread = 3.0e6;

/// A stand-in for a bed that has not been prepared yet (for timing only): the scene's grain count in
/// touching rows (diameters from the scene's distribution) over the floor, a bed of the right size and
/// depth that needs no settling.
State latticeBed(const SceneParams& s) {
    State state;
    const double p = s.grains.polydispersity, length = s.domain.length;
    std::uint64_t seed = 0x9e3779b97f4a7c15ull;
    auto uniform = [&] {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        return static_cast<double>(seed >> 11) * 0x1.0p-53;
    };
    auto radius = [&] { return 0.5 * (1 - p + 2 * p * uniform()); };
    std::vector<double> x, y, r;
    auto row = [&](double height, int limit) {
        std::vector<double> radii;
        double used = 0;
        while (static_cast<int>(radii.size()) < limit) {
            const double next = radius();
            if (used + 2 * next > length) break;
            radii.push_back(next);
            used += 2 * next;
        }
        const double stretch = used > 0 ? length / used : 1.0;
        double cursor = 0;
        for (double a : radii) {
            x.push_back((cursor + a) * stretch);
            y.push_back(height);
            r.push_back(a);
            cursor += 2 * a;
        }
        return static_cast<int>(radii.size());
    };
    const double pitch = 1 + p / 2;  // rows of mean grains within the list skin of each other; the largest overlap a little
    if (s.domain.floor == FloorKind::frozenGrains) state.floorCount = row(0.5 * (1 + p) - 0.5, 1 << 30);
    std::vector<double> fx(x), fy(y), fr(r);
    x.clear(), y.clear(), r.clear();
    const double floorTop = s.domain.floor == FloorKind::frozenGrains ? 1 + p : 0.0;
    int placed = 0;
    for (int k = 0; placed < s.grains.count; ++k) placed += row(floorTop + 0.5 * pitch + k * pitch, s.grains.count - placed);
    state.grainCount = placed;
    x.insert(x.end(), fx.begin(), fx.end());
    y.insert(y.end(), fy.begin(), fy.end());
    r.insert(r.end(), fr.begin(), fr.end());
    const size_t n = x.size();
    state.x = x;
    state.y = y;
    state.radius = r;
    for (auto* v : {&state.vx, &state.vy, &state.spin, &state.fx, &state.fy, &state.torque}) v->assign(n, 0.0);
    for (int i = 0; i < placed; ++i) state.grainId.push_back(i);
    if (s.domain.floor == FloorKind::flatWall && s.material.tangentialModel == TangentialModel::spring)
        state.wallSpringStretch.assign(static_cast<size_t>(placed), 0.0);
    double top = 0;
    for (int i = 0; i < placed; ++i) top = std::max(top, y[static_cast<size_t>(i)] + r[static_cast<size_t>(i)]);
    state.bedSurfaceHeight = top;
    state.bedPackingFraction = 0.7;
    return state;
}

/// How much longer than the calibrated estimate a plowing run may take (the factor printed as the
/// estimate's upper end): on a stand-in bed (grains in rows, fewer contacts than a settled bed, no mound
/// yet), and on the scene's own bed (the mound grows and contacts with it). Measured in bench/RESULTS.md
/// ("furrow info's estimate against the run"), rounded up.
constexpr double kStandInRoughness = 2.0;
constexpr double kOwnBedRoughness = 1.4;

/// What calibrateRate measured.
struct Calibration {
    double rate = 0;                ///< particle-steps per second on the scene's threads
    std::string on;                 ///< what the steps ran on
    bool standIn = false;           ///< on latticeBed, not the scene's own bed
    double fieldSampleSeconds = 0;  ///< wall time of one [fields] sample (0 without [fields])
    int steps = 0;                  ///< steps timed
};

/// Particle-steps per second of the scene on its threads: 200 or more steps timed after 20 warm-up steps, on
/// the scene's own bed if it has one (a [bed] file or listed grains), else on latticeBed. The plow is
/// placed as a run places it. With [fields], one coarse-grained sample of the scene's grid is timed too.
Calibration calibrateRate(const Scene& scene) {
    World world(scene.params);
    Calibration out;
    if (!scene.run.bedFile.empty()) {
        world.restoreState(loadBed(scene));
        out.on = "the [bed] file";
    } else if (!scene.params.grains.explicitGrains.empty()) {
        world.prepareBed();
        out.on = "the listed grains";
    } else {
        world.restoreState(latticeBed(scene.params));
        out.on = "a stand-in bed (grains in rows; the settled bed has more contacts)";
        out.standIn = true;
    }
    if (scene.params.plow.enabled) world.placePlow();
    world.step(20);
    // At least 200 steps and half a second of stepping (up to 5000 steps): 200 steps alone last a few
    // hundredths of a second on a small scene, short enough for another process to halve the rate.
    const auto start = std::chrono::steady_clock::now();
    int steps = 0;
    double seconds = 0;
    while (steps < 200 || (seconds < 0.5 && steps < 5000)) {
        world.step(50);
        steps += 50;
        seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    out.steps = steps;
    const auto& st = world.state();
    const double bodies = st.grainCount + st.floorCount + st.plowDiskCount;
    out.rate = seconds > 0 ? steps * bodies / seconds : 0.0;
    if (scene.run.fields.enabled) {
        // One sample of the run's own grid, on a step with contact recording on (as the run samples).
        world.setContactRecording(true);
        world.step(1);
        CoarseGrainer grainer(fieldGrid(scene.run.fields, st.plow.targetTipY));
        const auto sampleStart = std::chrono::steady_clock::now();
        grainer.sample(world);
        out.fieldSampleSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - sampleStart).count();
    }
    return out;
}

}  // namespace

std::string describeScene(const Scene& sceneIn, int threads, bool calibrate) {
    Scene scene = sceneIn;
    if (threads > 0) scene.params.numerics.threads = threads;
    const Model model = checkScene(scene, true);
    const auto& s = scene.params;
    const auto& m = s.material;
    const double p = s.grains.polydispersity;
    std::ostringstream out;
    char line[256];
    auto print = [&](const char* format, auto... values) {
        std::snprintf(line, sizeof line, format, values...);
        out << line;
    };
    const bool explicitGrains = !s.grains.explicitGrains.empty();
    const int grains = explicitGrains ? static_cast<int>(s.grains.explicitGrains.size()) : s.grains.count;
    print("scene %s (%s)\n", s.name.c_str(), scene.sourceName.c_str());
    print("  grains           %d %s, diameters %.3g to %.3g d\n", grains, explicitGrains ? "(listed)" : "(prepared bed)",
          2 * model.minGrainRadius, 2 * model.maxGrainRadius);
    if (!explicitGrains) {
        const double meanArea = std::numbers::pi / 4 * (1 + p * p / 3);
        print("  bed depth        about %.1f d at packing 0.82 over L = %g d\n", grains * meanArea / (0.82 * s.domain.length),
              s.domain.length);
    }
    print("  tau              %.5g sqrt(d/g)  (pi sqrt(m/2k), k = %g)\n", model.tau, m.stiffness);
    print("  eta              %.5g  (%s)\n", model.eta,
          m.eta ? "given" : ("from restitution " + std::to_string(m.restitution.value_or(0.8)) + " of two mean disks").c_str());

    // Restitution over the size distribution, per contact kind (the prefactors depend on the radii).
    struct Range {
        double low = 1e300, high = -1e300;
        void add(double v) {
            low = std::min(low, v);
            high = std::max(high, v);
        }
    };
    auto collide = [&](double reducedRadius, double mEff) {
        return analyzeCollision(normalStiffness(m.stiffness, reducedRadius), normalDamping(model.eta, reducedRadius), mEff)
            .restitution;
    };
    Range grainGrain, grainPlow, grainFloor;
    // The scene's own masses (grainDensity: listed grains weigh m̄ on average over the list).
    auto massOf = [&](double r) { return diskMass(model.density, r); };
    const double a2 = s.plow.diskDiameter / 2;
    auto addWithBoundaries = [&](double ri) {
        const double mi = massOf(ri);
        if (s.domain.floor == FloorKind::frozenGrains)
            for (int b = 0; b < 11; ++b) {
                const double rf = 0.5 * (1 - p) + p * b / 10;  // floor grains: the bed's distribution
                grainFloor.add(collide(ri * rf / (ri + rf), mi));
            }
        if (s.domain.floor == FloorKind::flatWall) grainFloor.add(collide(ri, mi));
        grainPlow.add(collide(ri * a2 / (ri + a2), mi));
    };
    if (explicitGrains) {
        // Listed grains: only the radius pairs the scene has (issue 14 item 18).
        const auto& listed = s.grains.explicitGrains;
        for (size_t i = 0; i < listed.size(); ++i) {
            const double ri = listed[i].radius, mi = massOf(ri);
            for (size_t j = i + 1; j < listed.size(); ++j) {
                const double rj = listed[j].radius, mj = massOf(rj);
                grainGrain.add(collide(ri * rj / (ri + rj), mi * mj / (mi + mj)));
            }
            addWithBoundaries(ri);
        }
    } else {
        const int samples = 11;
        const double rLow = model.minGrainRadius, rHigh = model.maxGrainRadius;
        for (int a = 0; a < samples; ++a) {
            const double ri = rLow + (rHigh - rLow) * a / (samples - 1);
            const double mi = massOf(ri);
            for (int b = 0; b < samples; ++b) {
                const double rj = rLow + (rHigh - rLow) * b / (samples - 1);
                grainGrain.add(collide(ri * rj / (ri + rj), mi * massOf(rj) / (mi + massOf(rj))));
            }
            addWithBoundaries(ri);
        }
    }
    if (grains >= 2) print("  restitution      grain-grain %.3f to %.3f\n", grainGrain.low, grainGrain.high);
    else print("  restitution      (one grain: no grain-grain contact)\n");
    if (s.plow.enabled) print("                   grain-plow  %.3f to %.3f (plow disks %g d)\n", grainPlow.low, grainPlow.high, s.plow.diskDiameter);
    if (s.domain.floor != FloorKind::none) print("                   grain-floor %.3f to %.3f\n", grainFloor.low, grainFloor.high);

    const double ratio = s.numerics.timeStepOverTau, limit = model.stability.stableTimeStep / model.tau;
    print("  integrator       %s\n", integratorName(s.numerics.integrator));
    // The kernel's instruction set, as a World made now picks it (furrow/simd.h; the same bits on every path).
    const SimdPath simd = selectSimdPath();
    const bool single = s.numerics.precision == Precision::singlePrecision;
    const std::string simdNote =
        pairKernelText(simd, single) + (simd == SimdPath::avx512 ? "; FURROW_SIMD=avx2 for the AVX2 kernel" : "");
    if (single) {
        const FloatResolution r = floatResolution(s, model.density, model.minGrainRadius);
        print("  pair kernel      float (%s): overlaps to %.2g d, a force step of %.2g%% of the lightest grain's weight (%s)\n",
              simdNote.c_str(), r.overlapStep, 100 * r.weightFraction, r.pair.c_str());
    } else {
        print("  pair kernel      double (%s)\n", simdNote.c_str());
    }
    print("  dt/tau           %.4g (dt = %.4g); stability limit dt/tau < %.4g (%s, %s)\n", ratio, model.timeStep, limit,
          model.stability.stiffestPair.c_str(), integratorLabel(s.numerics.integrator));
    const double bounded = model.stability.energyBoundedTimeStep / model.tau;
    if (bounded < 1e20)
        print("  energy-bounded   no collision gains 1%% energy for dt/tau < %.4g (%s, any phase of first touch)\n", bounded,
              model.stability.energyBoundedPair.c_str());
    if (ratio >= bounded && ratio < limit)
        print("  margin           ENERGY GAIN: dt is %.0f%% of the energy-bounded limit; refused without --allow-unstable\n",
              100 * ratio / bounded);
    else if (ratio < limit) print("  margin           dt is %.1f%% of the limit (x%.1f headroom)\n", 100 * ratio / limit, limit / ratio);
    else print("  margin           UNSTABLE: dt is %.0f%% of the limit; the run is refused without --allow-unstable\n", 100 * ratio / limit);

    // Run length and an estimate of the wall time.
    const double dt = model.timeStep;
    std::int64_t steps = std::llround(scene.run.totalTime / dt);
    std::string hold;
    if (scene.run.holdTime && s.plow.enabled) {
        const double lowering = (s.plow.startClearance + s.plow.tipDepth) / s.plow.loweringSpeed;
        steps = std::min(steps, static_cast<std::int64_t>(std::ceil((lowering + *scene.run.holdTime) / dt)));
        hold = " (lowering about " + std::to_string(lowering).substr(0, 6) + " + hold " + std::to_string(*scene.run.holdTime).substr(0, 6) + ")";
    }
    const double floorGrains = s.domain.floor == FloorKind::frozenGrains ? s.domain.length : 0.0;
    const double plowDisks = s.plow.enabled ? s.plow.bladeLength / (s.plow.diskDiameter * s.plow.diskSpacingFraction) : 0.0;
    const double bodies = grains + floorGrains + plowDisks;
    double rate = kParticleStepsPerSecondPerThread * std::max(1, s.numerics.threads);
    std::string rateSource = "assumed (--no-calibrate)";
    double roughness = kStandInRoughness, fieldSeconds = 0;
    if (calibrate) {
        try {
            const Calibration measured = calibrateRate(scene);
            if (measured.rate > 0) {
                rate = measured.rate;
                rateSource = "measured: " + std::to_string(measured.steps) + " steps on " + measured.on;
                roughness = measured.standIn ? kStandInRoughness : kOwnBedRoughness;
            }
            if (scene.run.fields.enabled && scene.run.fields.sampleInterval > 0)
                fieldSeconds = measured.fieldSampleSeconds * static_cast<double>(steps / scene.run.fields.sampleInterval);
        } catch (const std::exception& error) {
            rateSource = std::string("assumed (calibration failed: ") + error.what() + ")";
        }
    }
    print("  run              %.4g sqrt(d/g)%s = %lld steps, %lld samples, %s snapshots, checkpoint every %lld steps\n",
          static_cast<double>(steps) * dt, hold.c_str(), static_cast<long long>(steps),
          static_cast<long long>(steps / scene.run.sampleInterval + 1),
          scene.run.snapshotInterval > 0 ? std::to_string(steps / scene.run.snapshotInterval + 1).c_str() : "no",
          static_cast<long long>(scene.run.checkpointInterval));
    const double estimate = static_cast<double>(steps) * bodies / rate + fieldSeconds;
    print("  wall time        about %s to %s for the run (%.3g particle-steps at ~%.2g per second on %d thread%s,\n",
          duration(estimate).c_str(), duration(roughness * estimate).c_str(), static_cast<double>(steps) * bodies, rate,
          s.numerics.threads, s.numerics.threads > 1 ? "s" : "");
    out << "                   " << rateSource;
    if (fieldSeconds > 0) out << "; fields: " << duration(fieldSeconds) << " of samples";
    out << ")\n";
    print("                   rough: the upper end is %.1fx, what runs have taken at most against this estimate%s;\n"
          "                   the machine's other load counts too (bench/RESULTS.md)\n",
          roughness, roughness == kStandInRoughness ? " (a settled bed has more contacts than the stand-in; the mound adds more)"
                                                    : " (the mound grows and adds contacts)");
    if (!explicitGrains && scene.run.bedFile.empty())
        print("  preparation      up to %s more (settling for at most %g sqrt(d/g)); cache it with furrow prepare\n",
              duration(s.preparation.maxSettleTime / dt * bodies / rate).c_str(), s.preparation.maxSettleTime);
    if (!scene.run.bedFile.empty()) print("  bed              loaded from %s\n", scene.run.bedFile.c_str());
    if (scene.run.fields.enabled) {
        const auto& f = scene.run.fields;
        const auto grid = fieldGrid(f, 0.0);
        print("  fields           %s frame, %s w = %g, %d x %d cells of %g d over x %g..%g, y %g..%g%s, every %lld steps, %s\n",
              f.frame == CoarseGrainFrame::plow ? "plow" : "lab", f.kernel == CoarseGrainKernel::gaussian ? "gaussian" : "lucy",
              f.width, grid.nx, grid.ny, f.cellSize, f.xMin, f.xMax, f.yMin, f.yMax,
              f.frame == CoarseGrainFrame::plow ? " (from the tip)" : "", static_cast<long long>(f.sampleInterval),
              f.start ? ("from t = " + std::to_string(*f.start)).c_str() : "steady state");
    }
    return out.str();
}

}  // namespace furrow
