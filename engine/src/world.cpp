// furrow — scene validation, the model's derived constants, and the World façade.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include "furrow/contact_law.h"
#include "furrow/stability.h"
#include "world_impl.h"

namespace furrow {

namespace {

std::string formatValue(double value) {
    std::ostringstream out;
    out << value;
    return out.str();
}

/// Checks one parameter against its range; `name` is the member's C++ path ("plow.angleOfAttack").
template <class T>
void require(const SceneParams& scene, const T& member, const ParamRange& range, const char* name) {
    const double value = static_cast<double>(member);
    if (!range.contains(value))
        throw ParameterError(ParamField::of(scene, member), std::string(name) + " = " + formatValue(value),
                             "must be " + range.text());
}

/// An optional parameter: checked when set (the field is the optional itself).
void require(const SceneParams& scene, const std::optional<double>& member, const ParamRange& range, const char* name) {
    if (member && !range.contains(*member))
        throw ParameterError(ParamField::of(scene, member), std::string(name) + " = " + formatValue(*member),
                             "must be " + range.text());
}

}  // namespace

std::string ParamRange::text() const {
    auto number = [](double v) {
        std::ostringstream out;
        out << std::setprecision(12) << v;
        return out.str();
    };
    if (hasMin() && hasMax())
        return "in " + std::string(minOpen ? "(" : "[") + number(min) + ", " + number(max) + (maxOpen ? ")" : "]");
    if (hasMin()) return (minOpen ? "> " : ">= ") + number(min);
    if (hasMax()) return (maxOpen ? "< " : "<= ") + number(max);
    return "a finite number";
}

void validateScene(const SceneParams& s) {
    const auto& m = s.material;
    require(s, m.stiffness, MaterialParams::stiffnessRange, "material.stiffness");
    require(s, m.friction, MaterialParams::frictionRange, "material.friction");
    require(s, m.tangentialDamping, MaterialParams::tangentialDampingRange, "material.tangentialDamping");
    if (m.eta && m.restitution)
        throw ParameterError(ParamField::of(s, m.eta), "material.eta and material.restitution",
                             "both are given; give one (restitution = 0.8 derives eta for two mean disks, eta = 7.085 "
                             "is the paper's literal value)");
    require(s, m.restitution, MaterialParams::restitutionRange, "material.restitution");
    require(s, m.eta, MaterialParams::etaRange, "material.eta");
    if (m.tangentialModel == TangentialModel::spring)
        require(s, m.tangentialStiffnessRatio, MaterialParams::tangentialStiffnessRatioRange,
                "material.tangentialStiffnessRatio");

    const auto& g = s.grains;
    require(s, g.polydispersity, GrainParams::polydispersityRange, "grains.polydispersity");
    if (g.explicitGrains.empty()) require(s, g.count, GrainParams::countRange, "grains.count");
    if (g.explicitGrains.size() > static_cast<size_t>(GrainParams::countRange.max))
        throw ParameterError(ParamField::of(s, g.explicitGrains), "grains.explicitGrains",
                             "lists " + std::to_string(g.explicitGrains.size()) + " grains, more than the " +
                                 formatValue(GrainParams::countRange.max) + " a scene may have");
    for (size_t i = 0; i < g.explicitGrains.size(); ++i) {
        const auto& e = g.explicitGrains[i];
        const std::string name = "grains.explicitGrains[" + std::to_string(i) + "]";
        const int index = static_cast<int>(i);
        for (const double* value : {&e.x, &e.y, &e.vx, &e.vy, &e.spin})
            if (!std::isfinite(*value))
                throw ParameterError(ParamField::ofGrain(s, index, *value), name + " = " + formatValue(*value),
                                     "position, velocity and spin must be finite numbers");
        if (!ExplicitGrain::radiusRange.contains(e.radius))
            throw ParameterError(ParamField::ofGrain(s, index, e.radius), name + ".radius = " + formatValue(e.radius),
                                 "must be " + ExplicitGrain::radiusRange.text() + " d");
    }

    const auto& d = s.domain;
    require(s, d.length, DomainParams::lengthRange, "domain.length");
    require(s, d.gravity, DomainParams::gravityRange, "domain.gravity");

    const auto& n = s.numerics;
    require(s, n.timeStepOverTau, NumericsParams::timeStepOverTauRange, "numerics.timeStepOverTau");
    require(s, n.skin, NumericsParams::skinRange, "numerics.skin");
    if (n.integrator == Integrator::gear && s.material.tangentialModel == TangentialModel::spring)
        throw ParameterError(ParamField::of(s, n.integrator), "numerics.integrator = gear",
                             "the Gear predictor-corrector has no path for the spring model's history xi (it would "
                             "advance at first order with the predicted slip); use the regularized Coulomb tangential "
                             "model or another integrator");
    require(s, n.threads, NumericsParams::threadsRange, "numerics.threads");
    require(s, n.sortInterval, NumericsParams::sortIntervalRange, "numerics.sortInterval");
    require(s, n.maxOverlapFraction, NumericsParams::maxOverlapFractionRange, "numerics.maxOverlapFraction");
    require(s, n.sleepSpeed, NumericsParams::sleepSpeedRange, "numerics.sleepSpeed");
    require(s, n.sleepTime, NumericsParams::sleepTimeRange, "numerics.sleepTime");
    require(s, n.wakeSpeed, NumericsParams::wakeSpeedRange, "numerics.wakeSpeed");
    if (!(n.sleepSpeed <= n.wakeSpeed))
        throw ParameterError(ParamField::of(s, n.sleepSpeed), "numerics.sleepSpeed = " + formatValue(n.sleepSpeed),
                             "must not exceed the wake speed (" + formatValue(n.wakeSpeed) +
                                 "), else a grain that may sleep would wake its neighbours");
    require(s, n.wakeAcceleration, NumericsParams::wakeAccelerationRange, "numerics.wakeAcceleration");
    require(s, n.wakeDistance, NumericsParams::wakeDistanceRange, "numerics.wakeDistance");
    if (n.activity == ActivityMode::adaptive && n.integrator != Integrator::velocityVerlet)
        throw ParameterError(ParamField::of(s, n.activity), "numerics.activity = adaptive",
                             "needs the velocity-Verlet integrator (the sleeping grains' layer is written for its "
                             "kick-drift-kick); use activity = \"all\" with another integrator");
    if (n.activity == ActivityMode::adaptive && m.tangentialModel == TangentialModel::spring)
        throw ParameterError(ParamField::of(s, n.activity), "numerics.activity = adaptive",
                             "needs the regularized Coulomb tangential model: a sleeping spring contact would have to "
                             "keep its history; use activity = \"all\" with the spring model");

    const auto& p = s.preparation;
    require(s, p.dropPackingFraction, PreparationParams::dropPackingFractionRange, "preparation.dropPackingFraction");
    require(s, p.dropSpeed, PreparationParams::dropSpeedRange, "preparation.dropSpeed");
    require(s, p.settledKineticEnergy, PreparationParams::settledKineticEnergyRange, "preparation.settledKineticEnergy");
    require(s, p.maxSettleTime, PreparationParams::maxSettleTimeRange, "preparation.maxSettleTime");

    const auto& b = s.plow;
    if (b.enabled) {
        require(s, b.angleOfAttack, PlowParams::angleOfAttackRange, "plow.angleOfAttack");
        require(s, b.bladeLength, PlowParams::bladeLengthRange, "plow.bladeLength");
        if (!(b.bladeLength < d.length / 2))
            throw ParameterError(ParamField::of(s, b.bladeLength), "plow.bladeLength = " + formatValue(b.bladeLength),
                                 "must be shorter than half the domain length (" + formatValue(d.length / 2) + " d)");
        require(s, b.diskDiameter, PlowParams::diskDiameterRange, "plow.diskDiameter");
        require(s, b.diskSpacingFraction, PlowParams::diskSpacingFractionRange, "plow.diskSpacingFraction");
        require(s, b.speed, PlowParams::speedRange, "plow.speed");
        require(s, b.loweringSpeed, PlowParams::loweringSpeedRange, "plow.loweringSpeed");
        require(s, b.tipDepth, PlowParams::tipDepthRange, "plow.tipDepth");
        if (b.mode == PlowMode::oscillating) {
            require(s, b.amplitude, PlowParams::amplitudeRange, "plow.amplitude");
            require(s, b.frequency, PlowParams::frequencyRange, "plow.frequency");
        }
        if (b.mode == PlowMode::free) {
            require(s, b.bladeMass, PlowParams::bladeMassRange, "plow.bladeMass");
            require(s, b.springStiffness, PlowParams::springStiffnessRange, "plow.springStiffness");
            require(s, b.springDamping, PlowParams::springDampingRange, "plow.springDamping");
            if (n.integrator == Integrator::gear)
                throw ParameterError(ParamField::of(s, b.mode), "plow.mode = free",
                                     "the free blade is integrated like the grains with velocity Verlet or symplectic "
                                     "Euler; Gear's predictor-corrector has no path for it: use integrator = "
                                     "\"velocity_verlet\" or \"symplectic_euler\", or another plow mode");
        }
    }
    const auto& meas = s.measurement;
    require(s, meas.profileBinWidth, MeasurementParams::profileBinWidthRange, "measurement.profileBinWidth");
    require(s, meas.profileInterval, MeasurementParams::profileIntervalRange, "measurement.profileInterval");
    require(s, meas.defaultAvalancheAngle, MeasurementParams::defaultAvalancheAngleRange, "measurement.defaultAvalancheAngle");
}

Model makeModel(const SceneParams& scene) {
    validateScene(scene);
    Model model;
    model.scene = scene;
    const auto& m = scene.material;
    const double p = scene.grains.polydispersity;
    model.eta = resolvedEta(m);
    model.tau = collisionTime(m.stiffness);
    model.timeStep = scene.numerics.timeStepOverTau * model.tau;
    model.density = grainDensity(scene.grains);  // mean mass m̄ over the scene's own grains
    if (scene.grains.explicitGrains.empty()) {
        model.minGrainRadius = 0.5 * (1 - p);
        model.maxGrainRadius = 0.5 * (1 + p);
    } else {
        model.minGrainRadius = 1e9;
        for (const auto& g : scene.grains.explicitGrains) {
            model.minGrainRadius = std::min(model.minGrainRadius, g.radius);
            model.maxGrainRadius = std::max(model.maxGrainRadius, g.radius);
        }
    }
    const double cellSize = 2 * model.maxGrainRadius + scene.numerics.skin;
    if (scene.domain.length < 3 * cellSize)
        throw ParameterError(ParamField::of(scene, scene.domain.length), "domain.length = " + formatValue(scene.domain.length),
                             "must be at least " + formatValue(3 * cellSize) +
                             " d (three neighbour cells of the largest grain pair)");

    // The stability limits of the scene's contacts (furrow/stability.h).
    model.stability = stabilityLimits(scene, model.eta, model.density, model.minGrainRadius);
    if (scene.numerics.precision == Precision::singlePrecision) {
        // The float kernel's force step against the lightest grain's weight (furrow/stability.h).
        const FloatResolution r = floatResolution(scene, model.density, model.minGrainRadius);
        auto brief = [](double value) {
            char text[32];
            std::snprintf(text, sizeof text, "%.3g", value);
            return std::string(text);
        };
        if (r.weightFraction > FloatResolution::weightFractionLimit)
            throw ParameterError(
                ParamField::of(scene, scene.numerics.precision), "numerics.precision = float",
                "resolves a " + r.pair + " overlap only to " + brief(r.overlapStep) +
                    " d (float's 2^-24 of r_i + r_j), a force step of " + brief(100 * r.weightFraction) +
                    " % of the lightest grain's weight (at most " + brief(100 * FloatResolution::weightFractionLimit) +
                    " %): resting contacts would carry that error. Use precision = \"double\", or material.stiffness at most " +
                    brief(scene.material.stiffness * FloatResolution::weightFractionLimit / r.weightFraction));
    }
    return model;
}

void checkStateFits(const State& s, const Model& model) {
    checkStateArrays(s);
    const SceneParams& scene = model.scene;
    auto fail = [](const std::string& message) { throw StateError(message); };
    const double length = scene.domain.length;
    const double slack = scene.numerics.skin + 1e-9;
    for (int b = 0; b < s.bodyCount(); ++b)
        if (s.x[b] < -slack || s.x[b] > length + slack)
            fail("x[" + std::to_string(b) + "] = " + formatValue(s.x[b]) + " is outside the domain [0, " + formatValue(length) +
                 ") d of the scene");
    // Grain radii within the scene's range (1e-9 relative slack for the bits of a saved radius).
    const double low = model.minGrainRadius * (1 - 1e-9), high = model.maxGrainRadius * (1 + 1e-9);
    for (int i = 0; i < s.grainCount; ++i)
        if (s.radius[i] < low || s.radius[i] > high)
            fail("radius[" + std::to_string(i) + "] = " + formatValue(s.radius[i]) + " is outside the scene's grain radii [" +
                 formatValue(model.minGrainRadius) + ", " + formatValue(model.maxGrainRadius) + "] d");
    const double floorHigh = std::max(model.maxGrainRadius, 0.5 * (1 + scene.grains.polydispersity)) * (1 + 1e-9);
    for (int b = s.grainCount; b < s.firstPlowDisk(); ++b)
        if (s.radius[b] > floorHigh)
            fail("floor grain radius[" + std::to_string(b) + "] = " + formatValue(s.radius[b]) + " is larger than the scene's grains");
    if (s.plowDiskCount > 0) {
        if (!scene.plow.enabled) fail("the state has a plow of " + std::to_string(s.plowDiskCount) + " disks, the scene has no plow");
        for (int k = 0; k < s.plowDiskCount; ++k) {
            const double arc = s.plowDiskArc[k];
            if (arc < -1e-9 || arc > scene.plow.bladeLength * (1 + 1e-9) + 1e-9)
                fail("plow_disk_arc[" + std::to_string(k) + "] = " + formatValue(arc) + " is not on the blade [0, " +
                     formatValue(scene.plow.bladeLength) + "] d");
            if (s.radius[s.firstPlowDisk() + k] > model.maxGrainRadius * (1 + 1e-9))
                fail("plow disk radius[" + std::to_string(s.firstPlowDisk() + k) + "] is larger than the scene's grains");
        }
    }
}

World::Impl::Impl(const SceneParams& scene) : model(makeModel(scene)), pool(scene.numerics.threads) {
    state.avalancheAngle = scene.measurement.defaultAvalancheAngle;
}

World::World(const SceneParams& scene) : impl_(std::make_unique<Impl>(scene)) {}
World::~World() = default;
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;

const Model& World::model() const { return impl_->model; }
const State& World::state() const { return impl_->state; }
const Observables& World::observables() const { return impl_->observables; }
void World::requestRebuild() {
    // Also restart the sort cadence, so a run resumed from a checkpoint taken here sorts and
    // orders its lists exactly as the uninterrupted run does.
    impl_->list.valid = false;
    impl_->list.builds = 0;
}
void World::setMaterial(const MaterialParams& material) {
    auto& impl = *impl_;
    SceneParams scene = impl.model.scene;
    scene.material = material;
    const bool switched = material.tangentialModel != impl.model.scene.material.tangentialModel;
    impl.model = makeModel(scene);  // eta, tau, dt and the stability limit follow; throws if invalid
    if (switched) {
        // Spring histories start from zero: one (zero) stretch per listed pair, so the kernel and the
        // next build's carry-over see rows of the list's size, whichever model filled them before.
        impl.list.springStretch.assign(impl.list.partner.size(), 0.0);
        impl.pendingHistory.clear();
    }
}

void World::setTimeStepOverTau(double timeStepOverTau) {
    auto& impl = *impl_;
    SceneParams scene = impl.model.scene;
    scene.numerics.timeStepOverTau = timeStepOverTau;
    impl.model = makeModel(scene);
}

void World::setCoreSharingFlag(const std::atomic<bool>* flag) { impl_->pool.setSoloFlag(flag); }

void World::setLoopTuning(bool tuning) { impl_->pool.setTuning(tuning); }

SimdPath World::simdPath() const { return impl_->simd; }

World::LoopCounts World::loopCounts() const { return {impl_->pool.parallelLoops(), impl_->pool.soloLoops()}; }

void World::setThreads(int threads) {
    impl_->pool.resize(std::max(1, threads));
    impl_->model.scene.numerics.threads = impl_->pool.threads();
}
double World::measureSurfaceHeight() const { return impl_->measureSurfaceHeight(); }

std::int64_t World::evaluatePairForces() {
    auto& impl = *impl_;
    if (!impl.list.valid || !impl.list.hasPairs) return 0;  // no list before the first step or force evaluation
    impl.contactForces(false);
    return static_cast<std::int64_t>(impl.list.partner.size());
}

void World::step(std::int64_t n) {
    // The observables only outputs read are measured at the last step of the call (every caller reads
    // them after step returns); the ledger and the guard at every step.
    for (std::int64_t i = 0; i < n; ++i) impl_->stepOnce(i + 1 == n);
}

void World::Impl::stepOnce(bool outputs) {
    // Adaptive activity: who sleeps is decided from v(n) before the drift, who wakes from x(n+1) and
    // the blade after the list (activity.cpp); the stages then visit only what is awake (velocity
    // Verlet only: validateScene refuses the other integrators with it).
    const bool adaptive = activity.enabled;
    if (adaptive) {
        sleepStage();
        kickDriftAdaptive();
    } else if (model.scene.numerics.integrator == Integrator::gear) {
        gearPredict();
    } else {
        kickDrift();
    }
    movePlow();
    rebuildIfNeeded();
    if (adaptive) wakeStage();
    const bool predictDamping = model.scene.material.tangentialModel == TangentialModel::spring &&
                                model.scene.numerics.integrator == Integrator::velocityVerlet;
    if (predictDamping) predictDampingVelocities();
    bodyEnergiesDeferred = adaptive;  // measure forms them if it publishes (observables.cpp)
    contactForcesAndGatherKick(true);
    damping.predicted = false;
    kickBlade();
    bookDissipation();
    activity.fullPass = false;
    state.time += model.timeStep;
    state.step += 1;
    measure(true, outputs);
}

void World::resetLedger() {
    auto& impl = *impl_;
    impl.measure(false);
    auto& ledger = impl.state.ledger;
    ledger = EnergyLedger{};
    ledger.initialEnergy = impl.observables.totalEnergy();
    ledger.lastInjectedPower = impl.observables.injectedPower;
    ledger.lastCollisionalPower = impl.observables.collisionalPower;
    ledger.lastFrictionalPower = impl.observables.frictionalPower;
    ledger.lastBladeDampingPower = impl.bladeIsFree() ? impl.bladeDampingPower : 0.0;
    impl.measure(false);
}

State World::captureState() const {
    const auto& impl = *impl_;
    State copy = impl.state;
    copy.contactHistory.clear();
    copy.listReferenceX.clear();
    copy.listReferenceY.clear();
    copy.listBuilds = 0;
    if (impl.list.valid) {
        copy.listReferenceX = impl.list.referenceX;
        copy.listReferenceY = impl.list.referenceY;
        copy.listReferencePlowX = impl.list.referencePlowX;
        copy.listReferencePlowY = impl.list.referencePlowY;
        copy.listBuilds = impl.list.builds;
    }
    if (impl.model.scene.material.tangentialModel == TangentialModel::spring && impl.list.hasPairs) {
        const auto& list = impl.list;
        auto idOf = [&](std::int32_t body) {
            return body < impl.state.grainCount ? impl.state.grainId[body] : -1 - (body - impl.state.grainCount);
        };
        for (std::int32_t i = 0; i < impl.state.grainCount; ++i)
            for (std::int32_t p = list.start[i]; p < list.start[i + 1]; ++p)
                if (list.springStretch[p] != 0.0)
                    copy.contactHistory.push_back({idOf(i), idOf(list.partner[p]), list.springStretch[p]});
    } else if (!impl.pendingHistory.empty()) {
        copy.contactHistory = impl.pendingHistory;
    }
    return copy;
}

void World::restoreState(const State& state) {
    auto& impl = *impl_;
    checkStateFits(state, impl.model);  // before anything changes: a refused state leaves the world as it was
    impl.state = state;
    impl.bladeDampingPower = state.ledger.lastBladeDampingPower;
    impl.pendingHistory = state.contactHistory;
    impl.state.contactHistory.clear();
    // The wall's spring stretches exist only with the spring model on a flat wall (a bed prepared with
    // another tangential model has none; they start from zero).
    const auto& material = impl.model.scene.material;
    if (material.tangentialModel == TangentialModel::spring && impl.model.scene.domain.floor == FloorKind::flatWall)
        impl.state.wallSpringStretch.resize(static_cast<size_t>(impl.state.grainCount), 0.0);
    else
        impl.state.wallSpringStretch.clear();
    // The Gear history only in a Gear run, and only of the state's own grains (else it restarts).
    if (impl.model.scene.numerics.integrator != Integrator::gear ||
        impl.state.gearHistory.size() != static_cast<size_t>(impl.state.grainCount) * kGearHistoryRows)
        impl.state.gearHistory.clear();
    impl.deriveGrainConstants();
    impl.chunkSums.resize(impl.chunkCount());
    impl.resetActivity();  // the sleep state from quiet_steps (all awake with activity = "all")
    impl.list.valid = false;
    impl.list.hasPairs = false;
    auto& s = impl.state;
    const size_t n = static_cast<size_t>(s.grainCount);
    const bool sameList = s.listReferenceX.size() == n && s.listReferenceY.size() == n && s.listBuilds > 0;
    if (sameList) {
        // Rebuild the list exactly as it was built: from the positions of that build, without sorting.
        std::vector<double> x(s.x.begin(), s.x.begin() + s.grainCount), y(s.y.begin(), s.y.begin() + s.grainCount);
        const PlowState plow = s.plow;
        std::copy(s.listReferenceX.begin(), s.listReferenceX.end(), s.x.begin());
        std::copy(s.listReferenceY.begin(), s.listReferenceY.end(), s.y.begin());
        s.plow.tipX = s.listReferencePlowX;
        s.plow.tipY = s.listReferencePlowY;
        impl.updatePlowDisks();
        impl.rebuild(false);
        std::copy(x.begin(), x.end(), s.x.begin());
        std::copy(y.begin(), y.end(), s.y.begin());
        s.plow = plow;
        impl.list.builds = s.listBuilds;
    } else {
        impl.rebuild(false);
    }
    impl.updatePlowDisks();
    s.listReferenceX.clear();
    s.listReferenceY.clear();
    // Observables of the restored state: contact energies without advancing spring histories, body
    // energies without a kick. The saved forces stay: they were computed with half-step velocities.
    impl.contactForces(false);
    impl.sumBodyEnergies();
    impl.measure(false);
    if (!sameList) requestRebuild();  // a fresh list at the next step, sorted
}

}  // namespace furrow
