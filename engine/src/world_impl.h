// furrow — internals of World: the model, the state and the per-step scratch, and the stages.
//
// A step runs these stages in a fixed order (velocity Verlet, MODEL.md "Integration"):
//   1. kickDrift       v(n+1/2) = v(n) + a(n) dt/2;  x(n+1) = x(n) + v(n+1/2) dt     (integrate.cpp)
//   2. movePlow        plow kinematics (imposed; a free blade's kick and drift), disk positions (plow.cpp)
//   3. rebuildIfNeeded Verlet list from a cell grid when the skin is used up, sort      (neighbor_list.cpp)
//   4. contactForces   the contact law (pair_law.h) on every listed pair at x(n+1), v(n+1/2) (contacts.cpp);
//                      with the spring model its tangential damper sees v(n+1) predicted (DampingVelocities)
//   5. gatherKick      four stages fused per chunk (integrate.cpp):
//        gatherPairForces  per-body sums of the pair forces, gravity; in the same pass the dissipated
//                          powers' per-grain terms (GrainPowerTerms; adaptive: of the awake grains)
//        wallContacts      the flat wall's contacts (the same law, 1/r_j = 0), added to the body forces
//        kickAndSumBodies  v(n+1) = v(n+1/2) + a(n+1) dt/2, fused with the body sums (energies, M)
//        bookGrainPowers   the grains' P_c, P_f with their v(n+1), and the wall's (contacts.cpp; adaptive:
//                          adaptiveBodySums, the awake grains', in the kick's loop, activity.cpp)
//   5'. kickBlade      a free blade (plow.mode = "free"): its force F(n+1) (lift, weight, spring,
//                      damper) and second half kick; the disks then carry v(n+1)          (plow.cpp)
//   6. bookDissipation P_c, P_f of the forces F(n+1) with the full-step v(n+1): the boundary bodies'
//                      side of their pairs (5 booked the grains'); over the pair list only after an
//                      evaluation without a gather (placePlow) and for a recording's per-pair powers (contacts.cpp)
//   7. measure         merges the stages' sums: ledger, guard; at the last step of a step(n) call
//                      (and the profile's steps) also lift, drag, contact length, plowed mass (observables.cpp)
// Damping and slip in the force use the half-step velocity v(n+1/2). The two half kicks around
// t(n+1) change the kinetic energy by exactly F(n+1) . v(n+1) dt, so the ledger books the dissipated
// powers with the full-step velocity and integrates them (and P_i) with the trapezoidal rule; what
// is left over is the O(dt^2), bounded mismatch of the elastic energy, not a drift.
//
// The other integrators ([numerics] integrator) reuse the stages:
//   symplectic Euler: kickDrift kicks a whole step (v(n+1) = v(n) + a(n) dt, then x(n+1) = x(n) +
//     v(n+1) dt) and gatherKick does not kick; the forces of stage 4 see x(n+1), v(n+1).
//   Gear: gearPredict replaces kickDrift (a Taylor step of x, v, a, da/dt, d2a/dt2 and of the spin's
//     derivatives, State::gearHistory); stage 4 evaluates the law at the predicted x(n+1), v(n+1);
//     gatherKick runs the corrector (5c') in place of the kick. The spring model has no Gear path.
// Who writes and who reads each buffer is said above its declaration below.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <type_traits>
#include <vector>

#include "furrow/simd.h"
#include "furrow/world.h"
#include "thread_pool.h"

