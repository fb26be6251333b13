// furrow — scene validation, the model's derived constants, and the World façade.
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>

#include "furrow/contact_law.h"
#include "world_impl.h"

namespace furrow {

namespace {

std::string formatValue(double value) {
    std::ostringstream out;
    out << value;
    return out.str();
}

void require(bool ok, const std::string& field, double value, const std::string& rule) {
    if (!ok) throw ParameterError(field + " = " + formatValue(value) + ": " + rule);
}

}  // namespace

void validateScene(const SceneParams& s) {
    const auto& m = s.material;
    require(std::isfinite(m.stiffness) && m.stiffness > 0, "material.stiffness", m.stiffness,
            "must be a positive spring constant k (the paper uses 1e4)");
    require(std::isfinite(m.friction) && m.friction >= 0, "material.friction", m.friction,
            "must be >= 0 (the paper uses mu = 0.3)");
    require(std::isfinite(m.tangentialDamping) && m.tangentialDamping >= 0, "material.tangential_damping",
            m.tangentialDamping, "must be >= 0 (the paper uses gamma_t = 100)");
    if (m.eta && m.restitution)
        throw ParameterError("material: both eta and restitution are given; give one (restitution = 0.8 "
                             "derives eta for two mean disks, eta = 7.085 is the paper's literal value)");
    if (m.restitution)
        require(*m.restitution > 0 && *m.restitution <= 1, "material.restitution", *m.restitution,
                "must be in (0, 1]");
    if (m.eta) require(std::isfinite(*m.eta) && *m.eta >= 0, "material.eta", *m.eta, "must be >= 0");
    if (m.tangentialModel == TangentialModel::spring)
        require(m.tangentialStiffnessRatio > 0 && m.tangentialStiffnessRatio <= 10, "material.tangential_stiffness_ratio",
                m.tangentialStiffnessRatio, "must be in (0, 10] (k_t / k_n; 0.5 is usual)");

    const auto& g = s.grains;
    require(g.polydispersity >= 0 && g.polydispersity < 1, "grains.polydispersity", g.polydispersity,
            "must be in [0, 1): diameters are uniform in [d(1-p), d(1+p)] (the paper uses 0.2)");
    if (g.explicitGrains.empty())
        require(g.count > 0 && g.count <= kMaxStateBodies / 2, "grains.count", g.count,
                "must be in [1, " + std::to_string(kMaxStateBodies / 2) + "] (or list grains explicitly)");
    require(g.explicitGrains.size() <= static_cast<size_t>(kMaxStateBodies / 2), "grains.list",
            static_cast<double>(g.explicitGrains.size()), "lists more grains than the " + std::to_string(kMaxStateBodies / 2) + " a scene may have");
    for (size_t i = 0; i < g.explicitGrains.size(); ++i) {
        const auto& e = g.explicitGrains[i];
        const std::string field = "grains.list[" + std::to_string(i) + "]";
        require(std::isfinite(e.x) && std::isfinite(e.y) && std::isfinite(e.vx) && std::isfinite(e.vy) &&
                    std::isfinite(e.spin),
                field + ".x", e.x, "position, velocity and spin must be finite numbers");
        require(e.radius > 0.05 && e.radius < 5, field + ".radius", e.radius, "must be in (0.05, 5) d");
    }

    const auto& d = s.domain;
    require(std::isfinite(d.length) && d.length > 0 && d.length <= kMaxStateCoordinate, "domain.length", d.length,
            "must be a positive length of at most " + formatValue(kMaxStateCoordinate) + " d");
    require(std::isfinite(d.gravity) && d.gravity >= 0, "domain.gravity", d.gravity, "must be >= 0 (1 in these units)");

    const auto& n = s.numerics;
    require(std::isfinite(n.timeStepOverTau) && n.timeStepOverTau > 0, "numerics.dt_over_tau", n.timeStepOverTau,
            "must be > 0 (the paper uses about 0.01)");
    require(n.skin > 0 && n.skin <= 1, "numerics.skin", n.skin, "must be in (0, 1] d");
    if (n.integrator == Integrator::gear && m.tangentialModel == TangentialModel::spring)
        throw ParameterError("numerics.integrator = \"gear\": the Gear predictor-corrector has no path for the spring "
                             "model's history xi (it would advance at first order with the predicted slip); use "
                             "material.tangential_model = \"regularized_coulomb\" or another integrator");
    require(n.threads >= 1 && n.threads <= 256, "numerics.threads", n.threads, "must be in [1, 256]");
    require(n.sortInterval >= 0, "numerics.sort_interval", n.sortInterval, "must be >= 0 (0 disables sorting)");
    require(n.maxOverlapFraction > 0 && n.maxOverlapFraction <= 1, "numerics.max_overlap_fraction",
            n.maxOverlapFraction, "must be in (0, 1]");

    const auto& p = s.preparation;
    require(p.dropPackingFraction > 0.05 && p.dropPackingFraction < 0.6, "preparation.drop_packing_fraction",
            p.dropPackingFraction, "must be in (0.05, 0.6)");
    require(p.dropSpeed >= 0, "preparation.drop_speed", p.dropSpeed, "must be >= 0");
    require(p.settledKineticEnergy > 0, "preparation.settled_kinetic_energy", p.settledKineticEnergy, "must be > 0");
    require(p.maxSettleTime > 0, "preparation.max_settle_time", p.maxSettleTime, "must be > 0");

    const auto& b = s.plow;
    if (b.enabled) {
        require(b.angleOfAttack > 0 && b.angleOfAttack < 180, "plow.angle", b.angleOfAttack,
                "must be in (0, 180) degrees (90 is a vertical blade)");
        require(b.bladeLength > 0 && b.bladeLength < d.length / 2, "plow.length", b.bladeLength,
                "must be positive and shorter than half the domain length");
        require(b.diskDiameter > 0.01 && b.diskDiameter <= 1, "plow.disk_diameter", b.diskDiameter,
                "must be in (0.01, 1] d (the paper uses 0.1)");
        require(b.diskSpacingFraction > 0.1 && b.diskSpacingFraction <= 1, "plow.disk_spacing", b.diskSpacingFraction,
                "must be in (0.1, 1] disk diameters (fused disks overlap)");
        require(std::isfinite(b.speed) && std::fabs(b.speed) < 100, "plow.speed", b.speed,
                "must be a finite speed below 100 sqrt(gd)");
        require(b.loweringSpeed > 0, "plow.lowering_speed", b.loweringSpeed, "must be > 0");
        require(std::isfinite(b.tipDepth), "plow.tip_depth", b.tipDepth, "must be finite");
    }
    require(s.measurement.profileBinWidth > 0.2, "measurement.profile_bin_width", s.measurement.profileBinWidth,
            "must be > 0.2 d");
    require(s.measurement.profileInterval >= 1, "measurement.profile_interval", s.measurement.profileInterval,
            "must be >= 1 step");
    require(s.measurement.defaultAvalancheAngle > 0 && s.measurement.defaultAvalancheAngle < 90,
            "measurement.avalanche_angle", s.measurement.defaultAvalancheAngle, "must be in (0, 90) degrees");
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
        throw ParameterError("domain.length = " + formatValue(scene.domain.length) +
                             ": must be at least " + formatValue(3 * cellSize) +
                             " d (three neighbour cells of the largest grain pair)");

    // Stability: the stiffest, lightest pair of each kind the scene has (MODEL.md, "Collision time"),
    // for the scene's integrator. A kind counts only if the scene can have it: grain-grain pairs need
    // two grains (listed grains: only the radius pairs listed), the tangential law only with mu > 0.
    const double rMin = model.minGrainRadius;
    const double mMin = model.density * std::numbers::pi * rMin * rMin;
    struct Kind {
        std::string name;
        double reducedRadius, mEff, tangentialMass;
    };
    std::vector<Kind> kinds;
    const auto& listed = scene.grains.explicitGrains;
    if (listed.empty()) {
        if (scene.grains.count >= 2) kinds.push_back({"grain-grain", rMin / 2, mMin / 2, mMin / 6});
    } else {
        // Every listed pair of radii: each distinct radius with each larger one, and with itself if listed twice.
        std::map<double, int> radii;
        for (const auto& g : listed) ++radii[g.radius];
        for (auto i = radii.begin(); i != radii.end(); ++i)
            for (auto j = i; j != radii.end(); ++j) {
                if (j == i && i->second < 2) continue;
                const double r1 = i->first, r2 = j->first, m1 = model.density * std::numbers::pi * r1 * r1,
                             m2 = model.density * std::numbers::pi * r2 * r2;  // the engine's masses (grainDensity)
                const double mEff = m1 * m2 / (m1 + m2);
                kinds.push_back({"grain-grain", r1 * r2 / (r1 + r2), mEff, mEff / 3});
            }
    }
    if (scene.domain.floor == FloorKind::frozenGrains) kinds.push_back({"grain-floor grain", rMin / 2, mMin, mMin / 3});
    if (scene.domain.floor == FloorKind::flatWall) kinds.push_back({"grain-wall", rMin, mMin, mMin / 3});
    if (scene.plow.enabled) {
        const double a = scene.plow.diskDiameter / 2;
        kinds.push_back({"grain-plow", rMin * a / (rMin + a), mMin, mMin / 3});
    }
    const Integrator integrator = scene.numerics.integrator;
    // Velocity Verlet and symplectic Euler share the analytic limits (contact_law.h); Gear's come from
    // its step's matrix.
    auto springLimit = [&](double kn, double cn, double mass) {
        return integrator == Integrator::gear ? linearStableTimeStep(integrator, kn, cn, mass)
                                              : analyzeCollision(kn, cn, mass).stableTimeStep;
    };
    auto damperLimit = [&](double c, double mass) {
        if (!(c > 0)) return 1e30;
        return integrator == Integrator::gear ? linearStableTimeStep(integrator, 0, c, mass) : 2 * mass / c;
    };
    const bool tangential = m.friction > 0;  // with mu = 0 the tangential force is zero
    model.stableTimeStep = 1e30;
    model.stiffestPair = "no contact";
    for (const auto& kind : kinds) {
        const double kn = normalStiffness(m.stiffness, kind.reducedRadius);
        const double cn = normalDamping(model.eta, kind.reducedRadius);
        const double normalLimit = springLimit(kn, cn, kind.mEff);
        double tangentialLimit = tangential ? damperLimit(m.tangentialDamping, kind.tangentialMass) : 1e30;
        if (tangential && m.tangentialModel == TangentialModel::spring)
            tangentialLimit = std::min(tangentialLimit, springLimit(m.tangentialStiffnessRatio * kn, m.tangentialDamping,
                                                                    kind.tangentialMass));
        if (normalLimit < model.stableTimeStep) {
            model.stableTimeStep = normalLimit;
            model.stiffestPair = kind.name + " normal spring";
        }
        if (tangentialLimit < model.stableTimeStep) {
            model.stableTimeStep = tangentialLimit;
            model.stiffestPair = kind.name + " tangential " +
                                 (m.tangentialModel == TangentialModel::spring ? "spring" : "damping");
        }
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

void World::setThreads(int threads) {
    impl_->pool.resize(std::max(1, threads));
    impl_->model.scene.numerics.threads = impl_->pool.threads();
}
double World::measureSurfaceHeight() const { return impl_->measureSurfaceHeight(); }

void World::step(std::int64_t n) {
    for (std::int64_t i = 0; i < n; ++i) impl_->stepOnce();
}

void World::Impl::stepOnce() {
    if (model.scene.numerics.integrator == Integrator::gear) gearPredict();
    else kickDrift();
    movePlow();
    rebuildIfNeeded();
    contactForces();
    gatherKick(true);
    bookDissipation();
    state.time += model.timeStep;
    state.step += 1;
    measure(true);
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
