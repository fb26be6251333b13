// furrow — scene parameters: a plain struct, units in every field comment.
//
// Units (MODEL.md): mean grain diameter d, mean grain mass m̄, time sqrt(d/g).
// So g = 1, d = 1, m̄ = 1 and speeds are in sqrt(g d).
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "furrow/state.h"

namespace furrow {

/// The range a scene parameter must lie in (finite numbers only), written once, beside the field it
/// bounds (`static constexpr ParamRange stiffnessRange`): validateScene checks it, and the scene file's
/// key table (io/scene_file.cpp) checks and documents the same object under the key's name.
struct ParamRange {
    double min = -1e308, max = 1e308;
    bool minOpen = false, maxOpen = false;

    static constexpr ParamRange above(double low) { return {low, 1e308, true, false}; }
    static constexpr ParamRange atLeast(double low) { return {low, 1e308, false, false}; }
    static constexpr ParamRange between(double low, double high, bool lowOpen, bool highOpen) {
        return {low, high, lowOpen, highOpen};
    }
    static constexpr ParamRange finite() { return {}; }

    constexpr bool hasMin() const { return min > -1e308; }
    constexpr bool hasMax() const { return max < 1e308; }
    bool contains(double value) const {
        if (!std::isfinite(value)) return false;
        if (minOpen ? !(value > min) : !(value >= min)) return false;
        return maxOpen ? value < max : value <= max;
    }
    /// "in (0, 180)", "> 0", ">= 0", "a finite number".
    std::string text() const;
};

/// How the tangential contact force is computed (MODEL.md, "Contact law").
enum class TangentialModel {
    regularizedCoulomb,  ///< |F_t| = min(mu F_n, gamma_t |v_s|), no history (the paper's choice)
    spring,              ///< Cundall–Strack spring with history, truncated at mu F_n
};

/// What holds the bed from below.
enum class FloorKind {
    frozenGrains,  ///< a layer of immobile grains centred on y = 0 (rough floor)
    flatWall,      ///< a flat frictional wall at y = 0
    none,          ///< nothing (free fall; for collision scenes)
};

/// Contact law, shared by grain–grain, grain–plow and grain–floor contacts.
struct MaterialParams {
    double stiffness = 1e4;              ///< k in F_n = 2 (k r / R) delta (unit: m̄ g / d)
    std::optional<double> restitution;   ///< requested e of two mean disks (dimensionless, 0 < e <= 1)
    std::optional<double> eta;           ///< literal damping eta of F_n (unit: m̄ sqrt(g / d)); not with restitution
    double friction = 0.3;               ///< microscopic friction coefficient mu (dimensionless)
    double tangentialDamping = 100.0;    ///< gamma_t of the regularized Coulomb law (unit: m̄ sqrt(g / d))
    TangentialModel tangentialModel = TangentialModel::regularizedCoulomb;
    double tangentialStiffnessRatio = 0.5;  ///< spring model only: k_t / k_n (dimensionless)

    static constexpr ParamRange stiffnessRange = ParamRange::above(0);
    static constexpr ParamRange restitutionRange = ParamRange::between(0, 1, true, false);
    static constexpr ParamRange etaRange = ParamRange::atLeast(0);
    static constexpr ParamRange frictionRange = ParamRange::atLeast(0);
    static constexpr ParamRange tangentialDampingRange = ParamRange::atLeast(0);
    static constexpr ParamRange tangentialStiffnessRatioRange = ParamRange::between(0, 10, true, false);
};

/// One grain given by hand (teaching and test scenes).
struct ExplicitGrain {
    double x = 0, y = 0;       ///< centre (unit: d)
    double radius = 0.5;       ///< (unit: d)
    double vx = 0, vy = 0;     ///< velocity (unit: sqrt(g d))
    double spin = 0;           ///< angular velocity, counter-clockwise positive (unit: sqrt(g / d))

    static constexpr ParamRange radiusRange = ParamRange::between(0.05, 5, true, true);
};

/// The grains: either a random polydisperse bed or an explicit list.
struct GrainParams {
    int count = 2000;                 ///< number of grains of a prepared bed
    double polydispersity = 0.2;      ///< p: diameters uniform in [d(1-p), d(1+p)] (dimensionless, 0 <= p < 1)
    std::vector<ExplicitGrain> explicitGrains;  ///< if not empty, these grains and no preparation

