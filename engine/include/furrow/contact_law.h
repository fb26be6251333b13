// furrow — the contact law's pair constants and its analytic two-body solution.
// The law itself (forces, energies, powers) is engine/src/pair_law.h; this is its public, analytic side.
//
// Normal force (paper Eq. 1): F_n = 2 (k r / R) delta + (eta R / (2 r)) d(delta)/dt, clipped at F_n >= 0,
// with R = 1/2 the mean radius and 1/r = 1/r_i + 1/r_j (a wall or a frozen grain counts with its own radius;
// a flat wall has infinite radius).
#pragma once

#include <numbers>

#include "furrow/params.h"

namespace furrow {

/// Mean grain radius R (unit: d).
inline constexpr double kMeanRadius = 0.5;

/// Spring constant of a pair, 2 k r / R (unit: m̄ g / d). reducedRadius is r (unit: d).
/// The law's own expression (engine/src/pair_law.h), evaluated for one pair.
double normalStiffness(double k, double reducedRadius);

/// Dashpot constant of a pair, eta R / (2 r) (unit: m̄ sqrt(g / d)); the law's own expression.
double normalDamping(double eta, double reducedRadius);

/// Collision time of two mean disks, tau = pi sqrt(m̄ / (2 k)) (unit: sqrt(d / g)).
double collisionTime(double k);

/// The analytic head-on collision of a linear spring-dashpot with the force clipped at zero.
struct PairCollision {
    double naturalFrequency = 0;   ///< omega_0 = sqrt(k_n / m_eff) (unit: sqrt(g / d))
    double dampingRatio = 0;       ///< zeta = c_n / (2 sqrt(k_n m_eff)) (dimensionless)
    double restitution = 0;        ///< e = separation speed / approach speed, with clipping (dimensionless)
    double unclippedRestitution = 0;  ///< exp(-pi zeta / sqrt(1 - zeta^2)) (dimensionless)
    double forceDuration = 0;      ///< time from first touch to F_n = 0 (unit: sqrt(d / g))
    double contactDuration = 0;    ///< time from first touch to delta = 0 again (unit: sqrt(d / g))
    double stableTimeStep = 0;     ///< velocity-Verlet limit 2 (sqrt(1 + zeta^2) - zeta) / omega_0 (unit: sqrt(d / g))
};

/// The scene key's word for an integrator ("velocity_verlet", "symplectic_euler", "gear").
const char* integratorName(Integrator integrator);

/// Largest time step for which the integrator keeps m x'' = -k x - c x' from growing (spectral radius
/// of its step at most 1), found by scanning and bisecting the step's matrix: for velocity Verlet
/// (damper at v(n+1/2)) and symplectic Euler this is 2 (sqrt(1 + zeta^2) - zeta) / omega_0, for a pure
/// damper (k = 0) 2 m / c; for Gear a number of its own. k = c = 0 gives 1e30 (unit: that of sqrt(m/k)).
double linearStableTimeStep(Integrator integrator, double k, double c, double mass);

/// Largest time step that keeps the spring model's tangential law (spring kt, damper gamma, the contact
/// point's effective mass) from growing, sticking or sliding (damper alone). Velocity Verlet: the damper
/// sees v(n+1) predicted from the half step and the last step's acceleration (pair_law.h), so its step
/// matrix is its own; a pure damper's limit is then m / gamma (half the 2 m / gamma of a half-step
/// damper). Symplectic Euler and Gear: their linear limits of the spring with the damper and of the
/// damper alone. (unit: that of sqrt(m/k))
double springModelTangentialStableTimeStep(Integrator integrator, double kt, double gamma, double mass);

/// Largest time step at which no head-on collision of the law (spring kn, dashpot cn, reduced mass,
/// force clipped at 0) gains energy with the integrator (gives back more than 1 % above the kinetic
/// energy it was brought, e^2 > 1.01), whatever the phase of first touch within a step (16 phases):
/// below the linear limit, since onset and release fall between steps (issue 14 item 17: with
/// gamma_t = 0 a mean pair gains energy from dt/tau of about 0.37 against a limit of 0.50). An elastic
/// pair (cn = 0) has a limit too: its stepped restitution is 1 + O(dt^2), of either sign.
double collisionEnergyBoundedTimeStep(Integrator integrator, double kn, double cn, double mass);

/// Solves the two-body collision for spring kn, dashpot cn and reduced mass mEff (any units, consistent).
PairCollision analyzeCollision(double kn, double cn, double mEff);

/// eta such that two mean disks (r = R/2, m_eff = 1/2) collide with restitution e, clipping included.
/// Solved by bisection on analyzeCollision; e = 1 gives eta = 0.
double etaForRestitution(double k, double restitution);

/// The eta a material uses: the literal one, or the one derived from its restitution (default e = 0.8).
double resolvedEta(const MaterialParams& material);

/// Mass of a grain of radius r in a bed of polydispersity p: mass ∝ area, mean mass 1 (unit: m̄).
double grainMass(double radius, double polydispersity);

/// Areal density of grain material, mass per unit area, for a bed whose diameters are uniform in
/// [1-p, 1+p]: the mean mass over that distribution is m̄ (unit: m̄ / d^2).
double materialDensity(double polydispersity);

/// Areal density of a scene's grains (unit: m̄ / d^2): mass ∝ area, scaled so the mean mass of the
/// scene's grains is m̄. A prepared bed: materialDensity(p), the mean over the diameter distribution.
/// Listed grains (grains.list): N / sum of pi r_i^2, the mean over the listed grains themselves, so two
/// disks of radius 0.5 weigh m̄ each whatever grains.polydispersity says (it only describes beds).
/// Model::density holds it; every grain mass in the engine is density * pi r^2 (diskMass).
double grainDensity(const GrainParams& grains);

/// Mass of a disk of radius r at areal density `density` (grainDensity; Model::density), density pi r^2
/// (unit: m̄).
inline double diskMass(double density, double radius) { return density * std::numbers::pi * radius * radius; }

/// The disk's moment of inertia over m r^2 (I = m r^2 / 2, not the sphere's 2/5; MODEL.md, "Grains").
inline constexpr double kDiskInertiaFactor = 0.5;

/// Speed of a disk on a flat frictional floor once friction has made it roll without slipping, from
/// its initial speed v0 and spin omega0 (counter-clockwise): the angular momentum about the contact
/// point, I omega - m r v, is conserved (friction acts at that point), so
/// v = (v0 - (I / (m r)) omega0) / (1 + I / (m r^2)); for a disk thrown without spin, 2/3 v0.
/// (unit: sqrt(g d); radius in d, spin in sqrt(g / d))
double rollingSpeed(double initialSpeed, double initialSpin, double radius);

}  // namespace furrow