namespace furrow {

/// Grains per chunk of every parallel loop. Fixed, so chunk sums do not depend on the thread count.
inline constexpr int kChunkSize = 256;

// ---------------------------------------------------------------------------------------------
// Per-chunk sums. Each stage owns one struct: it overwrites its chunk's entry (no stage adds to
// another's), and measure() merges them in one place, in chunk order (observables.cpp, mergeChunkSums).
// Each is padded to its own cache lines so neighbouring chunks do not share one.

/// Written by kickDrift; read by rebuildIfNeeded (reset by rebuild).
struct alignas(64) DriftSums {
    double maxDisplacement2 = 0;  ///< largest squared displacement since the list's build (unit: d²)
};

/// Written by contactForces; read by measure.
struct alignas(64) PairSums {
    double elastic = 0;             ///< ½ k_n delta² + ½ k_t xi² over the chunk's pairs (unit: m̄ g d)
    double injectedPower = 0;       ///< plow force on the grains times the blade's velocity (unit: m̄ g sqrt(g d))
    double maxOverlapFraction = 0;  ///< delta over the smaller radius (plow: see contacts.cpp)
    double contacts = 0;            ///< pairs in contact (a double: summed in lanes like the rest)
};

/// Written by wallContacts; read by measure. Zero without a flat wall.
struct alignas(64) WallSums {
    double elastic = 0;             ///< (unit: m̄ g d)
    double maxOverlapFraction = 0;  ///< delta / r_i
    double contacts = 0;
};

/// Written by kickAndSumBodies (the second half kick fused with these sums) or sumBodyEnergies; read by measure.
struct alignas(64) BodySums {
    double translationalKinetic = 0;  ///< (unit: m̄ g d)
    double rotationalKinetic = 0;     ///< (unit: m̄ g d)
    double gravitational = 0;         ///< (unit: m̄ g d)
    double momentumX = 0;             ///< sum m v_x (unit: m̄ sqrt(g d))
    double areaMass = 0;              ///< area method's plowed mass (unit: m̄)
};

/// Written by gatherKick's bookGrainPowers (adaptive: adaptiveBodySums) (the chunk's grains' side of their
/// pairs and their wall contacts) and bookDissipation (the boundary bodies' side), or, after an evaluation
/// without a gather, by bookDissipation alone (pairs, then the chunk's wall contacts); read by measure.
struct alignas(64) DissipationSums {
    double collisionalPower = 0;  ///< P_c (unit: m̄ g sqrt(g d))
    double frictionalPower = 0;   ///< P_f (unit: m̄ g sqrt(g d))
};

/// A boundary body's (floor grain's, blade disk's) sums over its pairs for its side of P_c and P_f: the
/// pairs' damping force -sum F_d n, sliding force -sum F_t t and sum F_t (the torque is -r times it).
/// Formed by World::Impl::boundaryForceTerms, booked with the body's v(n+1) by bookDissipation.
struct BoundaryForceTerms {
    double dampingX = 0, dampingY = 0, slidingX = 0, slidingY = 0, tangentialSum = 0;
};

/// The stages' per-chunk sums, one vector per stage, each of chunkCount() entries.
struct ChunkSums {
    std::vector<DriftSums> drift;
    std::vector<PairSums> pairs;
    std::vector<WallSums> wall;
    std::vector<BodySums> bodies;
    /// One entry per chunk, then one more: the boundary bodies' (floor grains', plow disks') side of their
    /// pairs when the powers are booked per body (GrainPowerTerms), else zero.
    std::vector<DissipationSums> dissipation;
    void resize(int chunks) {
        const size_t n = static_cast<size_t>(chunks);
        drift.assign(n, {});
        pairs.assign(n, {});
        wall.assign(n, {});
        bodies.assign(n, {});
        dissipation.assign(n + 1, {});
    }
};

// ---------------------------------------------------------------------------------------------
/// The pair list's topology: a half Verlet list in compressed rows. Grain i's partners j > i are
/// partner[start[i] .. start[i+1]). Non-grain bodies (floor, plow) have indices above every grain, so
/// each grain–body pair is in the grain's row. reversePair lists, for every body, the pairs in which it
/// is the partner, in pair order: the j-side forces are gathered from there, so no two threads write
/// one body. Written by rebuild (neighbor_list.cpp); read by every pair stage.
struct NeighborList {
    std::vector<std::int32_t> start;
    std::vector<std::int32_t> partner;
    std::vector<std::int32_t> row;          ///< the row's grain i of each pair (the kernels run over pairs)
    std::vector<std::int32_t> reverseStart;
    std::vector<std::int32_t> reversePair;
    std::vector<std::int32_t> reverseRow;   ///< the row's grain of each reversePair entry
    /// Spring model: the tangential history xi of each pair (unit: d). State, not scratch: written by
    /// contactForces when it advances, carried over to the new rows by rebuild, saved by captureState.
    std::vector<double> springStretch;
    std::vector<double> referenceX, referenceY;           ///< grain positions at the last build
    double referencePlowX = 0, referencePlowY = 0;
    std::int64_t builds = 0;
    /// Counts this World's builds (builds is the state's count and comes back with a restore): what the
    /// rows' derived tables (GatherRecords' slots) check before they are reused.
    std::uint64_t revision = 0;
    bool valid = false;     ///< rows are up to date (else the next step rebuilds)
    bool hasPairs = false;  ///< rows (and spring stretches) refer to the current body order

