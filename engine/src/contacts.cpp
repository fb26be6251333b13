// furrow — the contact law (pair_law.h) over the Verlet list, and the dissipated powers of its forces.
//
// Geometry of a pair (i, j): n is the unit vector from j to i (minimum image in x), delta = r_i + r_j - |x_i - x_j|.
// The law's kinematics use the half-step velocities v(n+1/2); the powers are booked with v(n+1)
// (world_impl.h, the stage list).
//
// Design note: the kernels run over the flat pair list, W lanes at a time (W = Double4 with AVX2, then
// the chunk's last pairs with W = double: the same template, the same bits). [numerics] precision =
// "float" runs the law with W = Float8 and float instead (wide.h says what is float and why), reading
// r, 1/r, v and spin from float copies made at the start of the stage (roundPairInputs), and stores its
// results in float (PairResults<float>); the powers below are double arithmetic on the widened results.
// contactForces only writes each pair's entry of PairForces (force on the row's grain i); gatherKick sums
// them per body in a fixed order. So no kernel scatters, and any thread count gives the same sums.
//
// The dissipated powers (MODEL.md, "Energy"): the gather sums their per-grain terms in the same pass as
// the forces (GrainPowerTerms) and bookGrainPowers books each grain's after its kick (adaptive activity:
// the awake grains', adaptiveBodySums; a sleeping grain is at rest); bookDissipation then adds the
// boundary bodies' side (boundaryPowers: the blade's disks and any moving floor grain; with activity the
// gather's loop forms it as one more task) and, recording, each pair's own powers (pairPowersRun). An
// evaluation without a gather books over the pair list with pairPowersRun (bookPairwise).
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "furrow/simd.h"
#include "pair_kernel.h"