    static constexpr ParamRange countRange = ParamRange::between(1, static_cast<double>(kMaxStateBodies / 2), false, false);
    static constexpr ParamRange polydispersityRange = ParamRange::between(0, 1, false, true);
};

/// Periodic domain and floor.
struct DomainParams {
    double length = 60.0;             ///< periodic length L in x (unit: d)
    double gravity = 1.0;             ///< g (unit: g); 0 for collision tests
    FloorKind floor = FloorKind::frozenGrains;

    static constexpr ParamRange lengthRange = ParamRange::between(0, kMaxStateCoordinate, true, false);
    static constexpr ParamRange gravityRange = ParamRange::atLeast(0);
};

/// Which grains the step integrates (MODEL.md, "Adaptive activity").
enum class ActivityMode {
    all,       ///< every grain, every step (the reference)
    adaptive,  ///< grains that stay still fall asleep: not integrated, and a pair of two sleeping grains is not evaluated
};

/// How the equations of motion are advanced (MODEL.md, "Integration"; each for translation and rotation).
enum class Integrator {
    velocityVerlet,   ///< second order, symplectic; the default (damping and slip use v(n+1/2))
    symplecticEuler,  ///< first order: v(n+1) = v(n) + a(n) dt, x(n+1) = x(n) + v(n+1) dt (the cheap baseline)
    gear,             ///< Gear's 5-value predictor-corrector: 4th order while the forces are smooth
};

/// Arithmetic of the pair kernel (the contact law over the Verlet list; MODEL.md, "Precision").
enum class Precision {
    doublePrecision,  ///< double, four pairs per AVX2 instruction (the default, the reference)
    singlePrecision,  ///< float, eight pairs per AVX2 instruction (sixteen with AVX-512); positions, their differences, the per-body sums and the ledger stay double
};

/// Time step and neighbour search.
struct NumericsParams {
    Integrator integrator = Integrator::velocityVerlet;
    Precision precision = Precision::doublePrecision;  ///< the pair kernel's arithmetic
    double timeStepOverTau = 0.01;    ///< dt / tau, tau = pi sqrt(m̄ / (2 k)) (dimensionless)
    double skin = 0.15;               ///< Verlet-list skin (unit: d)
    int sortInterval = 20;            ///< spatial sort every this many list rebuilds (0: never)
    int threads = 1;                  ///< worker threads; results are bit-identical for any count
    double maxOverlapFraction = 0.5;  ///< blow-up guard: overlap / smaller radius beyond this stops the run (blade contacts: overlap / twice the blade thickness)
    ActivityMode activity = ActivityMode::all;  ///< which grains the step integrates
    // Adaptive activity's thresholds (defaults measured on the paper scene: bench/RESULTS.md, "Adaptive activity").
    double sleepSpeed = 0.05;          ///< a grain is quiet while sqrt(v² + (r w)²) is below this (unit: sqrt(g d))
    double sleepTime = 0.5;            ///< it falls asleep after it and its listed neighbours were quiet this long (unit: sqrt(d / g))
    double wakeSpeed = 0.2;            ///< an awake grain touching a sleeping one faster than this wakes it (unit: sqrt(g d))
    double wakeAcceleration = 0.5;     ///< so does an awake grain whose net force per mass exceeds this (unit: g)
    double wakeDistance = 2.0;         ///< the blade wakes every grain whose surface comes this close (unit: d)

    static constexpr ParamRange timeStepOverTauRange = ParamRange::above(0);
    static constexpr ParamRange skinRange = ParamRange::between(0, 1, true, false);
    static constexpr ParamRange sortIntervalRange = ParamRange::atLeast(0);
    static constexpr ParamRange threadsRange = ParamRange::between(1, 256, false, false);
    static constexpr ParamRange maxOverlapFractionRange = ParamRange::between(0, 1, true, false);
    static constexpr ParamRange sleepSpeedRange = ParamRange::above(0);      ///< and at most wakeSpeed
    static constexpr ParamRange sleepTimeRange = ParamRange::above(0);
    static constexpr ParamRange wakeSpeedRange = ParamRange::above(0);
    static constexpr ParamRange wakeAccelerationRange = ParamRange::above(0);
    static constexpr ParamRange wakeDistanceRange = ParamRange::atLeast(0);
};

/// Bed preparation: grains dropped from random positions and velocities, settled under gravity.
struct PreparationParams {
    std::uint64_t seed = 1;           ///< random seed; same seed, same bed
    double dropPackingFraction = 0.45;  ///< packing fraction of the initial loose lattice (dimensionless)
    double dropSpeed = 0.5;           ///< magnitude of the random initial velocities (unit: sqrt(g d))
    double settledKineticEnergy = 1e-4;  ///< stop when mean kinetic energy per grain is below (unit: m̄ g d)
    double maxSettleTime = 200.0;     ///< give up settling after this (unit: sqrt(d / g))