    // Cell grid and per-chunk build buffers, reused (rebuild's scratch). The grid of the last build
    // stays valid for bodies that have not moved since (adaptive activity's blade query).
    std::vector<std::int32_t> cellStart, cellBody, bodyCell;
    int gridNx = 0, gridNy = 0;
    double gridCellWidth = 0, gridCellHeight = 0, gridYMin = 0;
    std::vector<std::vector<std::int32_t>> chunkPartners;  ///< a chunk's new rows: the first (start's) entries; size = capacity
    std::vector<std::int32_t> rowCount;
    /// Per body chunk, its bodies' range of y (the grid's height); the cells' counting sort in shares of
    /// the bodies: per share its counts per cell, then where its bodies of each cell go; a counting sort's
    /// per-share range totals (shareStarts). Rebuild's scratch.
    std::vector<double> chunkYLow, chunkYHigh;
    std::vector<std::int32_t> cellShareCount, shareBase;
    /// The reverse index's counting sort in shares of rows: each share's first row, and per share its
    /// counts per partner, then where its entries of each partner go (rebuild's scratch).
    std::vector<std::int32_t> reverseShareRow, reverseShareCount;
    // Adaptive activity's reuse of rows (rebuild): the last build's rows, which chunks keep them, and
    // what the decision needs (per chunk: whether a grain moved since the build, and the x extent of
    // its grains now and then; the blade's x extent at the build).
    std::vector<std::int32_t> previousStart;
    std::vector<std::uint8_t> keepRows, chunkMoved;
    /// The last build's bodyCell, and per cell whether a moved body (a grain or a blade disk) is in it
    /// now or was at the last build: a grain of a searched chunk with no such cell around it keeps its row.
    std::vector<std::int32_t> previousBodyCell;
    std::vector<std::uint8_t> cellTouched;
    /// The chunks whose grains' sleeping-neighbour counts a build with kept rows recounts (scratch).
    std::vector<std::uint8_t> chunkRecount;
    std::vector<std::int32_t> recountChunks;
    std::vector<std::int32_t> searchWeight;  ///< the row search's weight of each chunk (ThreadPool::forChunks)
    std::vector<double> chunkLow, chunkHigh;
    double bladeLow = 0, bladeHigh = 0;
    int builtBodies = 0;  ///< bodies at the last build
    /// Per chunk: the other chunks whose rows hold a pair with one of its grains, ascending (adaptive
    /// activity: an awake chunk touches them).
    std::vector<std::vector<std::int32_t>> reverseChunks;
    /// Per chunk: the other chunks in which its rows' grain partners are, ascending (found with its rows:
    /// a chunk that keeps its rows keeps them; reverseChunks is their inverse).
    std::vector<std::vector<std::int32_t>> partnerChunks;
    std::vector<std::vector<std::int32_t>> farPartnerChunks;  ///< the row search's scratch for partnerChunks (per chunk)
    /// Adaptive activity: the grains the blade can come within the wake distance of before the next
    /// build (listBladeCandidates; the wake stage checks them).
    std::vector<std::int32_t> bladeCandidates;
    /// The chunks whose rows hold a pair with a blade disk, ascending (adaptive activity: the pair stage
    /// visits them at every step, the disks being always awake).
    std::vector<std::int32_t> plowChunks;
    std::vector<std::uint8_t> plowChunkMarks;  ///< rebuild's scratch for plowChunks (per chunk)
};

/// Per-pair results of the contact law at this step, one entry per listed pair (same index as
/// NeighborList::partner), in the law's precision ([numerics] precision): T = double, or T = float with
/// precision = "float" (each result stored as the float law computed it: the readers widen it, exactly,
/// so storing float loses nothing the double buffers kept and halves what the gather reads).
template <class T>
struct PairResults {
    using value_type = T;
    std::vector<T> forceX, forceY;   ///< force on the row's grain i (unit: m̄ g)
    std::vector<T> tangentialForce;  ///< F_t along t (unit: m̄ g)
    std::vector<T> normalX, normalY; ///< unit normal from j to i (0 where not in contact)
    std::vector<T> normalDamping;    ///< F_n - k_n delta (unit: m̄ g)
    std::vector<T> springPower;      ///< spring model: d/dt of ½ k_t xi² over the step (unit: m̄ g sqrt(g d))
    /// The six per-pair vectors (not springPower), for loops over all of them (a list build's copies).
    std::array<std::vector<T>*, 6> vectors() {
        return {&forceX, &forceY, &tangentialForce, &normalX, &normalY, &normalDamping};
    }
    /// Sized for `pairs`, all zero (springPower only with the spring model, else empty).
    void zero(size_t pairs, bool spring) {
        for (auto* v : vectors()) v->assign(pairs, T(0));
        if (spring) springPower.assign(pairs, T(0));
        else springPower.clear();
    }
};

/// The pair results of this step, in one of the two precisions. Written by contactForces (sized there,
/// `single` set from the scene). Read by: gatherKick (the forces per body, and the dissipated powers'
/// per-body terms, GrainPowerTerms), bookDissipation (normal, normalDamping, tangentialForce,
/// springPower: the boundary bodies' side and a recording's per-pair powers),
/// measure and kickBlade (force, for the plow's lift and drag), forEachContact (force, normalDamping).
/// The step whose kernel writes GatherRecords' lines without recording (activity = "all", one thread,
/// AVX-512: gatherKick reads the lines) writes normalX, normalY and tangentialForce only in the kernel's
/// blocks with a boundary partner (PairArrays::firstBoundary), the only pairs read for them then
/// (boundaryForceTerms); elsewhere they hold an earlier step's values. A new reader of them on that path
/// must set firstBoundary to 0 (contactForces).
struct PairForces {
    bool single = false;  ///< inFloat holds the results (else inDouble); the other is empty
    PairResults<double> inDouble;
    PairResults<float> inFloat;
    double forceX(size_t p) const { return single ? inFloat.forceX[p] : inDouble.forceX[p]; }
    double forceY(size_t p) const { return single ? inFloat.forceY[p] : inDouble.forceY[p]; }
    double normalDamping(size_t p) const { return single ? inFloat.normalDamping[p] : inDouble.normalDamping[p]; }
    bool hasSpringPower(size_t pairs) const {
        return (single ? inFloat.springPower.size() : inDouble.springPower.size()) == pairs && pairs > 0;
    }
    /// The list was rebuilt: every entry zero until contactForces runs (the spring's only if it had one).
    void zero(size_t pairs) {
        const bool spring = single ? !inFloat.springPower.empty() : !inDouble.springPower.empty();
        if (single) inFloat.zero(pairs, spring);
        else inDouble.zero(pairs, spring);
    }
    /// The buffers of precision T (inDouble or inFloat), e.g. the same precision of another PairForces
    /// inside visit: `other.results<typename std::decay_t<decltype(r)>::value_type>()`.
    template <class T>
    PairResults<T>& results() {
        if constexpr (std::is_same_v<T, float>) return inFloat;
        else return inDouble;
    }
    /// Calls f(results) with the buffers of this step's precision (a PairResults<double> or <float>).
    template <class Visit>
    decltype(auto) visit(Visit&& f) const {
        return single ? f(inFloat) : f(inDouble);
    }
    template <class Visit>
    decltype(auto) visit(Visit&& f) {
        return single ? f(inFloat) : f(inDouble);
    }
};

/// The dissipated powers' per-grain terms (adaptive activity: of the awake grains only), summed by the
/// force gather from the same pair entries as the forces, with the sign each pair acts on the grain (+ in its row, - as partner):
/// with them P_c = -sum_i v_i . dampingForce_i and P_f = -sum_i (v_i . slidingForce_i + w_i pairTorque_i)
/// - sum spring power, the pair sums of MODEL.md's P_c = (F_n - k_n delta) d(delta)/dt and
/// P_f = -F_t v_s regrouped by body (d(delta)/dt and v_s are linear in the two bodies' velocities), so
/// the powers need v(n+1) of each grain only and are booked right after its kick. Written by gatherKick
/// (gatherPairForces), read by the same chunk's bookGrainPowers or adaptiveBodySums; index: grain.
struct GrainPowerTerms {
    std::vector<double> dampingForceX, dampingForceY;  ///< sum of (F_n - k_n delta) n (unit: m̄ g)
    std::vector<double> slidingForceX, slidingForceY;  ///< sum of F_t t (unit: m̄ g)
    std::vector<double> pairTorque;                    ///< -r_i sum F_t (unit: m̄ g d)
};

/// The float pair kernel's per-body inputs ([numerics] precision = "float", activity = "all"): radius,
/// 1/radius, velocity and spin rounded to float, one entry per body, so the kernel gathers eight lanes per
/// instruction instead of two gathers of four doubles and a rounding. Written by contactForces at every
/// evaluation, read only by its kernel. Positions are not here: their differences are formed in double.
struct FloatPairInputs {
    std::vector<float> radius, invRadius, vx, vy, spin;
};

/// The AVX-512 double kernel's per-body inputs in one cache line a body (activity = "all"): x, y, v_x,
/// v_y, spin, radius, 1/radius, 0, from the state's doubles (the same values), so a block of eight pairs
/// loads sixteen records and transposes them instead of fourteen eight-lane gathers. Written by kickDrift
/// (the grains', as it drifts them) and contactForces (the rest, or all), read only by the kernel.
struct BodyRecords {
    std::vector<double> storage;  ///< kBodyRecordSize values a body, from a 64-byte boundary (records())
    /// kickDrift wrote the grains' records as it drifted them, at this step (State::step) with the list of
    /// this revision (NeighborList::revision: a build wraps and may sort the grains): if neither changed,
    /// contactForces fills only the other bodies' (floor grains, blade disks), else all of them.
    std::int64_t grainsStep = -1;
    std::uint64_t grainsListRevision = 0;
    double* records() {
        auto address = reinterpret_cast<std::uintptr_t>(storage.data());
        return storage.data() + ((64 - address % 64) % 64) / sizeof(double);
    }
};

/// The force gather's terms of each pair as one cache line, written by the AVX-512 kernel (the
/// regularized law, activity = "all", one thread: contactForcesAndGatherKick) with its results, in double
/// in either precision (float results widened, the products formed in double, as the gather forms them):
///   F_x, F_y, F_t, (F_n - k_n delta) n_x, (F_n - k_n delta) n_y, -F_t n_y, F_t n_x, 0
/// the eight terms gatherPairForces adds for the row's grain; the partner adds the line with every term
/// but F_t negated (a - b and a + (-b) are one IEEE operation). So the gather adds whole lines, eight
/// sums per instruction in the scalar order, instead of six loads from six arrays per pair: the same bits.
/// The chunks run in order, each chunk's kernel then its gather, so the lines live at once (from their
/// chunk's kernel to the gather of their partner's chunk) span a few chunks' pairs: they are kept in a
/// ring of a power of two lines, pair p at slot p & mask, sized at each list build for the widest such
/// span, and stay in cache from the kernel to the gather.
/// Written by contactForces (the ring's size: at the first evaluation after a build); read by gatherKick.
struct GatherRecords {
    std::vector<double> storage;     ///< slots x 8 values from a 64-byte boundary (lines())
    std::int32_t mask = 0;           ///< slots - 1 (slots: a power of two)
    std::uint64_t listRevision = 0;  ///< NeighborList::revision the ring is sized for (0: none yet)
    bool written = false;            ///< this evaluation's kernel wrote the lines (gatherKick reads them)
    double* lines() {
        auto address = reinterpret_cast<std::uintptr_t>(storage.data());
        return storage.data() + ((64 - address % 64) % 64) / sizeof(double);
    }
};

/// Per-pair dissipated powers, only while recording. Written by bookDissipation; read by forEachContact.
struct PairRecording {
    std::vector<double> collisionalPower, frictionalPower;  ///< (unit: m̄ g sqrt(g d))
};

/// The flat wall's contact with each grain (index: grain; zeros where a grain does not touch it).
/// Written by wallContacts (integrate.cpp), sized with the grains and permuted by sortGrains.
/// Read by bookDissipation or bookGrainPowers (normalDamping, tangentialForce, springPower) and forEachContact (all).
/// Empty without a flat wall.
struct WallContacts {
    std::vector<double> normalForce, tangentialForce;  ///< F_n and F_t, t = (-1, 0) (unit: m̄ g)
    std::vector<double> normalDamping;                 ///< F_n - k_n delta (unit: m̄ g)
    std::vector<double> springPower;                   ///< spring model: d/dt of ½ k_t xi² (unit: m̄ g sqrt(g d))
    /// Only while recording; written by bookDissipation (activity = "all": bookGrainPowers).
    std::vector<double> collisionalPower, frictionalPower;
};

/// Whether the wall's per-grain contacts are sized for this state (a flat wall and grains).
inline bool hasWallContacts(const State& state, const WallContacts& wall) {
    return wall.normalDamping.size() == static_cast<size_t>(state.grainCount) && state.grainCount > 0;
}

/// Spring model with velocity Verlet: the velocities the tangential damper sees at t(n+1), predicted
/// from the half step and the forces of step n, v(n+1/2) + dt/2 F(n)/m (the same for the spin); the
/// floor's and the plow's bodies keep their own (imposed) velocities. The damper then sees its
/// velocity to O(dt^2) instead of the half step's O(dt) lag (MODEL.md, "Integration"). Written by
/// predictDampingVelocities just before a step's contact stage; read by contactForces and wallContacts
/// of that step. When not predicted (other integrators, evaluations outside a step) the kernels read
/// the state's velocities.
struct DampingVelocities {
    bool predicted = false;
    std::vector<double> velocityX, velocityY, spinRate;  ///< per body (unit: sqrt(g d), sqrt(g / d))
    const double* vx(const State& s) const { return predicted ? velocityX.data() : s.vx.data(); }
    const double* vy(const State& s) const { return predicted ? velocityY.data() : s.vy.data(); }
    const double* spin(const State& s) const { return predicted ? spinRate.data() : s.spin.data(); }
};

/// Runs [begin, end) of consecutive grains of an ascending list, as begin0, end0, begin1, end1, ...
struct GrainRuns {
    std::vector<std::int32_t> bounds;
    void clear() { bounds.clear(); }
    /// Appends grain i (after the last one appended).
    void add(std::int32_t i) {
        if (!bounds.empty() && bounds.back() == i) bounds.back() = i + 1;
        else bounds.insert(bounds.end(), {i, i + 1});
    }
};

// ---------------------------------------------------------------------------------------------
/// Adaptive activity (numerics.activity = "adaptive", MODEL.md "Adaptive activity"): a small layer
/// the stages consult, kept apart from them. Per body, flags say who is awake (a plow disk always is,
/// a floor grain never) and who fell asleep at this step (its pairs are evaluated once more, at zero
/// velocity, so every pair of two sleeping grains holds its static force). Per chunk, the awake grains
/// in index order (what the integrator loops over), whether the pair stage visits the chunk (a pair
/// in its rows has an awake or fresh end) and caches of what does not change while a chunk sleeps
/// (the sums of its pairs of two sleeping grains, its gravitational energy, its extent, the largest
/// displacement of its sleeping grains). Every cache is a function of the state, recomputed when an
/// event (sleep, wake, list build, restore) touches its chunk, so a resumed run continues bit-identically.
/// Written by activity.cpp (sleepStage, wakeStage) and by rebuild; read by every stage.
struct Activity {
    static constexpr std::uint8_t kAwake = 1;  ///< integrated this step
    static constexpr std::uint8_t kFresh = 2;  ///< fell asleep at the start of this step
    bool enabled = false;
    bool fullPass = true;                 ///< every chunk and pair this step (after a build or a restore)
    std::vector<std::uint8_t> bodyFlags;  ///< per body
    /// Per pair (the list's order, + 8 bytes of slack): its ends' bodyFlags
    /// OR-ed, the pair kernel's test of a block (pairActivityLanes). Made for every row when the list
    /// revision is not pairFlagsRevision (contactForcesAdaptive), and for a chunk's rows when its caches
    /// are (refreshChunkCaches: a sleep or wake marks the chunks whose rows hold the grain's pairs); the
    /// fresh bits go after the contact stage that evaluates them. Pairs that carry a fresh bit a step
    /// longer would only be evaluated once more at rest: the same results.
    std::vector<std::uint8_t> pairFlags;
    std::uint64_t pairFlagsRevision = ~std::uint64_t{0};
    std::vector<std::vector<std::int32_t>> chunkAwake;  ///< per chunk: its awake grains, ascending
    /// Per chunk: the same grains as runs of consecutive ones (the stages' loops over ranges, forEachRun),
    /// made with chunkAwake.
    std::vector<GrainRuns> chunkRuns;
    std::vector<std::uint8_t> chunkChanged;  ///< per chunk: an event since its lists and caches were made
    std::vector<std::uint8_t> chunkTouched;  ///< per chunk: the pair and wall stages visit it this step
    std::vector<std::int32_t> touchedChunks; ///< the touched chunks, ascending
    /// The loops' weights of their chunks (ThreadPool::forChunks with weights, chunkWeight): of the
    /// touched chunks (the pair, gather and dissipation loops; one entry more, the gather loop's last
    /// task: the boundary bodies' terms), and of the sleep stage's or the drift's.
    std::vector<std::int32_t> touchedWeight, loopWeight;
    /// Where the adaptive loops cut the threads' shares (ThreadPool::forChunksInShares): share t + 1
    /// starts at the first chunk of a loop's list >= shareSplit[t]. Cut once per step by weighTouched
    /// from the touched chunks' weights, for the contact stage's loops and the next step's sleep tests
    /// and drift: every loop then keeps a chunk on the same thread (its grains' data on one core) where
    /// each loop's own weights would cut each at another chunk. Empty (one thread, before the first
    /// contact stage): the loops cut by their weights. Which thread runs a chunk changes no result.
    std::vector<std::int32_t> shareSplit;
    std::vector<std::int32_t> shareEnds;  ///< scratch: shareSplit as the ends of one loop's shares (sharesOf, weighTouched)
    std::vector<std::int32_t> shareWeight;  ///< weighTouched's scratch: the weights its cut is made from
    /// The contact stage's one loop (kernelsThenGathers): its tasks in the order the threads claim them
    /// (2k: the pair kernel of touched chunk k, 2k + 1: its gather and kick; the last: the boundary task),
    /// its shares' ends, and per chunk the loop's number once its kernel is done.
    std::vector<std::int32_t> contactOrder, contactShareEnds;
    std::vector<std::int32_t> contactShare;  ///< scratch, per chunk: the share its tasks are in (-1: not touched)
    std::vector<std::uint8_t> gatherWaits;   ///< scratch, per chunk: 1 if its gather waits for another share's kernel
    std::unique_ptr<std::atomic<std::uint32_t>[]> kernelDone;
    size_t kernelDoneSize = 0;
    std::uint32_t contactLoop = 0;
    std::vector<std::int32_t> awakeChunks;   ///< chunks with awake grains, ascending
    std::vector<std::int32_t> freshGrains;   ///< grains that fell asleep at the start of this step
    // Caches per chunk (of its sleeping grains / its pairs of two sleeping bodies).
    std::vector<PairSums> frozenPairs;
    std::vector<double> gravitational;                 ///< sum m g y over the chunk's grains (unit: m̄ g d)
    std::vector<double> sleepingDisplacement2;         ///< largest squared displacement since the list's build (unit: d²)
    std::vector<double> extentXMin, extentXMax, extentYMax;  ///< the chunk's grains' centres (unit: d)
    std::vector<std::vector<std::int32_t>> chunkCandidates;  ///< per chunk: sleep or wake candidates (scratch)
    /// Per grain: its listed neighbours that are grains and not awake (the wake stage skips a grain with
    /// none). Right for the awake grains only (the others' are not read): counted at each list build and
    /// when a grain wakes, kept up to date at each sleep and wake.
    std::vector<std::int32_t> sleepingNeighbors;
    std::vector<std::int32_t> scratchChunks, woken;    ///< the stages' scratch lists
    /// The awake grains' quiet counters of this step (index: grain), written by sleepStage's loop and
    /// copied to State::quietSteps by kickDriftAdaptive's (countersPending: not yet copied).
    std::vector<std::int32_t> nextQuietSteps;
    bool countersPending = false;
    /// The next sleep stage's counters, formed early by the kick's loop (adaptiveBodySums) from the
    /// same v(n+1) and counters, into nextQuietSteps, with per chunk its awake grains quiet for the hold
    /// time (ascending). Valid for the sleep stage of step countersStep only, with the list revision,
    /// hold and sleep speed they were formed with (else sleepStage forms them itself: a restore, a
    /// build or a live setter between the steps).
    std::vector<std::vector<std::int32_t>> chunkHeld;
    std::int64_t countersStep = -1;
    std::uint64_t countersRevision = 0;
    std::int32_t countersHold = 0;
    double countersSpeed2 = 0;
    /// kickDriftAdaptive found the wake stage's candidates of its chunks (driftChunks, ascending) with
    /// the list of this build (NeighborList::builds; -1: not found). wakeStage uses them if no build came between.
    std::int64_t wakeCandidatesBuild = -1;
    std::vector<std::int32_t> driftChunks;
    /// Chunks whose rows a list build made anew without a full pass (rebuild keeps the others' rows and
    /// pair forces): every pair of theirs is evaluated at the next contact stage (so a pair of two
    /// sleeping bodies gets its static force back), then the marks are cleared.
    std::vector<std::uint8_t> chunkFull;
    std::vector<std::int32_t> fullChunks;
    std::int32_t awakeCount = 0;
};

/// A stage's work on one chunk, called by another stage's loop over the chunks (contactForces runs the
/// gather's after each chunk's kernel, contactForcesAndGatherKick): a callable by reference, so nothing
/// is allocated per step. The callable must outlive the loop.
struct ChunkTask {
    void (*call)(void*, int) = nullptr;
    void* context = nullptr;
    template <class Task>
    static ChunkTask of(Task& task) {
        return {[](void* c, int chunk) { (*static_cast<Task*>(c))(chunk); }, &task};
    }
    void operator()(int chunk) const { call(context, chunk); }
    explicit operator bool() const { return call != nullptr; }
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
    ChunkSums chunkSums;
    PairForces pairForces;
    GrainPowerTerms grainPowers;
    /// gatherKick booked the grains' side of this evaluation's powers (set there, cleared by
    /// contactForces): bookDissipation then adds only the boundary bodies' side.
    bool grainPowersBooked = false;
    /// The boundary bodies whose side of their pairs' powers bookDissipation books: the floor grains
    /// with a velocity (none in a bed furrow prepares: they are frozen; only a state file could give
    /// them one), then the blade's disks, in body order; only those with a listed pair. Listed once per
    /// list revision (every new state brings a build before the next booking), by listBoundaryBodies.
    std::vector<std::int32_t> boundaryBodies;
    std::uint64_t boundaryBodiesRevision = ~std::uint64_t{0};
    /// Each boundary body's BoundaryForceTerms (they do not depend on its velocity): formed by
    /// gatherKickAdaptive's loop as one more task (boundaryTermsFormed, cleared by contactForces), else
    /// by bookDissipation on the calling thread. Same sums either way.
    std::vector<BoundaryForceTerms> boundaryTerms;
    std::int32_t boundaryPairs = 0;     ///< the boundary bodies' pairs (the gather loop's weight of their task)
    bool boundaryTermsFormed = false;
    bool boundaryPowersBooked = false;  ///< and chunkSums.dissipation's boundary entry from them (not a free blade)
    void listBoundaryBodies();
    /// boundaryTerms[k] for k in [0, boundaryBodies.size()), from this evaluation's pair results.
    void boundaryForceTerms();
    /// The boundary bodies' side of P_c and P_f from boundaryTerms and their v(n+1), in body order.
    DissipationSums boundaryPowers() const;
    /// Adaptive activity: this step's kinetic energies, potential energy and momentum are left to
    /// measure, which forms them only when it publishes outputs (set by stepOnce, read by
    /// adaptiveBodySums, cleared by measure). The ledger's powers are formed at every step regardless.
    bool bodyEnergiesDeferred = false;
    FloatPairInputs floatInputs;
    BodyRecords bodyRecords;
    GatherRecords gatherRecords;
    PairRecording pairRecording;
    WallContacts wall;
    DampingVelocities damping;
    std::vector<ContactHistory> pendingHistory;  ///< from restoreState, applied at the next rebuild
    bool recordContacts = false;
    bool lastStepRecorded = false;  ///< pairRecording and wall powers are from the last step
    std::vector<double> profileTop, profileScratch, profileFitTop;  ///< surface-profile buffers, reused
    std::vector<double> profileBlockTop;  ///< the column tops of each block of grains (refreshSurfaceProfile)
    std::vector<double> chunkAreaMass;    ///< adaptive: each chunk's area-method mass (measure, outputs steps)
    Activity activity;
    /// The pair kernel's instruction set (furrow/simd.h), chosen when the World is made; read by contactForces.
    SimdPath simd = selectSimdPath();