namespace furrow {

namespace {

/// The law's constants for both widths of one precision ([numerics] precision).
template <class Wide, class Scalar>
struct PairLaw {
    ContactLawConstants<Wide> wide;
    ContactLawConstants<Scalar> scalar;
    PairLaw(const MaterialParams& material, double eta, double timeStep, bool advanceHistory)
        : wide(contactLawConstants<Wide>(material, eta, timeStep, advanceHistory)),
          scalar(contactLawConstants<Scalar>(material, eta, timeStep, advanceHistory)) {}
};
using DoubleLaw = PairLaw<WideDouble, double>;
using FloatLaw = PairLaw<WideFloat, float>;

/// A chunk's pairs: the wide back end of the precision, then the last pairs one lane at a time.
template <bool Spring, bool Adaptive = false, class Wide, class Scalar>
void pairForcesChunk(const PairArrays<typename WideOps<Scalar>::Lane>& a, const PairLaw<Wide, Scalar>& law, std::int32_t begin, std::int32_t end,
                     PairSums& sums) {
    PairLaneSums<Wide> wide;
    const std::int32_t p = pairForcesRun<Wide, Spring, Adaptive>(a, law.wide, begin, end, wide);
    wide.addTo(sums);
    if constexpr (!std::is_same_v<Wide, Scalar>) {
        PairLaneSums<Scalar> tail;
        pairForcesRun<Scalar, Spring, Adaptive>(a, law.scalar, p, end, tail);
        tail.addTo(sums);
    }
}

/// The pair kernels' arrays for contactForces and contactForcesAdaptive, with the results of precision T
/// sized for the list's pairs (the spring's outputs only with the spring model) and the other cleared.
template <class T>
PairArrays<T> pairArrays(State& state, const std::vector<double>& invRadius, NeighborList& list, PairForces& forces,
                         const Model& model, bool spring, bool advanceHistory, const DampingVelocities& damping) {
    const size_t pairs = list.partner.size();
    constexpr bool single = std::is_same_v<T, float>;
    forces.single = single;
    PairResults<T>& out = forces.results<T>();
    if constexpr (single) forces.inDouble = {};
    else forces.inFloat = {};
    for (auto* v : out.vectors()) v->resize(pairs);
    if (spring) {
        out.springPower.resize(pairs);
        list.springStretch.resize(pairs, 0.0);
    } else {
        out.springPower.clear();
    }
    const auto& scene = model.scene;
    PairArrays<T> a{state.x.data(),
                    state.y.data(),
                    state.vx.data(),
                    state.vy.data(),
                    state.spin.data(),
                    state.radius.data(),
                    invRadius.data(),
                    list.row.data(),
                    list.partner.data(),
                    out.forceX.data(),
                    out.forceY.data(),
                    out.tangentialForce.data(),
                    out.normalX.data(),
                    out.normalY.data(),
                    out.normalDamping.data(),
                    spring ? list.springStretch.data() : nullptr,
                    spring ? out.springPower.data() : nullptr,
                    damping.vx(state),
                    damping.vy(state),
                    damping.spin(state),
                    scene.domain.length,
                    1.0 / scene.domain.length,
                    advanceHistory ? 1.0 / model.timeStep : 0.0,
                    state.firstPlowDisk(),
                    advanceHistory};
    return a;
}

/// The float kernel's per-body inputs rounded from the state's doubles (FloatPairInputs), split over the
/// pool in blocks of kChunkSize bodies (every body, floor grains and plow disks included: any pair may
/// read any of them, so this pass ends before the pairs start).
void roundPairInputs(ThreadPool& pool, const State& state, const std::vector<double>& invRadius, FloatPairInputs& out,
                     PairArrays<float>& a) {
    const size_t bodies = state.x.size();
    for (auto* v : {&out.radius, &out.invRadius, &out.vx, &out.vy, &out.spin}) v->resize(bodies);
    const int blocks = static_cast<int>((bodies + kChunkSize - 1) / kChunkSize);
    pool.forChunks(blocks, [&](int block) {
        const size_t first = static_cast<size_t>(block) * kChunkSize, last = std::min(bodies, first + kChunkSize);
        for (size_t b = first; b < last; ++b) {
            out.radius[b] = static_cast<float>(state.radius[b]);
            out.invRadius[b] = static_cast<float>(invRadius[b]);
            out.vx[b] = static_cast<float>(state.vx[b]);
            out.vy[b] = static_cast<float>(state.vy[b]);
            out.spin[b] = static_cast<float>(state.spin[b]);
        }
    });
    a.radiusFloat = out.radius.data();
    a.invRadiusFloat = out.invRadius.data();
    a.vxFloat = out.vx.data();
    a.vyFloat = out.vy.data();
    a.spinFloat = out.spin.data();
}

/// BodyRecords from the state's doubles, split over the pool in blocks of kChunkSize bodies (every body:
/// any pair may read any of them, so this pass ends before the pairs start).
/// The grains' are left as they are if kickDrift wrote them at this step with this list (BodyRecords).
template <class T>
void fillBodyRecords(ThreadPool& pool, const State& state, const std::vector<double>& invRadius, std::uint64_t listRevision,
                     BodyRecords& out, PairArrays<T>& a) {
    const size_t bodies = state.x.size();
    const bool grainsWritten = out.grainsStep == state.step && out.grainsListRevision == listRevision &&
                               out.storage.size() == kBodyRecordSize * bodies + 8;
    out.grainsStep = -1;
    out.storage.resize(kBodyRecordSize * bodies + 8);  // + 8: room to start at a 64-byte boundary
    double* records = out.records();
    const size_t from = grainsWritten ? static_cast<size_t>(state.grainCount) : 0;
    const int blocks = static_cast<int>((bodies - from + kChunkSize - 1) / kChunkSize);
    pool.forChunks(blocks, [&](int block) {
        const size_t first = from + static_cast<size_t>(block) * kChunkSize, last = std::min(bodies, first + kChunkSize);
        for (size_t b = first; b < last; ++b) {
            double* r = records + kBodyRecordSize * b;
            r[0] = state.x[b], r[1] = state.y[b], r[2] = state.vx[b], r[3] = state.vy[b];
            r[4] = state.spin[b], r[5] = state.radius[b], r[6] = invRadius[b], r[7] = 0.0;
        }
    });
    a.bodyRecords = records;
}

/// GatherRecords' ring for the list's pairs (after each build): a power of two lines that holds every
/// line live at once while the chunks run in order, each chunk's kernel then its gather. When chunk c's
/// kernel runs, the chunks before it are gathered: the lines still needed are its own pairs' and those of
/// earlier pairs whose partner is a grain of chunk c or later.
void sizeGatherRing(const NeighborList& list, int grains, int chunks, GatherRecords& out) {
    const std::int32_t* start = list.start.data();
    // Per chunk: the first pair with a partner in it (a grain's first entry in the reverse index, whose
    // entries are in pair order); then, from the last chunk down, in it or later.
    std::vector<std::int32_t> oldest(static_cast<size_t>(chunks) + 1, start[grains]);
    for (int j = 0; j < grains; ++j)
        if (list.reverseStart[j] < list.reverseStart[j + 1]) {
            auto& first = oldest[static_cast<size_t>(j / kChunkSize)];
            first = std::min(first, list.reversePair[static_cast<size_t>(list.reverseStart[j])]);
        }
    std::int64_t span = 1;
    for (int chunk = chunks - 1; chunk >= 0; --chunk) {
        const size_t c = static_cast<size_t>(chunk);
        oldest[c] = std::min(oldest[c], oldest[c + 1]);
        const int first = chunk * kChunkSize, last = std::min(grains, first + kChunkSize);
        span = std::max<std::int64_t>(span, start[last] - std::min(oldest[c], start[first]));
    }
    std::int64_t slots = 8;
    while (slots < span) slots *= 2;
    out.mask = static_cast<std::int32_t>(slots - 1);
    out.storage.resize(static_cast<size_t>(slots) * 8 + 8);  // + 8: room to start at a 64-byte boundary
    out.listRevision = list.revision;
}

}  // namespace

void World::Impl::contactForces(bool advanceHistory, ChunkTask afterChunk) {
    grainPowersBooked = false;  // the next gatherKick books these results' powers
    boundaryTermsFormed = boundaryPowersBooked = false;
    gatherRecords.written = false;
    if (activity.enabled) {
        contactForcesAdaptive(advanceHistory, afterChunk);
        return;
    }
    const auto& scene = model.scene;
    const bool spring = scene.material.tangentialModel == TangentialModel::spring;
    const int n = state.grainCount;
    // The kernel's instruction set (chosen at construction, furrow/simd.h): the AVX-512 build of the same
    // kernel, or this file's (AVX2); the same bits either way.
    const bool avx512 = simd == SimdPath::avx512;
    // Chunk by chunk with the gather (afterChunk): the kernel writes the gather's lines as well.
    auto useGatherLines = [&](auto& a) {
        if (gatherRecords.listRevision != list.revision) sizeGatherRing(list, n, chunkCount(), gatherRecords);
        a.gatherLines = gatherRecords.lines();
        a.gatherMask = gatherRecords.mask;
        // Without recording only the boundary bodies' pairs are read for their normal and F_t (PairForces).
        if (!recordContacts) a.firstBoundary = n;
        gatherRecords.written = true;
    };
    auto run = [&](auto& a, const auto& law) {
        auto kernel = [&, spring, avx512](int chunk) {
            const int firstGrain = chunk * kChunkSize, lastGrain = std::min(n, firstGrain + kChunkSize);
            const std::int32_t begin = list.start[firstGrain], end = list.start[lastGrain];
            PairSums sums;
#if defined(FURROW_AVX512_KERNEL)
            if (avx512)
                pairForcesChunkAvx512(a, scene.material, model.eta, model.timeStep, advanceHistory, spring, begin, end, sums);
            else
#endif
            if (spring) pairForcesChunk<true>(a, law, begin, end, sums);
            else pairForcesChunk<false>(a, law, begin, end, sums);
            chunkSums.pairs[static_cast<size_t>(chunk)] = sums;
        };
        if (!afterChunk) {
            pool.forChunks(chunkCount(), kernel);
            return;
        }
        // In chunk order on this thread, each chunk's follow-up after its kernel (see the declaration).
        for (int chunk = 0; chunk < chunkCount(); ++chunk) {
            kernel(chunk);
            afterChunk(chunk);
        }
    };
    if (scene.numerics.precision == Precision::singlePrecision) {
        PairArrays<float> a =
            pairArrays<float>(state, invRadius, list, pairForces, model, spring, advanceHistory, damping);
        // AVX-512 reads BodyRecords and rounds as it reads; its last pairs gather the doubles and round.
        if (avx512) fillBodyRecords(pool, state, invRadius, list.revision, bodyRecords, a);
        else roundPairInputs(pool, state, invRadius, floatInputs, a);
        if (avx512 && afterChunk && !spring) useGatherLines(a);
        run(a, FloatLaw(scene.material, model.eta, model.timeStep, advanceHistory));
    } else {
        PairArrays<double> a =
            pairArrays<double>(state, invRadius, list, pairForces, model, spring, advanceHistory, damping);
        if (avx512) fillBodyRecords(pool, state, invRadius, list.revision, bodyRecords, a);
        if (avx512 && afterChunk && !spring) useGatherLines(a);
        run(a, DoubleLaw(scene.material, model.eta, model.timeStep, advanceHistory));
    }
}

void World::Impl::contactForcesAdaptive(bool advanceHistory, ChunkTask afterChunk) {
    // The touched chunks' pairs (regularized Coulomb only: validateScene refuses the spring model with
    // activity); a chunk's sums are its awake pairs' plus its cached sleeping pairs'.
    refreshChangedChunks();
    buildTouched();
    const auto& scene = model.scene;
    const bool single = scene.numerics.precision == Precision::singlePrecision;
    // The results of the scene's precision (the other buffers stay empty).
    PairArrays<double> doubleArrays{};
    PairArrays<float> floatArrays{};
    if (single) floatArrays = pairArrays<float>(state, invRadius, list, pairForces, model, false, advanceHistory, damping);
    else doubleArrays = pairArrays<double>(state, invRadius, list, pairForces, model, false, advanceHistory, damping);
    // The pairs' flags (Activity::pairFlags): every row's anew after a list build, else as the chunks'
    // refreshes left them.
    auto& pairFlags = activity.pairFlags;
    if (activity.pairFlagsRevision != list.revision) {
        pairFlags.resize(list.partner.size() + 8);  // + 8: slack (the blocks are whole: no load passes a run's end)
        activity.pairFlagsRevision = list.revision;
        pool.forChunks(chunkCount(), [&](int chunk) { refreshPairFlags(chunk); });
    }
    doubleArrays.pairFlags = floatArrays.pairFlags = pairFlags.data();
    doubleArrays.fullPass = floatArrays.fullPass = activity.fullPass;
    doubleArrays.bodyCount = floatArrays.bodyCount = static_cast<std::int32_t>(state.x.size());
    const DoubleLaw doubleLaw(scene.material, model.eta, model.timeStep, advanceHistory);
    const FloatLaw floatLaw(scene.material, model.eta, model.timeStep, advanceHistory);
    const int n = state.grainCount;
    [[maybe_unused]] const bool avx512 = simd == SimdPath::avx512;
    auto withFrozen = [&](size_t c, PairSums sums) {
        const PairSums& frozen = activity.frozenPairs[c];
        sums.elastic = sums.elastic + frozen.elastic;
        sums.contacts = sums.contacts + frozen.contacts;
        sums.maxOverlapFraction = maxOf(sums.maxOverlapFraction, frozen.maxOverlapFraction);
        return sums;
    };
    // The untouched chunks hold their cached sums (no work: not worth a parallel loop's claims); the
    // pool runs over the touched ones only.
    for (int chunk = 0; chunk < chunkCount(); ++chunk)
        if (!activity.chunkTouched[static_cast<size_t>(chunk)])
            chunkSums.pairs[static_cast<size_t>(chunk)] = withFrozen(static_cast<size_t>(chunk), PairSums{});
    const auto& touched = activity.touchedChunks;
    auto kernel = [&](int chunk) {
        const int firstGrain = chunk * kChunkSize, lastGrain = std::min(n, firstGrain + kChunkSize);
        PairSums sums;
        // A chunk whose rows the last build made anew: every pair (see Activity::chunkFull).
        const bool full = activity.chunkFull[static_cast<size_t>(chunk)] != 0;
        const std::int32_t begin = list.start[firstGrain], end = list.start[lastGrain];
        // The AVX-512 build where the CPU has it (furrow/simd.h), the same bits as this file's AVX2 kernel.
        auto run = [&](auto arrays, const auto& law) {
            arrays.fullPass = arrays.fullPass || full;
#if defined(FURROW_AVX512_KERNEL)
            if (avx512) {
                pairForcesChunkAvx512Adaptive(arrays, scene.material, model.eta, model.timeStep, advanceHistory, begin, end, sums);
                return;
            }
#endif
            pairForcesChunk<false, true>(arrays, law, begin, end, sums);
        };
        if (single) run(floatArrays, floatLaw);
        else run(doubleArrays, doubleLaw);
        chunkSums.pairs[static_cast<size_t>(chunk)] = withFrozen(static_cast<size_t>(chunk), sums);
    };
    if (afterChunk && pool.threads() == 1) {  // in chunk order, each touched chunk's follow-up after its kernel
        for (const std::int32_t chunk : touched) {
            kernel(chunk);
            afterChunk(chunk);
        }
        afterChunk(chunkCount());
    } else if (afterChunk) {
        kernelsThenGathers(ChunkTask::of(kernel), afterChunk);
    } else {
        pool.forChunksInShares(static_cast<int>(touched.size()), sharesOf(touched),
                               [&](int k) { kernel(touched[static_cast<size_t>(k)]); });
    }
    for (std::int32_t c : activity.fullChunks) activity.chunkFull[static_cast<size_t>(c)] = 0;
    activity.fullChunks.clear();
    // This step's fresh grains were evaluated once, at rest: their pairs' fresh bits go (the next sleep
    // stage clears theirs in bodyFlags without marking a chunk changed).
    constexpr auto notFresh = static_cast<std::uint8_t>(~Activity::kFresh);
    for (const std::int32_t i : activity.freshGrains) {
        for (std::int32_t p = list.start[i]; p < list.start[i + 1]; ++p) pairFlags[static_cast<size_t>(p)] &= notFresh;
        for (std::int32_t q = list.reverseStart[i]; q < list.reverseStart[i + 1]; ++q)
            pairFlags[static_cast<size_t>(list.reversePair[q])] &= notFresh;
    }
}

void World::Impl::refreshPairFlags(int chunk) {
    auto& a = activity;
    if (a.pairFlagsRevision != list.revision) return;  // (made anew for every row before the next kernel)
    const std::uint8_t* __restrict flags = a.bodyFlags.data();
    const std::int32_t* __restrict row = list.row.data();
    const std::int32_t* __restrict partner = list.partner.data();
    std::uint8_t* __restrict out = a.pairFlags.data();
    const int begin = chunk * kChunkSize, end = std::min(state.grainCount, begin + kChunkSize);
    // One flat loop over the chunk's pairs (a loop per row would end in a mispredicted branch per row).
    for (std::int32_t p = list.start[begin], last = list.start[end]; p < last; ++p) out[p] = flags[row[p]] | flags[partner[p]];
}

namespace {

/// What the pairwise booking reads (the pair results of precision T) and (when recording) writes.
template <class T>
struct DissipationArrays {
    const double* vx;
    const double* vy;
    const double* w;
    const double* r;
    const std::int32_t* row;
    const std::int32_t* partner;
    const T* normalX;
    const T* normalY;
    const T* normalDamping;
    const T* tangentialForce;
    const T* springPower;       ///< null without the spring model
    double* collisionalPower;   ///< null unless recording
    double* frictionalPower;
    const std::uint8_t* activityFlags = nullptr;  ///< adaptive: only pairs with an awake end dissipate
};

/// P_c, P_f of pairs [p, end) in blocks of W's lanes, into the lane sums; returns the first pair left.
/// W is a double type in either precision (float results are widened as they are loaded).
template <class W, class T>
std::int32_t pairPowersRun(const DissipationArrays<T>& a, std::int32_t p, std::int32_t end, W& collisional,
                           W& frictional) {
    using Ops = WideOps<W>;
    constexpr int lanes = Ops::lanes;
    const W zero = Ops::splat(0.0);
    for (; p + lanes <= end; p += lanes) {
        const std::int32_t* i = a.row + p;
        const std::int32_t* j = a.partner + p;
        if (a.activityFlags) {  // (recorded powers were zeroed for the whole list: see bookDissipation)
            typename Ops::Mask summed{};
            pairActivityLanes<W>(a.activityFlags, i, j, summed);
            if (!anyLane(summed)) continue;
            const W relativeVx = Ops::gather(a.vx, i) - Ops::gather(a.vx, j);
            const W relativeVy = Ops::gather(a.vy, i) - Ops::gather(a.vy, j);
            const W rolling = Ops::gather(a.r, i) * Ops::gather(a.w, i) + Ops::gather(a.r, j) * Ops::gather(a.w, j);
            const ContactPowers<W> power =
                contactPowers(Ops::load(a.normalX + p), Ops::load(a.normalY + p), relativeVx, relativeVy, rolling,
                              Ops::load(a.normalDamping + p), Ops::load(a.tangentialForce + p), zero);
            const W c = select(summed, power.collisional, zero), f = select(summed, power.frictional, zero);
            collisional += c;
            frictional += f;
            if (a.collisionalPower) {
                Ops::store(a.collisionalPower + p, c);
                Ops::store(a.frictionalPower + p, f);
            }
            continue;
        }
        const W relativeVx = Ops::gather(a.vx, i) - Ops::gather(a.vx, j);
        const W relativeVy = Ops::gather(a.vy, i) - Ops::gather(a.vy, j);
        const W rolling = Ops::gather(a.r, i) * Ops::gather(a.w, i) + Ops::gather(a.r, j) * Ops::gather(a.w, j);
        const ContactPowers<W> power =
            contactPowers(Ops::load(a.normalX + p), Ops::load(a.normalY + p), relativeVx, relativeVy, rolling,
                          Ops::load(a.normalDamping + p), Ops::load(a.tangentialForce + p),
                          a.springPower ? Ops::load(a.springPower + p) : zero);
        collisional += power.collisional;
        frictional += power.frictional;
        if (a.collisionalPower) {  // recording stores what is summed: a sample changes no total
            Ops::store(a.collisionalPower + p, power.collisional);
            Ops::store(a.frictionalPower + p, power.frictional);
        }
    }
    return p;
}

/// What the wall's dissipation reads and (when recording) writes, per grain.
struct WallPowerArrays {
    const double* vx;
    const double* vy;
    const double* w;
    const double* r;
    const double* normalDamping;
    const double* tangentialForce;
    const double* springPower;  ///< null without the spring model
    double* collisionalPower;   ///< null unless recording
    double* frictionalPower;
    const std::uint8_t* activityFlags = nullptr;  ///< adaptive: only awake grains dissipate
};

/// The flat wall's P_c, P_f for grains [i, end): n = +y, so d(delta)/dt = -v_y and v_s = -v_x - r w.
template <class W>
int wallPowersRun(const WallPowerArrays& a, int i, int end, W& collisional, W& frictional) {
    using Ops = WideOps<W>;
    constexpr int lanes = Ops::lanes;
    const W zero = Ops::splat(0.0), one = Ops::splat(1.0);
    for (; i + lanes <= end; i += lanes) {
        ContactPowers<W> power =
            contactPowers(zero, one, Ops::load(a.vx + i), Ops::load(a.vy + i), Ops::load(a.r + i) * Ops::load(a.w + i),
                          Ops::load(a.normalDamping + i), Ops::load(a.tangentialForce + i),
                          a.springPower ? Ops::load(a.springPower + i) : zero);
        if (a.activityFlags) {
            const auto awake = awakeLanes<W>(a.activityFlags, i);
            power.collisional = select(awake, power.collisional, zero);
            power.frictional = select(awake, power.frictional, zero);
        }
        collisional += power.collisional;
        frictional += power.frictional;
        if (a.collisionalPower) {
            Ops::store(a.collisionalPower + i, power.collisional);
            Ops::store(a.frictionalPower + i, power.frictional);
        }
    }
    return i;
}

/// Runs a kernel over [begin, end) wide, then the rest one lane at a time; the sums in lane order.
template <class Run>
DissipationSums wideThenScalar(int begin, int end, Run run) {
    WideDouble collisional = WideOps<WideDouble>::splat(0.0), frictional = collisional;
    int next = run(begin, collisional, frictional);
    DissipationSums sums;
    sums.collisionalPower = WideOps<WideDouble>::sumLanes(collisional);
    sums.frictionalPower = WideOps<WideDouble>::sumLanes(frictional);
    if constexpr (!std::is_same_v<WideDouble, double>) {
        double tailCollisional = 0, tailFrictional = 0;
        run(next, tailCollisional, tailFrictional);
        sums.collisionalPower += tailCollisional;
        sums.frictionalPower += tailFrictional;
    }
    (void)end;
    return sums;
}

/// What the per-grain booking reads: GrainPowerTerms and the kicked velocities v(n+1).
struct GrainPowerArrays {
    const double* vx;
    const double* vy;
    const double* w;
    const double* dampingForceX;
    const double* dampingForceY;
    const double* slidingForceX;
    const double* slidingForceY;
    const double* pairTorque;
};

/// The grains' side of P_c and P_f for grains [i, end) in blocks of W's lanes (GrainPowerTerms):
/// P_c -= v . dampingForce, P_f -= v . slidingForce + w pairTorque. Returns the first grain left.
template <class W>
int grainPowersRun(const GrainPowerArrays& a, int i, int end, W& collisional, W& frictional) {
    using Ops = WideOps<W>;
    constexpr int lanes = Ops::lanes;
    for (; i + lanes <= end; i += lanes) {
        const W vx = Ops::load(a.vx + i), vy = Ops::load(a.vy + i);
        collisional -= vx * Ops::load(a.dampingForceX + i) + vy * Ops::load(a.dampingForceY + i);
        frictional -= (vx * Ops::load(a.slidingForceX + i) + vy * Ops::load(a.slidingForceY + i)) +
                      Ops::load(a.w + i) * Ops::load(a.pairTorque + i);
    }
    return i;
}

/// The boundary bodies' (floor grains', plow disks') side of their pairs: the same per-body terms as
/// GrainPowerTerms, summed over each body's reverse pairs (every one of its pairs is in a grain's row,
/// so it is the partner, and the pair acts on it with the opposite sign).
template <class T>
BoundaryForceTerms boundaryForceTermsOf(const NeighborList& list, const PairResults<T>& f, int b) {
    BoundaryForceTerms t;
    for (std::int32_t q = list.reverseStart[b]; q < list.reverseStart[b + 1]; ++q) {
        const std::int32_t p = list.reversePair[q];
        const double nx = f.normalX[p], ny = f.normalY[p], damping = f.normalDamping[p];
        const double tangential = f.tangentialForce[p];
        t.dampingX -= damping * nx;
        t.dampingY -= damping * ny;
        t.slidingX += tangential * ny;  // -F_t t, t = (-n_y, n_x)
        t.slidingY -= tangential * nx;
        t.tangentialSum += tangential;
    }
    return t;
}

/// The pairwise booking's arrays over the pair results of precision T (recording pointers if record).
template <class T>
DissipationArrays<T> dissipationArrays(const State& state, const NeighborList& list, const PairResults<T>& f,
                                       PairRecording& recording, bool record) {
    const bool spring = f.springPower.size() == list.partner.size() && !f.springPower.empty();
    return {state.vx.data(),
            state.vy.data(),
            state.spin.data(),
            state.radius.data(),
            list.row.data(),
            list.partner.data(),
            f.normalX.data(),
            f.normalY.data(),
            f.normalDamping.data(),
            f.tangentialForce.data(),
            spring ? f.springPower.data() : nullptr,
            record ? recording.collisionalPower.data() : nullptr,
            record ? recording.frictionalPower.data() : nullptr};
}

/// Recording: the wall's per-grain powers sized (and zeroed for adaptive activity, whose skipped chunks
/// dissipate nothing), before the chunks write them.
void sizeWallRecording(const State& state, WallContacts& wall, bool adaptive) {
    const size_t n = static_cast<size_t>(state.grainCount);
    if (!hasWallContacts(state, wall)) return;
    wall.collisionalPower.resize(n);
    wall.frictionalPower.resize(n);
    if (adaptive) {
        std::fill(wall.collisionalPower.begin(), wall.collisionalPower.end(), 0.0);
        std::fill(wall.frictionalPower.begin(), wall.frictionalPower.end(), 0.0);
    }
}

/// The wall's power arrays (recording: its per-grain powers, sized by sizeWallRecording).
WallPowerArrays wallPowerArrays(const State& state, WallContacts& wall, bool record) {
    const bool hasWall = hasWallContacts(state, wall);
    return {state.vx.data(),
            state.vy.data(),
            state.spin.data(),
            state.radius.data(),
            wall.normalDamping.data(),
            wall.tangentialForce.data(),
            wall.springPower.empty() ? nullptr : wall.springPower.data(),
            record && hasWall ? wall.collisionalPower.data() : nullptr,
            record && hasWall ? wall.frictionalPower.data() : nullptr};
}

}  // namespace

void World::Impl::listBoundaryBodies() {
    if (boundaryBodiesRevision == list.revision) return;
    boundaryBodies.clear();
    // A body none of whose pairs is listed has zero terms, and takes nothing from P_c and P_f (taking
    // zeros from a sum that starts at +0 leaves its bits): the blade's disks away from the grains (most
    // of the 801) are left out.
    const bool rows = list.reverseStart.size() == static_cast<size_t>(state.bodyCount()) + 1;
    auto listed = [&](int b) { return !rows || list.reverseStart[b + 1] > list.reverseStart[b]; };
    for (int b = state.grainCount; b < state.firstPlowDisk(); ++b)
        if ((state.vx[b] != 0.0 || state.vy[b] != 0.0 || state.spin[b] != 0.0) && listed(b)) boundaryBodies.push_back(b);
    for (int b = state.firstPlowDisk(); b < state.bodyCount(); ++b)
        if (listed(b)) boundaryBodies.push_back(b);
    boundaryTerms.resize(boundaryBodies.size());
    boundaryPairs = 0;
    if (rows)
        for (const std::int32_t b : boundaryBodies) boundaryPairs += list.reverseStart[b + 1] - list.reverseStart[b];
    boundaryBodiesRevision = list.revision;
}

void World::Impl::boundaryForceTerms() {
    pairForces.visit([&](const auto& f) {
        for (size_t k = 0; k < boundaryBodies.size(); ++k) boundaryTerms[k] = boundaryForceTermsOf(list, f, boundaryBodies[k]);
    });
}

DissipationSums World::Impl::boundaryPowers() const {
    // A body at rest (the floor) takes no power; the others' with their v(n+1).
    DissipationSums sums;
    for (size_t k = 0; k < boundaryBodies.size(); ++k) {
        const int b = boundaryBodies[k];
        const double vx = state.vx[b], vy = state.vy[b], w = state.spin[b];
        if (vx == 0.0 && vy == 0.0 && w == 0.0) continue;
        const BoundaryForceTerms& t = boundaryTerms[k];
        sums.collisionalPower -= vx * t.dampingX + vy * t.dampingY;
        sums.frictionalPower -= (vx * t.slidingX + vy * t.slidingY) + w * (-state.radius[b] * t.tangentialSum);
    }
    return sums;
}

void World::Impl::prepareGrainPowers() {
    const size_t n = static_cast<size_t>(state.grainCount);
    for (auto* v : {&grainPowers.dampingForceX, &grainPowers.dampingForceY, &grainPowers.slidingForceX,
                    &grainPowers.slidingForceY, &grainPowers.pairTorque})
        v->resize(n);
    if (recordContacts) sizeWallRecording(state, wall, false);
}

DissipationSums World::Impl::bookGrainPowers(int begin, int end, double springPower) {
    const GrainPowerArrays a{state.vx.data(),
                             state.vy.data(),
                             state.spin.data(),
                             grainPowers.dampingForceX.data(),
                             grainPowers.dampingForceY.data(),
                             grainPowers.slidingForceX.data(),
                             grainPowers.slidingForceY.data(),
                             grainPowers.pairTorque.data()};
    DissipationSums sums = wideThenScalar(begin, end, [&](int from, auto& collisional, auto& frictional) {
        return grainPowersRun(a, from, end, collisional, frictional);
    });
    sums.frictionalPower -= springPower;  // what the springs stored is not dissipated
    if (hasWallContacts(state, wall)) {
        const WallPowerArrays wallArrays = wallPowerArrays(state, wall, recordContacts);
        const DissipationSums wallSums = wideThenScalar(begin, end, [&](int from, auto& collisional, auto& frictional) {
            return wallPowersRun(wallArrays, from, end, collisional, frictional);
        });
        sums.collisionalPower += wallSums.collisionalPower;
        sums.frictionalPower += wallSums.frictionalPower;
    }
    return sums;
}

void World::Impl::bookDissipation() {
    // P_c = sum (F_n - k_n delta) d(delta)/dt and P_f = -sum F_t v_s (minus what the springs stored),
    // with the full-step velocities: the energy the forces of this step take out of the grains over
    // their two half kicks. The same loops run whether or not the contacts are recorded.
    const bool record = recordContacts;
    lastStepRecorded = record;
    const size_t pairs = list.partner.size();
    const bool adaptive = activity.enabled;
    const bool perBody = grainPowersBooked;
    grainPowersBooked = false;
    if (record) {
        pairRecording.collisionalPower.resize(pairs);
        pairRecording.frictionalPower.resize(pairs);
        if (adaptive) {  // the chunks and blocks an adaptive step skips dissipate nothing
            std::fill(pairRecording.collisionalPower.begin(), pairRecording.collisionalPower.end(), 0.0);
            std::fill(pairRecording.frictionalPower.begin(), pairRecording.frictionalPower.end(), 0.0);
        }
    }
    const int n = state.grainCount;
    const auto boundary = static_cast<size_t>(chunkCount());
    if (perBody) {
        // gatherKick booked the grains' side (and the wall); the floor's and the blade's side is left,
        // with their v(n+1) (a free blade's after kickBlade). Recording: each pair's own powers, by the
        // pairwise formula (their sum is the total to rounding; the total does not depend on recording).
        // Adaptive activity: the awake grains' side was booked (gatherKickAdaptive); the blade's disks
        // are always awake, and their pairs are evaluated at every step (NeighborList::plowChunks).
        // (Adaptive: gatherKickAdaptive's loop formed the terms, and booked them too unless the blade is
        // free: kickBlade gives its disks v(n+1) after the gather.)
        if (!boundaryPowersBooked) {
            listBoundaryBodies();
            if (!boundaryTermsFormed) boundaryForceTerms();
            chunkSums.dissipation[boundary] = boundaryPowers();
        }
        boundaryTermsFormed = boundaryPowersBooked = false;
        if (!record) return;
        if (adaptive) {
            bookPairwise(false);  // the recording only (the wall's per-grain powers with it)
            return;
        }
        pairForces.visit([&](const auto& f) {
            const auto a = dissipationArrays(state, list, f, pairRecording, true);
            pool.forChunks(chunkCount(), [&](int chunk) {
                const int firstGrain = chunk * kChunkSize, lastGrain = std::min(n, firstGrain + kChunkSize);
                const std::int32_t end = list.start[lastGrain];
                wideThenScalar(list.start[firstGrain], end, [&](std::int32_t from, auto& collisional, auto& frictional) {
                    return pairPowersRun(a, from, end, collisional, frictional);
                });
            });
        });
        return;
    }
    chunkSums.dissipation[boundary] = {};
    bookPairwise(true);
}

void World::Impl::bookPairwise(bool book) {
    // P_c, P_f over the pair list and the wall contacts, per chunk (book: into chunkSums.dissipation),
    // and while recording each pair's and wall contact's own powers.
    const bool record = recordContacts;
    const bool adaptive = activity.enabled;
    const int n = state.grainCount;
    const bool hasWall = hasWallContacts(state, wall);
    if (record) sizeWallRecording(state, wall, adaptive);
    WallPowerArrays wallArrays = wallPowerArrays(state, wall, record);
    if (adaptive) wallArrays.activityFlags = activity.bodyFlags.data();
    // Adaptive: the untouched chunks dissipate nothing, and the pool runs over the touched ones only.
    const int loopChunks = adaptive ? static_cast<int>(activity.touchedChunks.size()) : chunkCount();
    if (adaptive && book)
        for (int chunk = 0; chunk < chunkCount(); ++chunk)
            if (!activity.chunkTouched[static_cast<size_t>(chunk)]) chunkSums.dissipation[static_cast<size_t>(chunk)] = {};
    pairForces.visit([&](const auto& f) {
        auto a = dissipationArrays(state, list, f, pairRecording, record);
        if (adaptive) a.activityFlags = activity.bodyFlags.data();
        pool.forChunks(loopChunks, adaptive ? activity.touchedWeight.data() : nullptr, [&, hasWall](int k) {
            const int chunk = adaptive ? activity.touchedChunks[static_cast<size_t>(k)] : k;
            const int firstGrain = chunk * kChunkSize, lastGrain = std::min(n, firstGrain + kChunkSize);
            const std::int32_t begin = list.start[firstGrain], end = list.start[lastGrain];
            DissipationSums sums = wideThenScalar(begin, end, [&](std::int32_t from, auto& collisional, auto& frictional) {
                return pairPowersRun(a, from, end, collisional, frictional);
            });
            if (hasWall) {
                const DissipationSums wallSums =
                    wideThenScalar(firstGrain, lastGrain, [&](int from, auto& collisional, auto& frictional) {
                        return wallPowersRun(wallArrays, from, lastGrain, collisional, frictional);
                    });
                sums.collisionalPower += wallSums.collisionalPower;
                sums.frictionalPower += wallSums.frictionalPower;
            }
            if (book) chunkSums.dissipation[static_cast<size_t>(chunk)] = sums;
        });
    });
}

}  // namespace furrow
