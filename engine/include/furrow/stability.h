// furrow — a scene's time-step limits: the kinds of contact it can have and, for its integrator, the
// largest dt each of them allows (docs/MODEL.md, "Collision time and time step"). makeModel stores
// them in Model::stability; the scene check (checkScene), `furrow info`, the app's numerics readout and
// the blow-up message read them there.
#pragma once

#include <string>
#include <vector>

#include "furrow/params.h"

namespace furrow {

/// One kind of contact a scene can have, represented by its stiffest, lightest pair.
struct ContactKind {
    std::string name;          ///< "grain-grain", "grain-floor grain", "grain-wall", "grain-plow"
    double reducedRadius = 0;  ///< r, 1/r = 1/r_i + 1/r_j (unit: d)
    double reducedMass = 0;    ///< m_eff of the normal motion (unit: m̄)
    double tangentialMass = 0; ///< effective mass of the contact point's sliding, spin included (unit: m̄)
    double contactDistance = 0; ///< centre to centre at first touch, r_i + r_j (a wall: r_i) (unit: d)
};

/// The contact kinds the scene can have: grain-grain pairs need two grains (listed grains: only the
/// pairs of radii listed), the floor's and the plow's kinds only if the scene has them. density is the
/// grains' areal density (grainDensity), minGrainRadius the smallest grain's radius (unit: d).
std::vector<ContactKind> contactKinds(const SceneParams& scene, double density, double minGrainRadius);

/// The smallest stability limit over a scene's contacts and which one sets it.
struct StabilityLimits {
    double stableTimeStep = 1e30;  ///< the integrator's linear limit, smallest over the normal springs and
                                   ///< the tangential laws of contactKinds (unit: sqrt(d / g))
    std::string stiffestPair = "no contact";  ///< which kind and which law set stableTimeStep
    /// Smallest dt over the kinds at which a collision can gain energy (normal law, any phase of first
    /// touch; collisionEnergyBoundedTimeStep) (unit: sqrt(d / g))
    double energyBoundedTimeStep = 1e30;
    std::string energyBoundedPair = "no contact";  ///< which kind sets energyBoundedTimeStep
};

/// The limits of the scene's contacts with its integrator and eta (the damping actually used): velocity
/// Verlet and symplectic Euler from the analytic collision (analyzeCollision), Gear from its step's
/// matrix (linearStableTimeStep); the tangential law counts only with friction > 0.
StabilityLimits stabilityLimits(const SceneParams& scene, double eta, double density, double minGrainRadius);

/// What the float pair kernel ([numerics] precision = "float") can resolve. It forms an overlap
/// delta = (r_i + r_j) - |x_i - x_j| from two numbers near r_i + r_j rounded to float, so delta is known
/// only to about u (r_i + r_j) (u = 2^-24, float's unit roundoff), and the normal force only to
/// k_n u (r_i + r_j). A resting grain's whole overlap is m g / k_n, so that step is a fraction of its
/// weight: the resting forces are that coarse (docs/MODEL.md, "Precision").
struct FloatResolution {
    static constexpr double unitRoundoff = 0x1p-24;  ///< float's u (dimensionless)
    static constexpr double weightFractionLimit = 0.01;  ///< makeModel refuses float above this
    double overlapStep = 0;     ///< u (r_i + r_j) of the coarsest pair kind (unit: d)
    double weightFraction = 0;  ///< k_n u (r_i + r_j) / (m_min g), largest over the pair kinds; 0 without gravity
    std::string pair = "no pair";  ///< which kind sets weightFraction
};

/// The float kernel's resolution for a scene's pair kinds (contactKinds, except the flat wall, whose law
/// runs in double in either precision), against the lightest grain's weight m_min g.
FloatResolution floatResolution(const SceneParams& scene, double density, double minGrainRadius);

}  // namespace furrow
