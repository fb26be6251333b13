// furrow — per-step measurements: lift and drag, plowed mass three ways, energies and the ledger,
// the mound's surface profile, and the blow-up guard.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "furrow/analysis/fit.h"
#include "world_impl.h"

namespace furrow {

std::string World::Impl::blowUpMessage(const std::string& what) const {
    std::ostringstream message;
    const double limit = model.stability.stableTimeStep / model.tau;
    message << "the simulation blew up at step " << state.step << " (t = " << state.time << "): " << what
            << ". dt/tau = " << model.scene.numerics.timeStepOverTau << "; this scene is stable only for dt/tau < "
            << limit << " (set by the " << model.stability.stiffestPair << "). Lower numerics.dt_over_tau to "
            << std::min(0.01, 0.5 * limit) << " or less";
    if (model.scene.numerics.timeStepOverTau < limit)
        message << ", or slow the plow / soften the impact (an overlap past the guard at a stable dt means the "
                   "contacts are too soft for the load)";
    return message.str();
}

void World::Impl::refreshSurfaceProfile() {
    // Column tops in the plow frame, ahead of the tip: x_rel in [0, L), bins of the profile width.
    const auto& params = model.scene.measurement;
    const double length = model.scene.domain.length;
    const int bins = std::max(4, static_cast<int>(std::floor(length / params.profileBinWidth)));
    const double width = length / bins;
    std::vector<double>& top = profileTop;
    // Per block of grains (a fixed number of blocks, whatever the threads), then merged: each column's
    // top is the largest y + r of its grains in any order (no NaN enters: max(top, NaN) keeps top).
    constexpr int kBlocks = 8;
    const size_t columns = static_cast<size_t>(bins);
    profileBlockTop.assign(kBlocks * columns, -1e300);
    const int n = state.grainCount;
    pool.forChunks(kBlocks, [&, n](int block) {
        double* blockTop = profileBlockTop.data() + static_cast<size_t>(block) * columns;
        const int begin = static_cast<int>(static_cast<std::int64_t>(n) * block / kBlocks);
        const int end = static_cast<int>(static_cast<std::int64_t>(n) * (block + 1) / kBlocks);
        // Within (-L, L) less a margin the quotient's floor is -1 or 0 and ahead - L * floor is ahead + L
        // or ahead (the same operations' bits: a - (-L) is a + L, a - 0 is a): no division.
        const double* __restrict x = state.x.data();
        const double* __restrict y = state.y.data();
        const double* __restrict radius = state.radius.data();
        const double tipX = state.plow.tipX, near = length * (1 - 1e-9);
        for (int i = begin; i < end; ++i) {
            double ahead = x[i] - tipX;
            if (ahead >= 0 && ahead < near) {
            } else if (ahead < 0 && ahead > -near) {
                ahead += length;
            } else {
                ahead -= length * std::floor(ahead / length);
            }
            const int b = std::min(bins - 1, static_cast<int>(ahead / width));
            blockTop[b] = std::max(blockTop[b], y[i] + radius[i]);
        }
    });
    top.assign(columns, -1e300);
    for (int block = 0; block < kBlocks; ++block) {
        const double* blockTop = profileBlockTop.data() + static_cast<size_t>(block) * columns;
        for (size_t b = 0; b < columns; ++b) top[b] = std::max(top[b], blockTop[b]);
    }
    // Plowed surface: the bed just behind the plow, [0.05 L, 0.3 L] behind the tip. The mound slides on
    // it, so the area method counts the grains above it (in steady state it is also the far field).
    {
        std::vector<double>& wake = profileScratch;
        wake.clear();
        for (int b = static_cast<int>(0.70 * bins); b < static_cast<int>(0.95 * bins); ++b)
            if (top[b] > -1e299) wake.push_back(top[b]);
        if (!wake.empty()) {
            std::nth_element(wake.begin(), wake.begin() + wake.size() / 2, wake.end());
            state.plowedSurfaceHeight = wake[wake.size() / 2];
        }
    }
    // Far field: the bed ahead of the mound and before the wake, [0.5 L, 0.7 L] ahead. The toe is
    // looked for up to 0.5 L ahead: a steady mound's toe lies about 2.5 sqrt(L (depth + 1.3 d)) ahead
    // at 45°, so the domain must be longer than ~25 (depth + 1.3 d) for the area method to see it all.
    std::vector<double>& far = profileScratch;
    far.clear();
    for (int b = static_cast<int>(0.5 * bins); b < static_cast<int>(0.7 * bins); ++b)
        if (top[b] > -1e299) far.push_back(top[b]);
    if (far.empty()) return;
    std::nth_element(far.begin(), far.begin() + far.size() / 2, far.end());
    const double farSurface = far[far.size() / 2];

    const double alpha = model.scene.plow.angleOfAttack * std::numbers::pi / 180.0;
    const double contactTop = std::max(0.0, observables.contactLength * std::cos(alpha));
    if (observables.contactLength <= 0) {
        state.moundToeDistance = 0;
        return;
    }
    // Toe: the first column past the top of the blade contact that is back down to the far surface.
    const int firstBin = static_cast<int>(contactTop / width) + 1;
    const int lastBin = static_cast<int>(0.5 * bins);
    int toeBin = lastBin;
    for (int b = firstBin; b < lastBin; ++b)
        if (top[b] <= farSurface + 0.5) {
            toeBin = b;
            break;
        }
    state.moundToeDistance = toeBin * width;

    // Slip face: the least-squares line (analysis/fit.h) through the tops between the contact top and the toe.
    std::vector<double>& binX = profileScratch;
    std::vector<double>& binTop = profileFitTop;
    binX.clear();
    binTop.clear();
    for (int b = firstBin; b < toeBin; ++b) {
        if (top[b] < -1e299) continue;  // an empty column
        binX.push_back((b + 0.5) * width);
        binTop.push_back(top[b]);
    }
    if (const LineFit face = fitLine(binX, binTop, {}, false, 3); face.valid) {
        const double slope = face.slope;
        const double theta = std::atan(-slope) * 180.0 / std::numbers::pi;
        if (theta > 2.0 && theta < 80.0 && state.plow.phase == PlowPhase::holding)
            state.avalancheAngle += 0.05 * (theta - state.avalancheAngle);  // running mean over ~20 profiles
    }
}

namespace {

/// The step's totals over all chunks.
struct StepTotals {
    double elastic = 0, collisionalPower = 0, frictionalPower = 0, injectedPower = 0, maxOverlapFraction = 0;
    double translationalKinetic = 0, rotationalKinetic = 0, gravitational = 0, momentumX = 0, areaMass = 0;
    std::int64_t contacts = 0;
};

/// The one place the stages' per-chunk sums meet: each quantity summed over chunks in chunk order,
/// a stage's chunk sum before the next stage's (pairs before the wall), so any thread count gives
/// the same bits.
StepTotals mergeChunkSums(const ChunkSums& chunks) {
    StepTotals total;
    double pairContacts = 0, wallContacts = 0, pairElastic = 0, wallElastic = 0;
    for (const PairSums& s : chunks.pairs) {
        pairElastic += s.elastic;
        total.injectedPower += s.injectedPower;
        total.maxOverlapFraction = std::max(total.maxOverlapFraction, s.maxOverlapFraction);
        pairContacts += s.contacts;
    }
    for (const WallSums& s : chunks.wall) {
        wallElastic += s.elastic;
        total.maxOverlapFraction = std::max(total.maxOverlapFraction, s.maxOverlapFraction);
        wallContacts += s.contacts;
    }
    for (const BodySums& s : chunks.bodies) {
        total.translationalKinetic += s.translationalKinetic;
        total.rotationalKinetic += s.rotationalKinetic;
        total.gravitational += s.gravitational;
        total.momentumX += s.momentumX;
        total.areaMass += s.areaMass;
    }
    for (const DissipationSums& s : chunks.dissipation) {
        total.collisionalPower += s.collisionalPower;
        total.frictionalPower += s.frictionalPower;
    }
    total.elastic = pairElastic + wallElastic;
    total.contacts = static_cast<std::int64_t>(pairContacts) + static_cast<std::int64_t>(wallContacts);
    return total;
}

}  // namespace

void World::Impl::measure(bool integrateLedger, bool outputs) {
    // What only outputs read (the blade's forces and contact length, the plowed masses) is measured on
    // output steps only; the surface profile's steps need the contact length, and a free blade's
    // injected power its disks' forces, so both measure everything. The ledger and the guard read the
    // chunk sums only, at every step.
    const bool profileStep = integrateLedger && state.plowDiskCount > 0 &&
                             state.step % model.scene.measurement.profileInterval == 0;
    outputs = outputs || profileStep || bladeIsFree();
    // Adaptive activity: the energies and momentum of the awake grains were left out of the kick's
    // loop (stepOnce); formed here when they are published, from the same v(n+1) in the same order.
    // The same loop forms the chunks' area masses (adaptive, outputs with the plow: summed below in chunk order).
    const bool deferred = bodyEnergiesDeferred && outputs;
    const bool areas = activity.enabled && state.plowDiskCount > 0 && outputs;
    if (deferred || areas) {
        auto& weight = activity.loopWeight;
        weight.clear();
        for (int chunk = 0; chunk < chunkCount(); ++chunk) weight.push_back(chunkWeight(chunk, false));
        chunkAreaMass.resize(static_cast<size_t>(chunkCount()));
        pool.forChunks(chunkCount(), weight.data(), [&, deferred, areas](int chunk) {
            if (deferred) chunkSums.bodies[static_cast<size_t>(chunk)] = adaptiveBodySums(chunk, false);
            if (areas) chunkAreaMass[static_cast<size_t>(chunk)] = adaptiveAreaMass(chunk);
        });
    }
    const bool energiesFormed = !bodyEnergiesDeferred || outputs;
    if (bodyEnergiesDeferred) {  // the kick's loop also formed the next sleep stage's counters
        activity.countersStep = state.step;
        activity.countersRevision = list.revision;
        activity.countersHold = holdSteps();
        activity.countersSpeed2 = model.scene.numerics.sleepSpeed * model.scene.numerics.sleepSpeed;
    }
    bodyEnergiesDeferred = false;
    Observables o;
    o.time = state.time;
    o.step = state.step;
    const StepTotals total = mergeChunkSums(chunkSums);
    o.translationalKinetic = total.translationalKinetic;
    o.rotationalKinetic = total.rotationalKinetic;
    o.gravitational = total.gravitational;
    o.elastic = total.elastic;
    o.collisionalPower = total.collisionalPower;
    o.frictionalPower = total.frictionalPower;
    o.injectedPower = total.injectedPower;
    o.contactCount = total.contacts;
    o.maxOverlapFraction = total.maxOverlapFraction;
    if (bladeIsFree()) bladeEnergies(o.bladeKinetic, o.bladePotential);

    // Blow-up guard: never publish non-finite values or let grains pass through each other. On a step
    // without the energies, the powers carry every awake grain's v(n+1) and w(n+1) (a non-finite one
    // makes its term non-finite: v . 0 is NaN for v = inf or NaN).
    if (!std::isfinite(o.totalEnergy()) || !std::isfinite(total.momentumX) || !std::isfinite(o.injectedPower) ||
        (!energiesFormed && !(std::isfinite(o.collisionalPower) && std::isfinite(o.frictionalPower))) ||
        !std::isfinite(state.plow.tipY) || !std::isfinite(state.plow.velocityY))
        throw BlowUpError(blowUpMessage("positions or velocities became non-finite"));
    if (o.maxOverlapFraction > model.scene.numerics.maxOverlapFraction) {
        std::ostringstream what;
        what << "an overlap reached " << o.maxOverlapFraction << " of the smaller radius (guard "
             << model.scene.numerics.maxOverlapFraction << ")";
        throw BlowUpError(blowUpMessage(what.str()));
    }

    if (state.plowDiskCount > 0 && outputs) {
        const auto& plowParams = model.scene.plow;
        const double alpha = plowParams.angleOfAttack * std::numbers::pi / 180.0;
        const double frontX = std::sin(alpha), frontY = -std::cos(alpha);  // front-face normal
        const double length = model.scene.domain.length;
        const double wetGap = model.scene.measurement.contactGapTolerance;
        const int first = state.firstPlowDisk();
        double forceX = 0, forceY = 0, lastWetted = 0;
        bool wettedRun = true;
        for (int k = 0; k < state.plowDiskCount; ++k) {
            const int b = first + k;
            double diskX = 0, diskY = 0;
            bool wetted = false;
            for (std::int32_t q = list.reverseStart[b]; q < list.reverseStart[b + 1]; ++q) {
                const std::int32_t p = list.reversePair[q];
                diskX -= pairForces.forceX(static_cast<size_t>(p));
                diskY -= pairForces.forceY(static_cast<size_t>(p));
                // Contact length counts grains on the front face within a tenth of a diameter of it,
                // touching or not: the mound's extent, not the instantaneous force chains.
                const std::int32_t i = list.reverseRow[q];
                double dx = state.x[i] - state.x[b];
                dx -= length * std::nearbyint(dx / length);
                const double dy = state.y[i] - state.y[b];
                const double reach = state.radius[i] + state.radius[b] + 0.1;
                if (dx * frontX + dy * frontY > 0 && dx * dx + dy * dy < reach * reach) wetted = true;
            }
            state.fx[b] = diskX;
            state.fy[b] = diskY;
            forceX += diskX;
            forceY += diskY;
            // The run of wetted disks from the tip up, bridging gaps shorter than the tolerance.
            if (wettedRun && wetted) {
                const double arc = state.plowDiskArc[k];
                if (arc - lastWetted > wetGap) wettedRun = false;
                else lastWetted = arc;
            }
        }
        o.liftForce = forceY;
        o.dragForce = plowParams.speed >= 0 ? -forceX : forceX;
        o.bladeVelocityY = state.plow.velocityY;
        // A free blade is part of the system: the grains' work on it (vertical) is an internal exchange,
        // booked by its energies; only the imposed horizontal motion injects work.
        if (bladeIsFree()) o.injectedPower = -forceX * state.plow.velocityX;
        o.contactLength = lastWetted;
        o.plowTipX = state.plow.tipX;
        o.plowTipY = state.plow.tipY;
        o.plowAtDepth = state.plow.phase == PlowPhase::holding;
        if (plowParams.speed != 0) o.plowedMassMomentum = total.momentumX / plowParams.speed;
        // Area method: fused into the body sums with every grain integrated; with adaptive activity a
        // pass of its own, here (the same sums in the same order).
        double areaMass = total.areaMass;
        if (activity.enabled) {
            areaMass = 0;
            for (const double chunkMass : chunkAreaMass) areaMass += chunkMass;
        }
        o.plowedMassArea = areaMass;
        const double theta = state.avalancheAngle * std::numbers::pi / 180.0;
        const double sinAlpha = std::sin(alpha);
        o.plowedMassGeometric = 0.5 * model.density * state.bedPackingFraction * o.contactLength * o.contactLength *
                                sinAlpha * sinAlpha * (1.0 / std::tan(alpha) + 1.0 / std::tan(theta));
    }
    o.avalancheAngle = state.avalancheAngle;

    auto& ledger = state.ledger;
    if (integrateLedger) {
        const double halfDt = 0.5 * model.timeStep;
        ledger.injectedWork += halfDt * (ledger.lastInjectedPower + o.injectedPower);
        ledger.collisionalDissipation += halfDt * (ledger.lastCollisionalPower + o.collisionalPower);
        ledger.frictionalDissipation += halfDt * (ledger.lastFrictionalPower + o.frictionalPower);
        ledger.lastInjectedPower = o.injectedPower;
        ledger.lastCollisionalPower = o.collisionalPower;
        ledger.lastFrictionalPower = o.frictionalPower;
        const double dampingPower = bladeIsFree() ? bladeDampingPower : 0.0;
        ledger.bladeDampingDissipation += halfDt * (ledger.lastBladeDampingPower + dampingPower);
        ledger.lastBladeDampingPower = dampingPower;
    }
    if (!outputs) return;  // observables keep the last measured step's values
    o.injectedWork = ledger.injectedWork;
    o.collisionalDissipation = ledger.collisionalDissipation;
    o.frictionalDissipation = ledger.frictionalDissipation;
    o.sleepDissipation = ledger.sleepDissipation;
    o.bladeDampingDissipation = ledger.bladeDampingDissipation;
    o.energyResidual = (o.totalEnergy() - ledger.initialEnergy) -
                       (ledger.injectedWork - ledger.collisionalDissipation - ledger.frictionalDissipation -
                        ledger.sleepDissipation - ledger.bladeDampingDissipation);
    if (activity.enabled && state.grainCount > 0)
        o.awakeFraction = static_cast<double>(activity.awakeCount) / state.grainCount;
    observables = o;
    // Only real steps refresh the profile (its running mean is state): a measurement of a restored
    // state must not update it a second time.
    if (profileStep) refreshSurfaceProfile();
    observables.moundToeDistance = state.moundToeDistance;
    observables.plowedSurfaceHeight = state.plowedSurfaceHeight;
}

}  // namespace furrow
