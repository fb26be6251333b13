// furrow — the pair kernel: the contact law (pair_law.h) over a run of the Verlet list's pairs, W lanes at a
// time. Included by contacts.cpp (the build's back ends: AVX2, scalar) and by contacts_avx512.cpp (the
// same templates built with AVX-512, run where the CPU has it: furrow/simd.h). PairArrays is plain data
// shared by both; the templates are in wide.h's per-instruction-set namespace.
#pragma once

#include <cstdint>
#include <type_traits>

#include "activity.h"
#include "pair_law.h"
#include "world_impl.h"

namespace furrow {

/// What the pair kernels read and write (pointers into the state, the list and PairForces' buffers of
/// the law's precision, T = double or float).
template <class T>
struct PairArrays {
    const double* x;
    const double* y;
    const double* vx;
    const double* vy;
    const double* w;
    const double* r;
    const double* invR;
    const std::int32_t* row;
    const std::int32_t* partner;
    T* forceX;
    T* forceY;
    T* tangentialForce;
    T* normalX;
    T* normalY;
    T* normalDamping;
    double* stretch;  ///< spring model only (state: double in either precision)
    T* springPower;   ///< spring model only
    /// Spring model: the velocities the tangential damper sees (World::Impl::dampingVelocities).
    const double* dampingVx;
    const double* dampingVy;
    const double* dampingW;
    double length, invLength;
    double invDt;  ///< 1/dt when the histories advance, else 0 (no spring power)
    std::int32_t firstPlow;
    bool advanceHistory;
    /// Adaptive activity: the pairs' flags (Activity::pairFlags; null: every pair), and whether every
    /// pair is evaluated.
    const std::uint8_t* pairFlags = nullptr;
    bool fullPass = false;
    /// The bodies (the arrays' size), for the AVX-512 adaptive kernel's partner windows; 0: gathers.
    std::int32_t bodyCount = 0;
    /// The float kernel with activity = "all": float copies of r, 1/r, v and spin (FloatPairInputs).
    const float* radiusFloat = nullptr;
    const float* invRadiusFloat = nullptr;
    const float* vxFloat = nullptr;
    const float* vyFloat = nullptr;
    const float* spinFloat = nullptr;
    /// The AVX-512 double kernel with activity = "all": BodyRecords (64-byte aligned), else null.
    const double* bodyRecords = nullptr;
    /// The regularized kernel (AVX-512, one thread) writes the gather's lines (GatherRecords: 64-byte
    /// aligned, pair p at slot p & gatherMask, double in either precision), else null.
    double* gatherLines = nullptr;
    std::int32_t gatherMask = 0;
    /// With the gather's lines and no recording, the normal and F_t (normalX, normalY, tangentialForce) are
    /// read only for the pairs of a boundary body (bookDissipation's boundaryForceTerms: floor grains and
    /// blade disks, index firstBoundary and up, always the partner): the kernel stores them only in blocks
    /// with such a partner (PairForces, world_impl.h). 0: in every block.
    std::int32_t firstBoundary = 0;
};

/// Values a body in BodyRecords: x, y, v_x, v_y, spin, radius, 1/radius, 0.
inline constexpr int kBodyRecordSize = 8;

/// The AVX-512 pair kernel on one chunk's pairs [begin, end) (contacts_avx512.cpp): Double8 (Float16 for
/// float) blocks, then at most one Double4 (Float8) block and the last pairs one lane at a time, with the
/// lane sums of the AVX2 run over the same pairs. Call only where
/// simdPathAvailable(SimdPath::avx512).
void pairForcesChunkAvx512(const PairArrays<double>& a, const MaterialParams& material, double eta, double timeStep,
                           bool advanceHistory, bool spring, std::int32_t begin, std::int32_t end, PairSums& sums);
void pairForcesChunkAvx512(const PairArrays<float>& a, const MaterialParams& material, double eta, double timeStep,
                           bool advanceHistory, bool spring, std::int32_t begin, std::int32_t end, PairSums& sums);
/// The same with adaptive activity (regularized Coulomb only): an eight-lane (sixteen for float) block is
/// skipped only if no lane has an awake or fresh end; a sleeping pair evaluated in a block with awake
/// lanes gives its static force again, and only the awake lanes are summed, so the results and the sums
/// are the AVX2 run's (which skips four-lane blocks).
void pairForcesChunkAvx512Adaptive(const PairArrays<double>& a, const MaterialParams& material, double eta, double timeStep,
                                   bool advanceHistory, std::int32_t begin, std::int32_t end, PairSums& sums);
void pairForcesChunkAvx512Adaptive(const PairArrays<float>& a, const MaterialParams& material, double eta, double timeStep,
                                   bool advanceHistory, std::int32_t begin, std::int32_t end, PairSums& sums);

/// What the force gather from GatherRecords' lines reads and writes (gatherLinesAvx512).
struct GatherLineArrays {
    const std::int32_t* rowStart;
    const std::int32_t* reverseStart;
    const std::int32_t* reversePair;
    std::int32_t reverseEntries;  ///< reversePair's size
    const double* lines;          ///< GatherRecords::lines()
    std::int32_t mask;            ///< GatherRecords::mask
    const double* r;
    const double* m;
    double g;
    double* fx;
    double* fy;
    double* tq;
    double* dampingForceX;  ///< GrainPowerTerms
    double* dampingForceY;
    double* slidingForceX;
    double* slidingForceY;
    double* pairTorque;
};

/// The force gather of grains [begin, end) from the kernel's lines (integrate.cpp's gatherPairForces with
/// the powers' terms, regularized law): per grain its row's lines, then its partner lines negated but for
/// F_t, one line per instruction, each of the eight sums in its lane in the scalar order. Call only where
/// simdPathAvailable(SimdPath::avx512), after the lines of every pair of these grains are written.
void gatherLinesAvx512(const GatherLineArrays& a, int begin, int end);

inline namespace FURROW_ISA_NAMESPACE {  // wide.h: one copy per instruction set

/// Lane sums of the pair stage (reduced in lane order into PairSums at the end of a run). The sums
/// accumulate in WideOps<W>::Sum: W itself for double, double lanes for float.
template <class W>
struct PairLaneSums {
    using Sum = typename WideOps<W>::Sum;
    using Fold = typename WideOps<W>::Fold;
    Sum elastic = Sum(0.0), injected = Sum(0.0), contacts = Sum(0.0);
    Fold maxOverlap = WideOps<Fold>::splat(0.0);
    void add(Sum& sum, W value) { WideOps<W>::accumulate(sum, value); }
    /// The sums so far, to go on with the narrower back end Narrow (the same Sum and Fold: an AVX-512 run's
    /// last pairs run in AVX2 blocks into the same accumulators, as in the AVX2 run).
    template <class Narrow>
    PairLaneSums<Narrow> handedOn() const {
        PairLaneSums<Narrow> next;
        next.elastic = elastic;
        next.injected = injected;
        next.contacts = contacts;
        next.maxOverlap = maxOverlap;
        return next;
    }
    void addTo(PairSums& sums) const {
        sums.elastic += WideOps<W>::sumLanes(elastic);
        sums.injectedPower += WideOps<W>::sumLanes(injected);
        sums.maxOverlapFraction = maxOf(sums.maxOverlapFraction, WideOps<W>::maxLanes(maxOverlap));
        sums.contacts += WideOps<W>::sumLanes(contacts);
    }
};

/// The gather's lines of W's lanes' pairs p + k (GatherRecords) from their stored results (F_x, F_y, F_t,
/// n_x, n_y, F_n - k_n delta; float ones widened, exactly): F_x, F_y, F_t, the products the gather forms in
/// double, (F_n - k_n delta) n_x, (F_n - k_n delta) n_y, -F_t n_y, F_t n_x, and 0, at slot (p + k) & mask.
template <class W>
void storeGatherLines(double* lines, std::int32_t p, std::int32_t mask, const W (&result)[6]) {
    using Ops = WideOps<W>;
    if constexpr (requires { Ops::storeGatherLines(lines, p, mask, result); }) {
        Ops::storeGatherLines(lines, p, mask, result);  // a transposition in registers
    } else {
        constexpr int lanes = Ops::lanes;
        double lane[6][lanes];
        for (int t = 0; t < 6; ++t) Ops::store(lane[t], result[t]);  // (float lanes widened)
        for (int k = 0; k < lanes; ++k) {
            double* line = lines + 8 * static_cast<std::ptrdiff_t>((p + k) & mask);
            const double tangential = lane[2][k], normalX = lane[3][k], normalY = lane[4][k], damping = lane[5][k];
            line[0] = lane[0][k];
            line[1] = lane[1][k];
            line[2] = tangential;
            line[3] = damping * normalX;
            line[4] = damping * normalY;
            line[5] = -(tangential * normalY);
            line[6] = tangential * normalX;
            line[7] = 0.0;
        }
    }
}

/// The law on pairs [p, end) in blocks of W's lanes; returns the first pair it left (fewer than a block);
/// the lane sums go on in `lane`.
/// Adaptive: a block whose pairs all join two sleeping bodies is skipped (they hold their static
/// forces); in the others every lane is evaluated (a sleeping pair, at rest, gives its static force
/// again) and only the lanes with an awake end are summed (the chunk's sleeping pairs are summed in
/// Activity::frozenPairs).
template <class W, bool Spring, bool Adaptive = false>
std::int32_t pairForcesRun(const PairArrays<typename WideOps<W>::Lane>& a, const ContactLawConstants<W>& law, std::int32_t p,
                           std::int32_t end, PairLaneSums<W>& lane) {
    using Ops = WideOps<W>;
    constexpr int lanes = Ops::lanes;
    const W zero = Ops::splat(0.0);
    const W quarter = Ops::splat(0.25), invDt = Ops::splat(a.invDt);
    // The float kernel reads r, 1/r, v and spin from their float copies (one eight-lane gather each),
    // except with adaptive activity, which gathers the doubles and rounds them (the same values).
    constexpr bool floatInputs = std::is_same_v<typename Ops::Lane, float> && !Adaptive;
    // (Without the float copies, e.g. the AVX-512 float kernel's last pairs, the doubles are gathered and
    // rounded: the same values.)
    auto body = [](const double* values, [[maybe_unused]] const float* floatValues, const std::int32_t* index) {
        if constexpr (floatInputs) {
            if (floatValues) return Ops::gather(floatValues, index);
        }
        return Ops::gather(values, index);
    };
    // The AVX-512 double kernel reads both ends' inputs from their BodyRecords (the same values).
    constexpr bool recordsPossible = Ops::bodyRecords && !Adaptive;
    [[maybe_unused]] const bool useRecords = recordsPossible && a.bodyRecords != nullptr;
    // The row ends (nondecreasing within a block) mostly lie within eight consecutive grains: then their
    // inputs are one load and one permutation a field from the state's arrays (Ops::loadNearRecords, the
    // AVX-512 double kernel, either activity), the same values as BodyRecords or a gather.
    constexpr bool nearPossible = requires(const double* const (&fields)[7], const std::int32_t* index,
                                           typename Ops::Records& out) { Ops::loadNearRecords(fields, index, out); };
    [[maybe_unused]] const double* const bodyFields[7] = {a.x, a.y, a.vx, a.vy, a.w, a.r, a.invR};
    // Without BodyRecords (adaptive activity) the partners mostly lie within two windows of eight
    // consecutive bodies (Ops::loadPartnerWindows): the same values as a gather.
    constexpr bool windowsPossible = requires(const double* const (&fields)[7], const std::int32_t* index,
                                              typename Ops::Records& out) { Ops::loadPartnerWindows(fields, index, 0, 0, out); };
    // The gather's lines (GatherRecords): the regularized law with activity = "all".
    constexpr bool linesPossible = !Spring && !Adaptive;
    [[maybe_unused]] const bool writeLines = linesPossible && a.gatherLines != nullptr;
    // Whether this block stores the normal and F_t (a.firstBoundary): every block but, with the lines and
    // no recording, those without a boundary partner (one comparison of the partners a block).
    auto storesNormal = [&](const std::int32_t* j) {
        if constexpr (linesPossible) {
            if (a.firstBoundary > 0) return anyLane(Ops::atLeast(j, a.firstBoundary));
        }
        return true;
    };
    for (; p + lanes <= end; p += lanes) {
        const std::int32_t* i = a.row + p;
        const std::int32_t* j = a.partner + p;
        typename Ops::Mask summed{};
        if constexpr (Adaptive) {
            if (!pairActivityLanes<W>(a.pairFlags, p, summed) && !a.fullPass) continue;
        }
        // Where each end's inputs come from: its lanes' records (fromRecord), else a gather of the arrays.
        [[maybe_unused]] typename Ops::Records recordI, recordJ;
        [[maybe_unused]] bool fromRecordI = false, fromRecordJ = false;
        if constexpr (nearPossible) fromRecordI = Ops::loadNearRecords(bodyFields, i, recordI);
        if constexpr (recordsPossible) {
            if (useRecords) {
                if (!fromRecordI) Ops::loadRecords(a.bodyRecords, i, recordI);
                Ops::loadRecords(a.bodyRecords, j, recordJ);
                fromRecordI = fromRecordJ = true;
            }
        }
        if constexpr (windowsPossible) {  // (only with the row ends' records: difference() pairs them)
            if (fromRecordI && !fromRecordJ && a.bodyCount > 0)
                fromRecordJ = Ops::loadPartnerWindows(bodyFields, j, i[0], a.bodyCount, recordJ);
        }
        // Field `field` of the lanes' records (`record`), else the array (or its float copy).
        auto input = [&](int field, [[maybe_unused]] bool fromRecord, const typename Ops::Records& record,
                         const double* values, const float* floatValues, const std::int32_t* index) -> W {
            if constexpr (recordsPossible || nearPossible) {
                if (fromRecord) return Ops::recordField(record, field);
            }
            (void)field, (void)record;
            return body(values, floatValues, index);
        };
        // The centres' difference in double (the minimum image in x), whatever W's precision.
        auto difference = [&](int field, const double* values, double length, double invLength) -> W {
            if constexpr (recordsPossible || nearPossible) {
                if (fromRecordJ) return Ops::recordDifference(recordI, recordJ, field, length, invLength);
            }
            if constexpr (nearPossible) {
                if (fromRecordI)
                    return Ops::minimumImage(Ops::recordField(recordI, field) - Ops::gather(values, j), length, invLength);
            }
            (void)field;
            return Ops::difference(values, i, j, length, invLength);
        };
        const W dx = difference(0, a.x, a.length, a.invLength);
        const W dy = difference(1, a.y, 0.0, 0.0);
        const W ri = input(5, fromRecordI, recordI, a.r, a.radiusFloat, i), rj = input(5, fromRecordJ, recordJ, a.r, a.radiusFloat, j);
        const W touch = ri + rj;
        const W distance2 = dx * dx + dy * dy;
        ContactKinematics<W> c;
        c.inContact = distance2 < touch * touch;
        c.stretch = Spring ? Ops::load(a.stretch + p) : zero;
        if (!anyLane(c.inContact) && (!Spring || !anyLane(absOf(c.stretch) > zero))) {
            // No contact and no spring to let go: what the law gives for such lanes, without it.
            for (auto* out : {a.forceX, a.forceY, a.normalDamping}) Ops::store(out + p, zero);
            if (storesNormal(j))
                for (auto* out : {a.tangentialForce, a.normalX, a.normalY}) Ops::store(out + p, zero);
            if constexpr (Spring) Ops::store(a.springPower + p, zero);
            if constexpr (linesPossible) {
                if (writeLines) {
                    const W none[6] = {zero, zero, zero, zero, zero, zero};
                    storeGatherLines<W>(a.gatherLines, p, a.gatherMask, none);
                }
            }
            continue;
        }
        // Lanes out of contact get distance = touch (delta = 0), so nothing divides by zero.
        const W distance = select(c.inContact, sqrtOf(distance2), touch);
        const W invDistance = Ops::splat(1.0) / distance;
        c.normalX = select(c.inContact, dx * invDistance, zero);
        c.normalY = select(c.inContact, dy * invDistance, zero);
        c.overlap = touch - distance;
        const W invRi = input(6, fromRecordI, recordI, a.invR, a.invRadiusFloat, i),
                invRj = input(6, fromRecordJ, recordJ, a.invR, a.invRadiusFloat, j);
        c.curvature = invRi + invRj;
        const W vxj = input(2, fromRecordJ, recordJ, a.vx, a.vxFloat, j), vyj = input(3, fromRecordJ, recordJ, a.vy, a.vyFloat, j);
        c.relativeVx = input(2, fromRecordI, recordI, a.vx, a.vxFloat, i) - vxj;
        c.relativeVy = input(3, fromRecordI, recordI, a.vy, a.vyFloat, i) - vyj;
        c.rollingSpeed = ri * input(4, fromRecordI, recordI, a.w, a.spinFloat, i) + rj * input(4, fromRecordJ, recordJ, a.w, a.spinFloat, j);
        if constexpr (Spring) {
            c.dampingSlip = slipVelocity(c.normalX, c.normalY, Ops::gather(a.dampingVx, i) - Ops::gather(a.dampingVx, j),
                                         Ops::gather(a.dampingVy, i) - Ops::gather(a.dampingVy, j),
                                         ri * Ops::gather(a.dampingW, i) + rj * Ops::gather(a.dampingW, j));
        } else {
            c.dampingSlip = zero;
        }
        const ContactForce<W> f = contactLaw<Spring>(law, c);

        Ops::store(a.forceX + p, f.forceX);
        Ops::store(a.forceY + p, f.forceY);
        Ops::store(a.normalDamping + p, f.normalDamping);
        if (storesNormal(j)) {
            Ops::store(a.tangentialForce + p, f.tangentialForce);
            Ops::store(a.normalX + p, c.normalX);
            Ops::store(a.normalY + p, c.normalY);
        }
        if constexpr (Spring) {
            Ops::store(a.springPower + p, f.springEnergyGain * invDt);
            if (a.advanceHistory) Ops::store(a.stretch + p, f.stretch);
        }
        if constexpr (linesPossible) {
            if (writeLines) {  // the stored results; their products in double are formed there
                const W results[6] = {f.forceX, f.forceY, f.tangentialForce, c.normalX, c.normalY, f.normalDamping};
                storeGatherLines<W>(a.gatherLines, p, a.gatherMask, results);
            }
        }
        const auto plow = Ops::atLeast(j, a.firstPlow);
        // The guard's overlap, delta / min(r_i, r_j) = delta max(1/r_i, 1/r_j). The blade is only 2 r_j
        // thick: for a plow disk "half a radius" becomes "the grain's surface has reached the back face",
        // delta = 2 r_j, so the reference is min(r_i, 4 r_j).
        const W invReference = maxOf(invRi, select(plow, quarter * invRj, invRj));
        if constexpr (Adaptive) {
            lane.add(lane.elastic, select(summed, f.elasticEnergy, zero));
            lane.add(lane.contacts, Ops::count(c.inContact && summed));
            if (anyLane(plow && summed)) lane.add(lane.injected, select(plow && summed, f.forceX * vxj + f.forceY * vyj, zero));
            Ops::foldMax(lane.maxOverlap, select(summed, c.overlap * invReference, zero));
        } else {
            lane.add(lane.elastic, f.elasticEnergy);
            lane.add(lane.contacts, Ops::count(c.inContact));
            // Work the plow does on the grain: its force on the grain times the blade's velocity. Only
            // blocks with a blade pair add it: the lanes' sums start at +0 and so are never -0, so adding
            // the +0 of a block without one changes no bit.
            if (anyLane(plow)) lane.add(lane.injected, select(plow, f.forceX * vxj + f.forceY * vyj, zero));
            Ops::foldMax(lane.maxOverlap, c.overlap * invReference);
        }
    }
    return p;
}

}  // namespace FURROW_ISA_NAMESPACE
}  // namespace furrow