    explicit Impl(const SceneParams& scene);

    int chunkCount() const { return (state.grainCount + kChunkSize - 1) / kChunkSize; }
    void resizeBodies(bool keepPairs = false);
    void deriveGrainConstants();

    // Stages (see the note at the top).
    double firstKickTime() const;   ///< the kick before the drift: dt/2 (Verlet), dt (symplectic Euler)
    double secondKickTime() const;  ///< the kick after the forces: dt/2 (Verlet), else 0
    void kickDrift();
    void ensureReferencePositions();  ///< the list's reference positions, from the current ones if the list is not valid
    void gearPredict();  ///< Gear's predictor (in place of kickDrift); starts the history if it has none
    void movePlow();
    void rebuildIfNeeded();
    void rebuild(bool allowSort = true);
    void sortGrains();
    /// The contact law on every listed pair: writes pairForces, chunkSums.pairs and (advancing) the
    /// spring histories. With afterChunk, each chunk's kernel (adaptive: each touched chunk's) is followed
    /// by afterChunk(chunk) once the kernels it reads are done: with activity = "all" or one thread in
    /// chunk order on the calling thread (contactForcesAndGatherKick); adaptive on more threads in one
    /// loop (kernelsThenGathers); adaptive, afterChunk(chunkCount()) after every kernel (the boundary task).
    void contactForces(bool advanceHistory = true, ChunkTask afterChunk = {});
    /// Stages 4 and 5: contactForces, then gatherKick(kick). On one thread they run chunk by chunk
    /// (adaptive: the touched chunks), a chunk's kernel and then its gather and kick, while the chunk's pair results
    /// are still in cache: every pair of a grain is in the row of a grain at or below it (partners
    /// j > i), so when the kernel of chunks 0..c has run, chunk c's pairs all have their results; and the
    /// kick of chunk c changes only its own grains, which no later chunk's kernel reads. The same
    /// arithmetic in the same order as the two loops: the same bits. Adaptive on more threads: the same
    /// in one loop, a chunk's gather and kick once the kernels it reads are done (kernelsThenGathers).
    void contactForcesAndGatherKick(bool kick);
    /// Fills `damping` with the predicted velocities and marks them predicted (velocity Verlet with the
    /// spring model; stepOnce clears the mark after the step's wall contacts).
    void predictDampingVelocities();
    /// P_c and P_f with the full-step velocities v(n+1) (after the kick): writes chunkSums.dissipation,
    /// and pairRecording and the wall's powers while recording. After gatherKick's per-grain booking
    /// (grainPowersBooked) only the boundary bodies' side and the recording; else every pair and wall
    /// contact (an evaluation without a gather).
    void bookDissipation();
    /// bookDissipation's pairwise loop (pairPowersRun, wallPowersRun) over the pairs and wall contacts
    /// (adaptive: of the touched chunks, an awake end only); book: the chunks' sums into
    /// chunkSums.dissipation, else only the recording (an adaptive step booked per body).
    void bookPairwise(bool book);
    /// The powers of the grains [begin, end) of one chunk from GrainPowerTerms and their v(n+1), plus
    /// their wall contacts' (and, recording, the wall's per-grain powers); springPower: the chunk's
    /// pairs' sum. Called by gatherKick after the chunk's kick.
    DissipationSums bookGrainPowers(int begin, int end, double springPower);
    /// Sizes GrainPowerTerms and, recording, the wall's per-grain powers (gatherKick, before its chunks).
    void prepareGrainPowers();
    /// Kinetic and potential energies of the state as it is (no kick): writes chunkSums.bodies.
    void sumBodyEnergies();
    /// Stages 5a-c, fused per chunk: writes the body forces, wall, chunkSums.wall and chunkSums.bodies,
    /// and (when kick) the velocities, or Gear's corrected state. kick also advances the wall's springs.
    /// withContactForces: contactForces runs first, chunk by chunk with these stages (contactForcesAndGatherKick).
    void gatherKick(bool kick, bool withContactForces = false);
    /// Merges the stages' sums: the guard and (integrateLedger) the ledger at every step; with outputs
    /// also what only outputs read (lift, drag, contact length, the plowed masses, the blade disks'
    /// forces), and the surface profile at its interval. Without outputs, observables keep the last
    /// measured step's values.
    void measure(bool integrateLedger, bool outputs = true);
    void computeForces();  ///< forces at the current state with no kick (after preparation)

