// furrow — the simulation state: plain arrays, saved and restored exactly.
//
// Design note: bodies live in one structure-of-arrays, in three contiguous ranges,
//   [0, grainCount)                         dynamic grains (integrated),
//   [grainCount, grainCount + floorCount)   frozen floor grains (never move),
//   [.. , bodyCount)                        plow disks (kinematic: position imposed).
// so one neighbour list and one contact kernel serve every contact kind, and the hot loops run over
// the grains only. Dynamic grains are reordered by a periodic spatial sort; grainId keeps each
// grain's identity across sorts (outputs are written in id order).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <vector>

namespace furrow {

/// Phase of the plow's imposed motion.
enum class PlowPhase : std::int32_t {
    lowering = 0,  ///< moving at the lowering speed towards the target tip height (down; up after setTipDepth)
    holding = 1,   ///< at depth: held at the target tip height (fixed), oscillating about it, or free (plow.mode)
};

/// The plow's imposed kinematics (a rigid body with prescribed velocity, no rotation).
struct PlowState {
    double tipX = 0;          ///< tip x, not wrapped (unit: d)
    double tipY = 0;          ///< tip height (unit: d)
    double velocityX = 0;     ///< (unit: sqrt(g d))
    double velocityY = 0;     ///< (unit: sqrt(g d))
    double targetTipY = 0;    ///< tip height held after lowering; the oscillation's centre and the free blade's reference (unit: d)
    PlowPhase phase = PlowPhase::lowering;
    /// When the hold began (oscillating: the sine's time origin; free: when the blade was released) (unit: sqrt(d / g))
    double holdStartTime = 0;
    /// Free blade: the vertical force on it at the current state, grains' lift + weight + spring + damper
    /// (the next step's first kick uses it, as a grain's uses fy) (unit: m̄ g)
    double bladeForceY = 0;
};

/// Running integrals of the energy budget (MODEL.md, "Energy").
struct EnergyLedger {
    double initialEnergy = 0;            ///< total energy when the ledger was started (unit: m̄ g d)
    double injectedWork = 0;             ///< integral of P_i (unit: m̄ g d)
    double collisionalDissipation = 0;   ///< integral of P_c (unit: m̄ g d)
    double frictionalDissipation = 0;    ///< integral of P_f (unit: m̄ g d)
    double lastInjectedPower = 0;        ///< P_i at the last step, for the trapezoidal rule (unit: m̄ g sqrt(g d))
    double lastCollisionalPower = 0;     ///< P_c at the last step
    double lastFrictionalPower = 0;      ///< P_f at the last step
    /// Free blade: integral of the damper's dissipated power c_p v² (unit: m̄ g d)
    double bladeDampingDissipation = 0;
    double lastBladeDampingPower = 0;    ///< the damper's power at the last step (unit: m̄ g sqrt(g d))
    /// Adaptive activity: kinetic energy the grains had when they fell asleep (their velocities are set
    /// to zero then), booked as dissipated (unit: m̄ g d)
    double sleepDissipation = 0;
};

/// Tangential-spring history of one contact, keyed by the grains' ids (spring model only).
struct ContactHistory {
    std::int32_t idA = 0;    ///< id of one body (grain id, or -1 - k for non-grain body k)
    std::int32_t idB = 0;
    double springStretch = 0;  ///< xi, accumulated tangential slip (unit: d)
};

struct State {
    std::int32_t grainCount = 0;
    std::int32_t floorCount = 0;
    std::int32_t plowDiskCount = 0;

    // Per body (bodyCount = grainCount + floorCount + plowDiskCount).
    std::vector<double> x, y;          ///< centre (unit: d); x in [0, L) after each list rebuild
    std::vector<double> vx, vy;        ///< velocity (unit: sqrt(g d))
    std::vector<double> spin;          ///< angular velocity, counter-clockwise (unit: sqrt(g / d))
    std::vector<double> radius;        ///< (unit: d)
    std::vector<double> fx, fy;        ///< total force at the current positions (unit: m̄ g)
    std::vector<double> torque;        ///< (unit: m̄ g d)
    std::vector<std::int32_t> grainId; ///< identity of each dynamic grain (grains only)

