// furrow — internals of World: the model, the state and the per-step scratch, and the stages.
//
// A step runs these stages in a fixed order (velocity Verlet, MODEL.md "Integration"):
//   1. kickDrift      v(n+1/2) = v(n) + a(n) dt/2;  x(n+1) = x(n) + v(n+1/2) dt      (integrate.cpp)
//   2. movePlow       imposed plow kinematics, blade disk positions                    (plow.cpp)
//   3. rebuild        Verlet list from a cell grid when the skin is used up, sort      (neighbor_list.cpp)
//   4. contactForces  pair forces at x(n+1) with the half-step velocities v(n+1/2)     (contacts.cpp)
//   5. gatherKick     per-body force sums, v(n+1) = v(n+1/2) + a(n+1) dt/2, energies   (integrate.cpp)
//   6. bookDissipation P_c, P_f of the forces F(n+1) with the full-step v(n+1)           (contacts.cpp)
//   7. measure        lift, drag, plowed mass, ledger, blow-up guard                   (observables.cpp)
// Damping and slip in the force use the half-step velocity v(n+1/2). The two half kicks around
// t(n+1) change the kinetic energy by exactly F(n+1) . v(n+1) dt, so the ledger books the dissipated
// powers with the full-step velocity and integrates them (and P_i) with the trapezoidal rule; what
// is left over is the O(dt^2), bounded mismatch of the elastic energy, not a drift.
#pragma once

#include <cstdint>
#include <vector>

#include "furrow/world.h"
#include "thread_pool.h"

namespace furrow {

/// Grains per chunk of every parallel loop. Fixed, so chunk sums do not depend on the thread count.
inline constexpr int kChunkSize = 256;

/// Per-chunk partial sums, merged in chunk order. Padded to its own cache lines.
struct alignas(64) ChunkSums {
    double elastic = 0;
    double collisionalPower = 0;
    double frictionalPower = 0;
    double injectedPower = 0;
    double maxOverlapFraction = 0;
    double translationalKinetic = 0;
    double rotationalKinetic = 0;
    double gravitational = 0;
    double momentumX = 0;
    double areaMass = 0;
    double maxDisplacement2 = 0;
    std::int64_t contacts = 0;
};

/// Half Verlet list in compressed rows: grain i's partners j > i are partner[start[i] .. start[i+1]).
/// Non-grain bodies (floor, plow) have indices above every grain, so each grain–body pair is in the
/// grain's row. reversePair lists, for every body, the pairs in which it is the partner, in pair order:
/// the j-side forces are gathered from there, so no two threads write one body.
struct NeighborList {
    std::vector<std::int32_t> start;
    std::vector<std::int32_t> partner;
    std::vector<std::int32_t> row;          ///< the row's grain i of each pair (the kernel runs over pairs)
    std::vector<std::int32_t> reverseStart;
    std::vector<std::int32_t> reversePair;
    std::vector<std::int32_t> reverseRow;   ///< the row's grain of each reversePair entry
    std::vector<double> pairFx, pairFy, pairTangential;  ///< force on i (the row's grain), F_t along t
    std::vector<double> springStretch;                   ///< per pair, spring model only
    std::vector<double> pairCollisionalPower, pairFrictionalPower;  ///< per pair, when recording
    /// For the energy ledger: the contact normal and the dissipative part of the normal force,
    /// F_n - k_n delta. bookDissipation() multiplies it and F_t by the full-step velocities.
    std::vector<double> pairNormalX, pairNormalY, pairNormalDamping;
    std::vector<double> pairSpringPower;  ///< spring model, when recording: d/dt of ½ k_t xi² per pair
    std::vector<double> referenceX, referenceY;           ///< grain positions at the last build
    double referencePlowX = 0, referencePlowY = 0;
    std::int64_t builds = 0;
    bool valid = false;     ///< rows are up to date (else the next step rebuilds)
    bool hasPairs = false;  ///< rows (and spring stretches) refer to the current body order

    // Cell grid and per-chunk build buffers, reused.
    std::vector<std::int32_t> cellStart, cellBody, bodyCell;
    std::vector<std::vector<std::int32_t>> chunkPartners;
    std::vector<std::int32_t> rowCount, fill;
};

struct World::Impl {
    Model model;
    State state;
    Observables observables;
    ThreadPool pool;
    NeighborList list;

    // Per-grain constants derived from the radius (permuted with the grains by the sort).
    std::vector<double> mass, invMass, invInertia;
    std::vector<double> invRadius;  ///< every body, refreshed at each list build
    std::vector<ChunkSums> chunkSums;
    std::vector<ContactHistory> pendingHistory;  ///< from restoreState, applied at the next rebuild
    bool recordContacts = false;
    bool lastStepRecorded = false;  ///< the per-contact powers in the list are from the last step
    std::vector<double> profileTop, profileScratch;  ///< surface-profile buffers, reused
    /// Flat-wall contact of each grain at the last step, when recording: normal and tangential force, powers.
    std::vector<double> wallNormalForce, wallTangentialForce, wallCollisionalPower, wallFrictionalPower;
    /// Flat-wall contact of each grain: F_n - k_n delta and F_t, for the ledger (0: no contact).
    std::vector<double> wallNormalDamping, wallTangentialDamping;
    std::vector<double> wallSpringPower;  ///< spring model, when recording: d/dt of the wall spring's energy


    explicit Impl(const SceneParams& scene);

    int chunkCount() const { return (state.grainCount + kChunkSize - 1) / kChunkSize; }
    void resizeBodies(bool keepPairs = false);
    void deriveGrainConstants();

    // Stages (see the note at the top).
    void kickDrift();
    void movePlow();
    void rebuildIfNeeded();
    void rebuild(bool allowSort = true);
    void sortGrains();
    void contactForces(bool advanceHistory = true);
    void bookDissipation();  ///< P_c and P_f with the full-step velocities v(n+1) (after the kick)
    void sumBodyEnergies();  ///< kinetic and potential energies of the state as it is (no kick)
    void gatherKick(bool kick);
    void measure(bool integrateLedger);
    void computeForces();  ///< forces at the current state with no kick (after preparation)

    // Plow and measurements.
    void updatePlowDisks();
    void refreshSurfaceProfile();
    double measureSurfaceHeight() const;
    double measurePackingFraction(double surface) const;
    std::string blowUpMessage(const std::string& what) const;
    void stepOnce();
};

}  // namespace furrow