    static constexpr ParamRange dropPackingFractionRange = ParamRange::between(0.05, 0.6, true, true);
    static constexpr ParamRange dropSpeedRange = ParamRange::atLeast(0);
    static constexpr ParamRange settledKineticEnergyRange = ParamRange::above(0);
    static constexpr ParamRange maxSettleTimeRange = ParamRange::above(0);
};

/// How the plow moves vertically once it has reached its depth (MODEL.md, "Plow modes").
enum class PlowMode {
    fixed,        ///< held at the target tip height (the paper's plow)
    oscillating,  ///< tip height y_hold + A sin(2 pi f (t - t_hold)), imposed
    free,         ///< the vertical position is a degree of freedom of a blade of mass M_p (washboard)
};

/// The plow: a rigid blade of small fused disks, leaning forward (MODEL.md, "The plow").
struct PlowParams {
    bool enabled = true;
    PlowMode mode = PlowMode::fixed;
    double bladeLength = 12.0;        ///< L_b, tip to upper edge (unit: d)
    double angleOfAttack = 45.0;      ///< alpha to the horizontal (unit: degrees, 0 < alpha < 180)
    double diskDiameter = 0.1;        ///< diameter of the fused blade disks (unit: d)
    double diskSpacingFraction = 0.5; ///< centre spacing / disk diameter (dimensionless)
    double speed = 4.0;               ///< constant horizontal speed v (unit: sqrt(g d))
    double tipDepth = 3.0;            ///< target tip height below the measured bed surface (unit: d)
    double startClearance = 1.0;      ///< tip starts this far above the surface (unit: d)
    double loweringSpeed = 0.25;      ///< vertical speed while lowering (unit: sqrt(g d))
    double startX = 0.0;              ///< initial tip x (unit: d)
    double amplitude = 0.5;           ///< oscillating: A of the tip height's oscillation (unit: d)
    double frequency = 0.05;          ///< oscillating: f (unit: sqrt(g / d)), cycles per unit time
    double bladeMass = 20.0;          ///< free: M_p, the blade's mass in its vertical motion (unit: m̄)
    double springStiffness = 0.0;     ///< free: k_p of the spring to the hold height; 0: none (unit: m̄ g / d)
    double springDamping = 0.0;       ///< free: c_p of the damper on the vertical velocity; 0: none (unit: m̄ sqrt(g / d))

    static constexpr ParamRange bladeLengthRange = ParamRange::above(0);  ///< and shorter than half the domain
    static constexpr ParamRange angleOfAttackRange = ParamRange::between(0, 180, true, true);
    static constexpr ParamRange diskDiameterRange = ParamRange::between(0.01, 1, true, false);
    static constexpr ParamRange diskSpacingFractionRange = ParamRange::between(0.1, 1, true, false);
    static constexpr ParamRange speedRange = ParamRange::between(-100, 100, true, true);
    static constexpr ParamRange tipDepthRange = ParamRange::finite();
    static constexpr ParamRange loweringSpeedRange = ParamRange::above(0);
    static constexpr ParamRange amplitudeRange = ParamRange::atLeast(0);
    static constexpr ParamRange frequencyRange = ParamRange::atLeast(0);
    static constexpr ParamRange bladeMassRange = ParamRange::above(0);
    static constexpr ParamRange springStiffnessRange = ParamRange::atLeast(0);
    static constexpr ParamRange springDampingRange = ParamRange::atLeast(0);
};

/// How plowed mass and the avalanche angle are measured (MODEL.md, "Measurements").
struct MeasurementParams {
    double profileBinWidth = 1.0;     ///< column width of the surface profile (unit: d)
    int profileInterval = 50;         ///< refresh the surface profile every this many steps
    double defaultAvalancheAngle = 25.0;  ///< theta used until a slip face is measured (unit: degrees)
    double contactGapTolerance = 2.0; ///< largest gap in blade contacts still counted in l (unit: d)

    static constexpr ParamRange profileBinWidthRange = ParamRange::above(0.2);
    static constexpr ParamRange profileIntervalRange = ParamRange::atLeast(1);
    static constexpr ParamRange defaultAvalancheAngleRange = ParamRange::between(0, 90, true, true);
};

/// Everything a simulation needs.
struct SceneParams {
    std::string name = "scene";
    GrainParams grains;
    MaterialParams material;
    DomainParams domain;
    NumericsParams numerics;
    PreparationParams preparation;
    PlowParams plow;
    MeasurementParams measurement;
};

}  // namespace furrow