    /// Arc length of each plow disk from the tip along the blade (unit: d).
    std::vector<double> plowDiskArc;
    /// Wall-contact spring stretch per grain (flat wall + spring model only) (unit: d).
    std::vector<double> wallSpringStretch;

    /// Adaptive activity, per grain: steps the grain has been quiet (below numerics.sleep_speed), up to
    /// the hold time's steps; kAsleep for a sleeping grain (not integrated, velocity and spin exactly 0).
    /// Empty: every grain awake (activity = "all", or a state file from before version 4).
    std::vector<std::int32_t> quietSteps;
    /// Gear predictor-corrector only (else empty): the higher derivatives of each grain's motion, in
    /// kGearHistoryRows rows of grainCount (row-major: row k * grainCount + grain): the acceleration
    /// a_x, a_y, its first and second time derivatives (x, y), then the spin's first, second and third
    /// time derivatives (units: sqrt(g d), or sqrt(g/d) for the spin, per power of sqrt(d/g)).
    /// Empty in a Gear run means "start from the forces" (a = F/m, higher derivatives 0).
    std::vector<double> gearHistory;

    /// Spring-model contact histories; filled by World::captureState, consumed by World::restoreState.
    std::vector<ContactHistory> contactHistory;

    /// Where the neighbour list was last built (grain positions, plow tip) and how many builds ran:
    /// restoreState rebuilds the very same list from these, so a run resumed from any step continues
    /// bit-identically. Filled by World::captureState; empty means "build a fresh list".
    std::vector<double> listReferenceX, listReferenceY;
    double listReferencePlowX = 0, listReferencePlowY = 0;
    std::int64_t listBuilds = 0;

    PlowState plow;
    EnergyLedger ledger;

    double time = 0;                   ///< (unit: sqrt(d / g))
    std::int64_t step = 0;
    double bedSurfaceHeight = 0;       ///< measured after preparation (unit: d)
    double bedPackingFraction = 0;     ///< bulk packing fraction measured after preparation
    double moundToeDistance = 0;       ///< tip to toe of the mound, from the last surface profile (unit: d)
    double plowedSurfaceHeight = 0;    ///< surface the plow leaves behind it, from the last profile (unit: d)
    double avalancheAngle = 0;         ///< slip-face angle theta, running mean of the profiles (unit: degrees)

    std::int32_t bodyCount() const { return grainCount + floorCount + plowDiskCount; }
    std::int32_t firstPlowDisk() const { return grainCount + floorCount; }
};

/// quietSteps of a sleeping grain.
inline constexpr std::int32_t kAsleep = -1;
/// Rows of State::gearHistory per grain.
inline constexpr int kGearHistoryRows = 9;

/// A state the engine cannot continue from (arrays of the wrong length, non-finite values, bodies
/// outside the domain, ...): the message names the array or field, the index and the value.
class StateError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Largest body count a state may declare (bodyCount() stays a signed 32-bit int, with room for the
/// neighbour list's per-pair rows).
inline constexpr std::int64_t kMaxStateBodies = std::int64_t{1} << 24;

/// Throws StateError for the first structural problem of a state, whatever the scene: negative or
/// too large counts, an array whose length is not what the counts say, a non-finite value, a radius
/// that is not positive, grain ids that are not a permutation of 0..grainCount-1, a coordinate more
/// than kMaxStateCoordinate d from the origin, an unknown plow phase. (World::restoreState also checks
/// that the state fits the scene: see checkStateFits in world.h.)
void checkStateArrays(const State& state);

/// Largest |x| or |y| of a body that checkStateArrays accepts (unit: d): far beyond any bed, small
/// enough that the neighbour grid of a state stays a few million cells.
inline constexpr double kMaxStateCoordinate = 1e4;

/// A 64-bit FNV-1a hash of every bit of the dynamic state (positions, velocities, spins, forces,
/// time, plow, ledger), in grain-id order so that it does not depend on the spatial sort.
std::uint64_t stateHash(const State& state);

}  // namespace furrow
