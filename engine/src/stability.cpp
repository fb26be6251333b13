// furrow — a scene's time-step limits (see furrow/stability.h).
#include "furrow/stability.h"

#include <algorithm>
#include <map>

#include "furrow/contact_law.h"

namespace furrow {

std::vector<ContactKind> contactKinds(const SceneParams& scene, double density, double minGrainRadius) {
    const double rMin = minGrainRadius;
    const double mMin = diskMass(density, rMin);
    std::vector<ContactKind> kinds;
    const auto& listed = scene.grains.explicitGrains;
    if (listed.empty()) {
        if (scene.grains.count >= 2) kinds.push_back({"grain-grain", rMin / 2, mMin / 2, mMin / 6, 2 * rMin});
    } else {
        // Every listed pair of radii: each distinct radius with each larger one, and with itself if listed twice.
        std::map<double, int> radii;
        for (const auto& g : listed) ++radii[g.radius];
        for (auto i = radii.begin(); i != radii.end(); ++i)
            for (auto j = i; j != radii.end(); ++j) {
                if (j == i && i->second < 2) continue;
                const double r1 = i->first, r2 = j->first, m1 = diskMass(density, r1),
                             m2 = diskMass(density, r2);  // the engine's masses (grainDensity)
                const double mEff = m1 * m2 / (m1 + m2);
                kinds.push_back({"grain-grain", r1 * r2 / (r1 + r2), mEff, mEff / 3, r1 + r2});
            }
    }
    if (scene.domain.floor == FloorKind::frozenGrains) kinds.push_back({"grain-floor grain", rMin / 2, mMin, mMin / 3, 2 * rMin});
    if (scene.domain.floor == FloorKind::flatWall) kinds.push_back({"grain-wall", rMin, mMin, mMin / 3, rMin});
    if (scene.plow.enabled) {
        const double a = scene.plow.diskDiameter / 2;
        if (scene.plow.mode == PlowMode::free) {
            // The free blade recoils: its vertical motion shares the contact's normal one, so the pair's mass
            // is at most the grain's and the blade's in series (a blade lighter than a grain lowers the limit).
            const double M = scene.plow.bladeMass;
            kinds.push_back({"grain-plow (free blade)", rMin * a / (rMin + a), 1 / (1 / mMin + 1 / M), 1 / (3 / mMin + 1 / M),
                             rMin + a});
        } else {
            kinds.push_back({"grain-plow", rMin * a / (rMin + a), mMin, mMin / 3, rMin + a});
        }
    }
    return kinds;
}

StabilityLimits stabilityLimits(const SceneParams& scene, double eta, double density, double minGrainRadius) {
    const auto& m = scene.material;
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
    StabilityLimits limits;
    for (const auto& kind : contactKinds(scene, density, minGrainRadius)) {
        const double kn = normalStiffness(m.stiffness, kind.reducedRadius);
        const double cn = normalDamping(eta, kind.reducedRadius);
        const double normalLimit = springLimit(kn, cn, kind.reducedMass);
        const double bounded = collisionEnergyBoundedTimeStep(integrator, kn, cn, kind.reducedMass);
        if (bounded < limits.energyBoundedTimeStep) {
            limits.energyBoundedTimeStep = bounded;
            limits.energyBoundedPair = kind.name + " collision";
        }
        double tangentialLimit = tangential ? damperLimit(m.tangentialDamping, kind.tangentialMass) : 1e30;
        if (tangential && m.tangentialModel == TangentialModel::spring)
            tangentialLimit = springModelTangentialStableTimeStep(integrator, m.tangentialStiffnessRatio * kn,
                                                                  m.tangentialDamping, kind.tangentialMass);
        if (normalLimit < limits.stableTimeStep) {
            limits.stableTimeStep = normalLimit;
            limits.stiffestPair = kind.name + " normal spring";
        }
        if (tangentialLimit < limits.stableTimeStep) {
            limits.stableTimeStep = tangentialLimit;
            limits.stiffestPair = kind.name + " tangential " +
                                  (m.tangentialModel == TangentialModel::spring ? "spring" : "damping");
        }
    }
    // The free blade's own law: its spring and damper to the hold height act on the blade's mass M_p with the
    // grains' integrator (kickBlade: the damper at v(n+1/2), as the contacts' damping).
    const auto& plow = scene.plow;
    if (plow.enabled && plow.mode == PlowMode::free && (plow.springStiffness > 0 || plow.springDamping > 0)) {
        const double bladeLimit = linearStableTimeStep(integrator, plow.springStiffness, plow.springDamping, plow.bladeMass);
        if (bladeLimit < limits.stableTimeStep) {
            limits.stableTimeStep = bladeLimit;
            limits.stiffestPair = std::string("free blade's ") + (plow.springStiffness > 0 ? "spring and damper" : "damper");
        }
    }
    return limits;
}

FloatResolution floatResolution(const SceneParams& scene, double density, double minGrainRadius) {
    FloatResolution resolution;
    const double weight = diskMass(density, minGrainRadius) * scene.domain.gravity;
    for (const auto& kind : contactKinds(scene, density, minGrainRadius)) {
        if (kind.name == "grain-wall") continue;  // the wall's law is double in either precision
        const double step = FloatResolution::unitRoundoff * kind.contactDistance;
        const double fraction = weight > 0 ? normalStiffness(scene.material.stiffness, kind.reducedRadius) * step / weight : 0;
        if (fraction > resolution.weightFraction || resolution.pair == "no pair") {
            resolution.weightFraction = fraction;
            resolution.overlapStep = step;
            resolution.pair = kind.name;
        }
    }
    return resolution;
}

}  // namespace furrow
