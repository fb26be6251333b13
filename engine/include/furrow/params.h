// furrow — scene parameters: a plain struct, units in every field comment.
//
// Units (MODEL.md): mean grain diameter d, mean grain mass m̄, time sqrt(d/g).
// So g = 1, d = 1, m̄ = 1 and speeds are in sqrt(g d).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace furrow {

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
};

/// One grain given by hand (teaching and test scenes).
struct ExplicitGrain {
    double x = 0, y = 0;       ///< centre (unit: d)
    double radius = 0.5;       ///< (unit: d)
    double vx = 0, vy = 0;     ///< velocity (unit: sqrt(g d))
    double spin = 0;           ///< angular velocity, counter-clockwise positive (unit: sqrt(g / d))
};

/// The grains: either a random polydisperse bed or an explicit list.
struct GrainParams {
    int count = 2000;                 ///< number of grains of a prepared bed
    double polydispersity = 0.2;      ///< p: diameters uniform in [d(1-p), d(1+p)] (dimensionless, 0 <= p < 1)
    std::vector<ExplicitGrain> explicitGrains;  ///< if not empty, these grains and no preparation
};

/// Periodic domain and floor.
struct DomainParams {
    double length = 60.0;             ///< periodic length L in x (unit: d)
    double gravity = 1.0;             ///< g (unit: g); 0 for collision tests
    FloorKind floor = FloorKind::frozenGrains;
};

/// How the equations of motion are advanced (MODEL.md, "Integration"; each for translation and rotation).
enum class Integrator {
    velocityVerlet,   ///< second order, symplectic; the default (damping and slip use v(n+1/2))
    symplecticEuler,  ///< first order: v(n+1) = v(n) + a(n) dt, x(n+1) = x(n) + v(n+1) dt (the cheap baseline)
    gear,             ///< Gear's 5-value predictor-corrector: 4th order while the forces are smooth
};

/// Time step and neighbour search.
struct NumericsParams {
    Integrator integrator = Integrator::velocityVerlet;
    double timeStepOverTau = 0.01;    ///< dt / tau, tau = pi sqrt(m̄ / (2 k)) (dimensionless)
    double skin = 0.15;               ///< Verlet-list skin (unit: d)
    int sortInterval = 20;            ///< spatial sort every this many list rebuilds (0: never)
    int threads = 1;                  ///< worker threads; results are bit-identical for any count
    double maxOverlapFraction = 0.5;  ///< blow-up guard: overlap / smaller radius beyond this stops the run (blade contacts: overlap / twice the blade thickness)
};

/// Bed preparation: grains dropped from random positions and velocities, settled under gravity.
struct PreparationParams {
    std::uint64_t seed = 1;           ///< random seed; same seed, same bed
    double dropPackingFraction = 0.45;  ///< packing fraction of the initial loose lattice (dimensionless)
    double dropSpeed = 0.5;           ///< magnitude of the random initial velocities (unit: sqrt(g d))
    double settledKineticEnergy = 1e-4;  ///< stop when mean kinetic energy per grain is below (unit: m̄ g d)
    double maxSettleTime = 200.0;     ///< give up settling after this (unit: sqrt(d / g))
};

/// The plow: a rigid blade of small fused disks, leaning forward (MODEL.md, "The plow").
struct PlowParams {
    bool enabled = true;
    double bladeLength = 12.0;        ///< L_b, tip to upper edge (unit: d)
    double angleOfAttack = 45.0;      ///< alpha to the horizontal (unit: degrees, 0 < alpha < 180)
    double diskDiameter = 0.1;        ///< diameter of the fused blade disks (unit: d)
    double diskSpacingFraction = 0.5; ///< centre spacing / disk diameter (dimensionless)
    double speed = 4.0;               ///< constant horizontal speed v (unit: sqrt(g d))
    double tipDepth = 3.0;            ///< target tip height below the measured bed surface (unit: d)
    double startClearance = 1.0;      ///< tip starts this far above the surface (unit: d)
    double loweringSpeed = 0.25;      ///< vertical speed while lowering (unit: sqrt(g d))
    double startX = 0.0;              ///< initial tip x (unit: d)
};

/// How plowed mass and the avalanche angle are measured (MODEL.md, "Measurements").
struct MeasurementParams {
    double profileBinWidth = 1.0;     ///< column width of the surface profile (unit: d)
    int profileInterval = 50;         ///< refresh the surface profile every this many steps
    double defaultAvalancheAngle = 25.0;  ///< theta used until a slip face is measured (unit: degrees)
    double contactGapTolerance = 2.0; ///< largest gap in blade contacts still counted in l (unit: d)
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