    // Plow and measurements.
    void updatePlowDisks();
    /// The plow is free and at depth (plow.mode = "free", PlowPhase::holding): its height is integrated.
    bool bladeIsFree() const;
    /// The grains' vertical force on the blade from this step's pair forces (unit: m̄ g).
    double bladeLift() const;
    /// Stage 5' (see the note at the top): writes plow.bladeForceY, plow.velocityY, the disks' vy and
    /// bladeDampingPower; nothing unless the blade is free.
    void kickBlade();
    /// The free blade's kinetic and potential energy (0 unless free) (unit: m̄ g d).
    void bladeEnergies(double& kinetic, double& potential) const;
    /// The free blade's damper power with v(n+1); written by kickBlade, read by measure (unit: m̄ g sqrt(g d)).
    double bladeDampingPower = 0;
    /// movePlow released the free blade at this step (kickBlade then only sums its force).
    bool releasedThisStep = false;
    void refreshSurfaceProfile();
    double measureSurfaceHeight() const;
    double measurePackingFraction(double surface) const;
    std::string blowUpMessage(const std::string& what) const;
    /// One step; outputs: measure its observables (the last step of World::step's call, see measure).
    void stepOnce(bool outputs);

    // Adaptive activity (activity.cpp).
    /// Sizes the flags and caches for the state's bodies from state.quietSteps; next step is a full pass.
    void resetActivity();
    /// Step start: quiet counters from v(n), then grains quiet for the hold time with quiet neighbours
    /// fall asleep (velocity set to zero, its kinetic energy booked in the ledger).
    void sleepStage();
    /// After the list: sleeping grains touched by fast or pushed awake grains, or near the blade, wake.
    /// Then the chunk lists and the touched chunks of this step.
    void wakeStage();
    /// The wake stage's candidates of one chunk's awake grains (Activity::chunkCandidates).
    void wakeCandidates(int chunk);
    /// The caches and awake list of a changed chunk (after sleep/wake events and list builds).
    void refreshChunkCaches(int chunk);
    void refreshChangedChunks();
    /// Marks a grain's chunk and the chunks whose rows hold its pairs as changed.
    void markChanged(int grain);
    /// Activity::sleepingNeighbors: from the flags, of every awake grain or (chunks: ascending chunk
    /// indices) of the awake grains of those chunks (after a list build); of a grain's neighbours when
    /// it falls asleep (change = 1) or wakes (-1).
    void countSleepingNeighbors(const std::vector<std::int32_t>* chunks = nullptr);
    void countSleepingNeighbor(int grain, int change);
    /// A grain's listed neighbours that are grains and not awake, from the flags.
    std::int32_t sleepingNeighborCount(int grain) const;
    /// NeighborList::bladeCandidates, at a list build.
    void listBladeCandidates();
    /// This step's touched chunks (and the awake count), from the flags, after the wake stage.
    void buildTouched();
    /// Activity::touchedWeight from the touched chunks; chunkWeight: a chunk's estimated cost in the
    /// adaptive loops (full: all its pairs are evaluated, or its caches remade).
    void weighTouched();
    /// Activity::shareSplit as the share ends of a loop over `chunks` (ascending; nullptr: cut by weights).
    const std::int32_t* sharesOf(const std::vector<std::int32_t>& chunks);
    std::int32_t chunkWeight(int chunk, bool full) const;
    /// Body sums of the adaptive step (kinetic over awake grains; cached potential); no area mass. With
    /// powers (gatherKickAdaptive): also the awake grains' side of P_c, P_f from GrainPowerTerms and
    /// their v(n+1), with their wall contacts' (the same regrouping as bookGrainPowers).
    BodySums adaptiveBodySums(int chunk, bool kick, DissipationSums* powers = nullptr);
    /// sum m g y over grains [begin, end) of a chunk, in kickAndSumBodies' order (unit: m̄ g d).
    double chunkGravitational(int begin, int end) const;
    /// The area method's plowed mass of a chunk with adaptive activity (measure, on output steps only).
    double adaptiveAreaMass(int chunk) const;
    /// Pair, wall and body stages of an adaptive step (contacts.cpp, integrate.cpp).
    /// With afterChunk: see contactForces.
    void contactForcesAdaptive(bool advanceHistory, ChunkTask afterChunk = {});
    /// Activity::pairFlags of the chunk's rows from bodyFlags (if made for this list revision).
    void refreshPairFlags(int chunk);
    /// One loop over the touched chunks: each chunk's kernel, and afterChunk(chunk) (its gather and kick)
    /// once the kernels it reads are done (a chunk's gather reads the pairs of its reverseChunks' rows,
    /// and kicks the v those read; rows pair i with j > i, so they are chunks before it), then
    /// afterChunk(chunkCount()) (the boundary task) after every kernel. Each share runs its kernels, then
    /// its gathers, those that wait for an earlier share's kernels last: a thread then seldom waits,
    /// there is no join between the stages, and in whatever order the threads take the tasks no task
    /// waits for one not yet taken. The same sums as the two loops; which thread runs a task changes no
    /// result.
    void kernelsThenGathers(ChunkTask kernel, ChunkTask afterChunk);
    void gatherKickAdaptive(bool kick, bool withContactForces = false);
    void kickDriftAdaptive();
    double bladeGap(int grain) const;  ///< grain surface to the blade surface (unit: d); 1e300 without a plow
    std::int32_t holdSteps() const;
};

}  // namespace furrow
