// furrow — adaptive activity (numerics.activity = "adaptive"; MODEL.md, "Adaptive activity"): which
// grains sleep, when they wake, and the per-chunk lists and caches the stages consult.
//
// A step with activity runs sleepStage before kickDrift and wakeStage after the list (world.cpp).
//   sleepStage  quiet counters from v(n); a grain quiet for the hold time whose listed neighbours are
//               quiet or asleep, and that is farther than the wake distance from the blade, falls
//               asleep: v = w = 0, its kinetic energy booked as ledger.sleepDissipation.
//   wakeStage   a sleeping grain wakes when an awake grain touching it moves faster than wake_speed or
//               is pushed harder than wake_acceleration, or when its surface comes within wake_distance
//               of the blade's. A woken grain starts at rest (it missed this step's drift) and wakes its
//               own sleeping contacts once it moves: waking spreads as far as the disturbance does.
// Every decision reads the state only, in a fixed order, so it is the same for any thread count and
// for a run resumed from a state file (which keeps quiet_steps).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <thread>

#include "activity.h"
#include "pair_law.h"
#include "world_impl.h"

namespace furrow {

namespace {

/// The blade as a segment from the tip, and what a gap to it needs.
struct Blade {
    bool present = false;
    double tipX = 0, tipY = 0, cosAlpha = 0, sinAlpha = 0, length = 0, diskRadius = 0, period = 0;
};

Blade bladeOf(const Model& model, const State& state) {
    Blade b;
    if (state.plowDiskCount == 0) return b;
    b.present = true;
    b.tipX = state.plow.tipX;
    b.tipY = state.plow.tipY;
    const double alpha = model.scene.plow.angleOfAttack * std::numbers::pi / 180.0;
    b.cosAlpha = std::cos(alpha);
    b.sinAlpha = std::sin(alpha);
    b.length = model.scene.plow.bladeLength;
    b.diskRadius = state.radius[static_cast<size_t>(state.firstPlowDisk())];
    b.period = model.scene.domain.length;
    return b;
}

/// Gap between a disk's surface and the blade's (the fused disks' envelope) (unit: d).
double bladeGapOf(const Blade& b, double x, double y, double r) {
    if (!b.present) return 1e300;
    const double half = 0.5 * b.length * b.cosAlpha;
    double dx = x - (b.tipX + half);
    dx -= b.period * std::nearbyint(dx / b.period);
    dx += half;
    const double dy = y - b.tipY;
    const double along = std::clamp(dx * b.cosAlpha + dy * b.sinAlpha, 0.0, b.length);
    const double px = dx - along * b.cosAlpha, py = dy - along * b.sinAlpha;
    return std::sqrt(px * px + py * py) - r - b.diskRadius;
}

}  // namespace

std::int32_t World::Impl::holdSteps() const {
    const double steps = std::ceil(model.scene.numerics.sleepTime / model.timeStep);
    return static_cast<std::int32_t>(std::clamp(steps, 1.0, 1e9));
}

double World::Impl::bladeGap(int grain) const {
    return bladeGapOf(bladeOf(model, state), state.x[grain], state.y[grain], state.radius[grain]);
}

void World::Impl::resetActivity() {
    auto& a = activity;
    const int n = state.grainCount;
    const int chunks = chunkCount();
    a.enabled = model.scene.numerics.activity == ActivityMode::adaptive;
    if (!a.enabled) {
        state.quietSteps.clear();
        a = Activity{};
        return;
    }
    if (state.quietSteps.size() != static_cast<size_t>(n)) state.quietSteps.assign(static_cast<size_t>(n), 0);
    a.bodyFlags.assign(static_cast<size_t>(state.bodyCount()), 0);
    for (int i = 0; i < n; ++i)
        if (state.quietSteps[i] != kAsleep) a.bodyFlags[i] = Activity::kAwake;
    for (int b = state.firstPlowDisk(); b < state.bodyCount(); ++b) a.bodyFlags[b] = Activity::kAwake;
    const size_t c = static_cast<size_t>(chunks);
    a.chunkAwake.resize(c);
    a.chunkRuns.resize(c);
    a.chunkCandidates.resize(c);
    a.chunkHeld.resize(c);
    a.nextQuietSteps.resize(static_cast<size_t>(n));
    a.countersStep = -1;
    a.chunkChanged.assign(c, 1);
    a.chunkTouched.assign(c, 1);
    a.frozenPairs.assign(c, {});
    a.gravitational.assign(c, 0.0);
    a.sleepingDisplacement2.assign(c, 0.0);
    a.extentXMin.assign(c, 0.0);
    a.extentXMax.assign(c, 0.0);
    a.extentYMax.assign(c, 0.0);
    a.freshGrains.clear();
    a.chunkFull.assign(c, 0);
    a.fullChunks.clear();
    a.fullPass = true;
    a.shareSplit.clear();
}

void World::Impl::markChanged(int grain) {
    auto& a = activity;
    a.chunkChanged[static_cast<size_t>(grain / kChunkSize)] = 1;
    if (!list.hasPairs) return;
    for (std::int32_t q = list.reverseStart[grain]; q < list.reverseStart[grain + 1]; ++q)
        a.chunkChanged[static_cast<size_t>(list.reverseRow[q] / kChunkSize)] = 1;
}

void World::Impl::listBladeCandidates() {
    // The grains in the cells around the blade: those the wake distance can reach before the next build.
    // A sleeping grain has moved less than half the skin since the build, and the blade less than the
    // skin (rebuildIfNeeded), so a margin of the wake distance, both radii and twice the skin covers them.
    auto& out = list.bladeCandidates;
    out.clear();
    const Blade blade = bladeOf(model, state);
    if (!activity.enabled || !blade.present || list.gridNx == 0) return;
    const double margin =
        model.scene.numerics.wakeDistance + model.maxGrainRadius + blade.diskRadius + 2 * model.scene.numerics.skin;
    const double spanX = blade.length * blade.cosAlpha;
    const double xLow = blade.tipX + std::min(0.0, spanX) - margin, xHigh = blade.tipX + std::max(0.0, spanX) + margin;
    const double yLow = blade.tipY - margin, yHigh = blade.tipY + blade.length * blade.sinAlpha + margin;
    const int nx = list.gridNx, ny = list.gridNy;
    const int columnLow = static_cast<int>(std::floor(xLow / list.gridCellWidth));
    const int columnHigh = static_cast<int>(std::floor(xHigh / list.gridCellWidth));
    const int columns = std::min(nx, columnHigh - columnLow + 1);
    const int rowLow = std::clamp(static_cast<int>(std::floor((yLow - list.gridYMin) / list.gridCellHeight)), 0, ny - 1);
    const int rowHigh = std::clamp(static_cast<int>(std::floor((yHigh - list.gridYMin) / list.gridCellHeight)), 0, ny - 1);
    for (int row = rowLow; row <= rowHigh; ++row)
        for (int k = 0; k < columns; ++k) {
            const int cell = row * nx + ((columnLow + k) % nx + nx) % nx;
            for (int q = list.cellStart[cell]; q < list.cellStart[cell + 1]; ++q)
                if (list.cellBody[q] < state.grainCount) out.push_back(list.cellBody[q]);
        }
}

void World::Impl::countSleepingNeighbor(int grain, int change) {
    auto& counts = activity.sleepingNeighbors;
    for (std::int32_t p = list.start[grain]; p < list.start[grain + 1]; ++p)
        if (list.partner[p] < state.grainCount) counts[static_cast<size_t>(list.partner[p])] += change;
    for (std::int32_t q = list.reverseStart[grain]; q < list.reverseStart[grain + 1]; ++q)
        counts[static_cast<size_t>(list.reverseRow[q])] += change;
}

std::int32_t World::Impl::sleepingNeighborCount(int grain) const {
    const auto& flags = activity.bodyFlags;
    const int n = state.grainCount;
    std::int32_t count = 0;
    for (std::int32_t p = list.start[grain]; p < list.start[grain + 1]; ++p) {
        const std::int32_t j = list.partner[p];
        count += j < n && !(flags[j] & Activity::kAwake);
    }
    for (std::int32_t q = list.reverseStart[grain]; q < list.reverseStart[grain + 1]; ++q)
        count += !(flags[list.reverseRow[q]] & Activity::kAwake);
    return count;
}

void World::Impl::countSleepingNeighbors(const std::vector<std::int32_t>* chunks) {
    // Only the awake grains' counts are read (wakeCandidates); a sleeping grain's is counted when it
    // wakes (wakeStage), and the +-1 of its neighbours' events keep it right from then on.
    auto& a = activity;
    const int n = state.grainCount;
    a.sleepingNeighbors.resize(static_cast<size_t>(n));
    // Per chunk, sleepingNeighborCount of all its grains at once (the sleeping ones' counts are not read):
    // one loop over its rows' pairs (each pair's row from list.row) and one over its grains' reverse
    // entries (each entry's grain the partner of its pair), not two loops per grain.
    pool.forChunks(chunks ? static_cast<int>(chunks->size()) : chunkCount(), [&, n](int k) {
        const int chunk = chunks ? (*chunks)[static_cast<size_t>(k)] : k;
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        const std::uint8_t* __restrict flags = a.bodyFlags.data();
        const std::int32_t* __restrict row = list.row.data();
        const std::int32_t* __restrict partner = list.partner.data();
        const std::int32_t* __restrict reversePair = list.reversePair.data();
        const std::int32_t* __restrict reverseRow = list.reverseRow.data();
        std::int32_t* __restrict count = a.sleepingNeighbors.data();
        std::fill(count + begin, count + end, 0);
        for (std::int32_t p = list.start[begin], last = list.start[end]; p < last; ++p) {
            const std::int32_t j = partner[p];
            count[row[p]] += j < n && !(flags[j] & Activity::kAwake);
        }
        for (std::int32_t q = list.reverseStart[begin], last = list.reverseStart[end]; q < last; ++q)
            count[partner[reversePair[q]]] += !(flags[reverseRow[q]] & Activity::kAwake);
    });
}

void World::Impl::refreshChunkCaches(int chunk) {
    auto& a = activity;
    const size_t c = static_cast<size_t>(chunk);
    const int begin = chunk * kChunkSize, end = std::min(state.grainCount, begin + kChunkSize);
    auto& awake = a.chunkAwake[c];
    awake.clear();
    auto& runs = a.chunkRuns[c];
    runs.clear();
    double displacement2 = 0;
    double xMin = 1e300, xMax = -1e300, yMax = -1e300;
    const bool references = list.referenceX.size() == static_cast<size_t>(state.grainCount);
    for (int i = begin; i < end; ++i) {
        if (a.bodyFlags[i] & Activity::kAwake) {
            awake.push_back(i);
            runs.add(i);
        } else if (references) {
            const double dx = state.x[i] - list.referenceX[i], dy = state.y[i] - list.referenceY[i];
            displacement2 = std::max(displacement2, dx * dx + dy * dy);
        }
        xMin = std::min(xMin, state.x[i]);
        xMax = std::max(xMax, state.x[i]);
        yMax = std::max(yMax, state.y[i]);
    }
    a.gravitational[c] = chunkGravitational(begin, end);
    a.sleepingDisplacement2[c] = displacement2;
    a.extentXMin[c] = xMin;
    a.extentXMax[c] = xMax;
    a.extentYMax[c] = yMax;

    // Pairs of two bodies that are not awake (sleeping grains, floor grains): their energy and overlap
    // depend on positions only, which do not change while they sleep.
    PairSums frozen;
    if (list.hasPairs && list.start.size() == static_cast<size_t>(state.grainCount) + 1) {
        const auto law = contactLawConstants<double>(model.scene.material, model.eta, model.timeStep, false);
        const double length = model.scene.domain.length, invLength = 1.0 / length;
        // One loop over the chunk's pairs in list order (each pair's row from list.row), not a loop per
        // row: the same pairs in the same order.
        const std::uint8_t* __restrict flags = a.bodyFlags.data();
        const std::int32_t* __restrict row = list.row.data();
        const std::int32_t* __restrict partner = list.partner.data();
        const double* __restrict x = state.x.data();
        const double* __restrict y = state.y.data();
        const double* __restrict radius = state.radius.data();
        const double* __restrict inverseRadius = invRadius.data();
        for (std::int32_t p = list.start[begin], last = list.start[end]; p < last; ++p) {
            const std::int32_t i = row[p], j = partner[p];
            if ((flags[i] | flags[j]) & Activity::kAwake) continue;
            double dx = x[i] - x[j];
            dx = dx - length * roundToNearest(dx * invLength);
            const double dy = y[i] - y[j];
            const double touch = radius[i] + radius[j];
            const double distance2 = dx * dx + dy * dy;
            if (!(distance2 < touch * touch)) continue;
            const double overlap = touch - sqrtOf(distance2);
            const double kn = pairStiffness(law, inverseRadius[i] + inverseRadius[j]);
            frozen.elastic += 0.5 * kn * (overlap * overlap);
            frozen.contacts += 1.0;
            frozen.maxOverlapFraction = maxOf(frozen.maxOverlapFraction, overlap * maxOf(inverseRadius[i], inverseRadius[j]));
        }
    }
    a.frozenPairs[c] = frozen;
    refreshPairFlags(chunk);
    a.chunkChanged[c] = 0;
}

void World::Impl::refreshChangedChunks() {
    auto& a = activity;
    auto& changed = a.scratchChunks;
    changed.clear();
    for (int c = 0; c < chunkCount(); ++c)
        if (a.chunkChanged[static_cast<size_t>(c)]) changed.push_back(c);
    if (changed.empty()) return;
    pool.forChunksInShares(static_cast<int>(changed.size()), sharesOf(changed),
                           [&](int k) { refreshChunkCaches(changed[static_cast<size_t>(k)]); });
}

void World::Impl::buildTouched() {
    auto& a = activity;
    const int chunks = chunkCount();
    a.awakeChunks.clear();
    a.touchedChunks.clear();
    a.awakeCount = 0;
    for (int c = 0; c < chunks; ++c) {
        const auto& awake = a.chunkAwake[static_cast<size_t>(c)];
        a.awakeCount += static_cast<std::int32_t>(awake.size());
        if (!awake.empty()) a.awakeChunks.push_back(c);
    }
    if (a.fullPass || !list.hasPairs) {
        a.chunkTouched.assign(static_cast<size_t>(chunks), 1);
        for (int c = 0; c < chunks; ++c) a.touchedChunks.push_back(c);
        weighTouched();
        return;
    }
    a.chunkTouched.assign(static_cast<size_t>(chunks), 0);
    auto touch = [&](std::int32_t body) {
        if (body < state.grainCount) a.chunkTouched[static_cast<size_t>(body / kChunkSize)] = 1;
        for (std::int32_t q = list.reverseStart[body]; q < list.reverseStart[body + 1]; ++q)
            a.chunkTouched[static_cast<size_t>(list.reverseRow[q] / kChunkSize)] = 1;
    };
    // An awake chunk touches itself and the chunks whose rows hold pairs of its grains (listed at each
    // build for all its grains: visiting a chunk none of whose pairs has an awake end changes no sum).
    for (int c : a.awakeChunks) {
        a.chunkTouched[static_cast<size_t>(c)] = 1;
        for (std::int32_t other : list.reverseChunks[static_cast<size_t>(c)]) a.chunkTouched[static_cast<size_t>(other)] = 1;
    }
    for (std::int32_t i : a.freshGrains) touch(i);
    for (std::int32_t c : list.plowChunks) a.chunkTouched[static_cast<size_t>(c)] = 1;  // touch(b) of every blade disk
    for (std::int32_t c : a.fullChunks) a.chunkTouched[static_cast<size_t>(c)] = 1;
    for (int c = 0; c < chunks; ++c)
        if (a.chunkTouched[static_cast<size_t>(c)]) a.touchedChunks.push_back(c);
    weighTouched();
}

std::int32_t World::Impl::chunkWeight(int chunk, bool full) const {
    // A chunk's awake grains set most of a loop's work on it; a chunk evaluated in full (after a build)
    // costs all its pairs; any visited chunk a little (its blocks of pairs are scanned).
    return (full ? kChunkSize : static_cast<std::int32_t>(activity.chunkAwake[static_cast<size_t>(chunk)].size())) + 16;
}

void World::Impl::weighTouched() {
    auto& a = activity;
    a.touchedWeight.resize(a.touchedChunks.size() + 1);
    for (size_t k = 0; k < a.touchedChunks.size(); ++k) {
        const int c = a.touchedChunks[k];
        a.touchedWeight[k] = chunkWeight(c, a.fullPass || a.chunkFull[static_cast<size_t>(c)]);
    }
    // gatherKickAdaptive's last task, the boundary bodies' terms: a few loads per pair of theirs.
    listBoundaryBodies();
    a.touchedWeight.back() = boundaryPairs / 4 + static_cast<std::int32_t>(boundaryBodies.size()) / 8 + 1;
    // The cuts of this step's shares (Activity::shareSplit), as the pool cuts by weights: the pair and
    // gather loops weigh the chunks alike, and the gather's last task (the boundary terms, in the last
    // share) counts half in each (the chunks' weights doubled), so the two loops' shares are off by the
    // same small amount.
    const int threads = pool.threads();
    a.shareSplit.clear();
    if (threads < 2) return;
    const size_t chunks = a.touchedChunks.size();
    a.shareWeight.resize(chunks + 1);
    for (size_t k = 0; k < chunks; ++k) a.shareWeight[k] = 2 * a.touchedWeight[k];
    a.shareWeight[chunks] = a.touchedWeight.back();
    ThreadPool::weightedShareEnds(a.shareWeight.data(), static_cast<int>(chunks) + 1, threads, a.shareEnds);
    for (const std::int32_t k : a.shareEnds)
        a.shareSplit.push_back(static_cast<size_t>(k) < chunks ? a.touchedChunks[static_cast<size_t>(k)] : chunkCount());
}

const std::int32_t* World::Impl::sharesOf(const std::vector<std::int32_t>& chunks) {
    auto& a = activity;
    if (a.shareSplit.empty() || a.shareSplit.size() + 1 != static_cast<size_t>(pool.threads())) return nullptr;
    a.shareEnds.clear();
    for (const std::int32_t split : a.shareSplit)
        a.shareEnds.push_back(static_cast<std::int32_t>(std::lower_bound(chunks.begin(), chunks.end(), split) - chunks.begin()));
    return a.shareEnds.data();
}

void World::Impl::kernelsThenGathers(ChunkTask kernel, ChunkTask afterChunk) {
    auto& a = activity;
    const auto& touched = a.touchedChunks;
    const int count = static_cast<int>(touched.size());
    const int threads = pool.threads();
    const std::int32_t* shares = threads > 1 ? sharesOf(touched) : nullptr;
    if ((threads > 1 && !shares) || list.reverseChunks.size() != static_cast<size_t>(chunkCount())) {
        // No cut of this step's shares, or no rows to tell what a gather waits for: two loops.
        pool.forChunksInShares(count, shares, [&](int k) { kernel(touched[static_cast<size_t>(k)]); });
        pool.forChunksInShares(count + 1, shares,
                               [&](int k) { afterChunk(k == count ? chunkCount() : touched[static_cast<size_t>(k)]); });
        return;
    }
    if (a.kernelDoneSize < static_cast<size_t>(chunkCount())) {
        a.kernelDoneSize = static_cast<size_t>(chunkCount());
        a.kernelDone = std::make_unique<std::atomic<std::uint32_t>[]>(a.kernelDoneSize);
        a.contactLoop = 0;
    }
    if (++a.contactLoop == 0) {  // the loop number wrapped: no flag may hold a new loop's number
        for (size_t c = 0; c < a.kernelDoneSize; ++c) a.kernelDone[c].store(0, std::memory_order_relaxed);
        a.contactLoop = 1;
    }
    const std::uint32_t loop = a.contactLoop;
    // The threads' shares of the touched chunks (as the step's other loops cut them), [shareBegin(t),
    // shareEnd(t)) of touched; the boundary task in the last one.
    const int shareCount = shares ? threads : 1;
    auto shareBegin = [&](int t) { return t == 0 ? 0 : static_cast<int>(shares[t - 1]); };
    auto shareEnd = [&](int t) { return t + 1 == shareCount ? count : static_cast<int>(shares[t]); };
    // Which share each chunk's tasks are in (-1: not touched), and the gathers that wait for a kernel of
    // another share (an earlier one: reverseChunks are chunks before).
    auto& share = a.contactShare;
    share.assign(static_cast<size_t>(chunkCount()), -1);
    for (int t = 0; t < shareCount; ++t)
        for (int k = shareBegin(t); k < shareEnd(t); ++k) share[static_cast<size_t>(touched[static_cast<size_t>(k)])] = t;
    auto& waits = a.gatherWaits;
    waits.assign(static_cast<size_t>(chunkCount()), 0);
    for (const std::int32_t c : touched)
        for (const std::int32_t d : list.reverseChunks[static_cast<size_t>(c)])
            if (share[static_cast<size_t>(d)] >= 0 && share[static_cast<size_t>(d)] != share[static_cast<size_t>(c)])
                waits[static_cast<size_t>(c)] = 1;
    auto& order = a.contactOrder;
    order.clear();
    auto& ends = a.contactShareEnds;
    ends.clear();
    for (int t = 0; t < shareCount; ++t) {
        const int first = shareBegin(t), last = shareEnd(t);
        for (int k = first; k < last; ++k) order.push_back(2 * k);
        for (int k = first; k < last; ++k)
            if (!waits[static_cast<size_t>(touched[static_cast<size_t>(k)])]) order.push_back(2 * k + 1);
        for (int k = first; k < last; ++k)
            if (waits[static_cast<size_t>(touched[static_cast<size_t>(k)])]) order.push_back(2 * k + 1);
        if (t + 1 == shareCount) order.push_back(2 * count + 1);
        ends.push_back(static_cast<std::int32_t>(order.size()));
    }
    auto done = [&](std::int32_t chunk) {
        return !a.chunkTouched[static_cast<size_t>(chunk)] ||
               a.kernelDone[static_cast<size_t>(chunk)].load(std::memory_order_acquire) == loop;
    };
    auto waitFor = [&](std::int32_t chunk) {
        for (int spin = 0; !done(chunk); ++spin) {
            if (spin < 2000) ThreadPool::spinPause();
            else std::this_thread::yield();  // the thread that runs that kernel may wait for this core
        }
    };
    pool.forChunksInShares(static_cast<int>(order.size()), ends.data(), [&](int task) {
        const int item = order[static_cast<size_t>(task)];
        const int k = item / 2;
        if (item % 2 == 0) {
            const std::int32_t chunk = touched[static_cast<size_t>(k)];
            kernel(chunk);
            a.kernelDone[static_cast<size_t>(chunk)].store(loop, std::memory_order_release);
            return;
        }
        if (k == count) {
            for (const std::int32_t c : touched) waitFor(c);
            afterChunk(chunkCount());
            return;
        }
        const std::int32_t chunk = touched[static_cast<size_t>(k)];
        waitFor(chunk);
        for (const std::int32_t d : list.reverseChunks[static_cast<size_t>(chunk)]) waitFor(d);
        afterChunk(chunk);
    });
}

void World::Impl::sleepStage() {
    auto& a = activity;
    for (std::int32_t i : a.freshGrains) a.bodyFlags[i] &= static_cast<std::uint8_t>(~Activity::kFresh);
    a.freshGrains.clear();
    refreshChangedChunks();
    if (!list.hasPairs) return;  // the neighbour condition needs the rows
    const auto& numerics = model.scene.numerics;
    const std::int32_t hold = holdSteps();
    const double quietSpeed2 = numerics.sleepSpeed * numerics.sleepSpeed;
    const int n = state.grainCount;
    const int firstPlow = state.firstPlowDisk();
    std::int32_t* quiet = state.quietSteps.data();
    auto& next = a.nextQuietSteps;
    next.resize(static_cast<size_t>(n));
    auto& chunksNow = a.scratchChunks;  // the chunks with awake grains now
    chunksNow.clear();
    auto& weight = a.loopWeight;
    weight.clear();
    for (int c = 0; c < chunkCount(); ++c)
        if (!a.chunkAwake[static_cast<size_t>(c)].empty()) {
            chunksNow.push_back(c);
            weight.push_back(chunkWeight(c, false));
        }
    // 1. Quiet counters, from v(n): an awake grain's new counter (quietAfter), written to nextQuietSteps
    //    and copied to the state by kickDriftAdaptive's loop, so this one loop can read its neighbours'
    //    counters as they were and form their new ones itself (the same values as a loop of its own).
    // 2. Candidates: quiet for the hold time, every listed neighbour quiet or asleep, no blade disk
    //    among them, and farther than the wake distance from the blade.
    const Blade blade = bladeOf(model, state);
    // The arrays as plain pointers: the loop's stores (next) then do not make the compiler reload them.
    const double* __restrict radius = state.radius.data();
    const double* __restrict spin = state.spin.data();
    const double* __restrict vx = state.vx.data();
    const double* __restrict vy = state.vy.data();
    const std::int32_t* __restrict rowStart = list.start.data();
    const std::int32_t* __restrict partner = list.partner.data();
    const std::int32_t* __restrict reverseStart = list.reverseStart.data();
    const std::int32_t* __restrict reverseRow = list.reverseRow.data();
    std::int32_t* __restrict nextQuiet = next.data();
    // By value: the task below copies them, so the pointers stay in registers across its calls.
    const auto quietAfter = [=](std::int32_t i) {
        return quietStepsAfter(vx[i], vy[i], radius[i] * spin[i], quietSpeed2, quiet[i], hold);
    };
    const auto settled = [=](std::int32_t body) {
        if (body >= firstPlow) return false;
        if (body >= n) return true;  // floor grain
        if (quiet[body] == kAsleep) return true;
        // Awake, so counted in step 1: quietAfter(body) >= hold, its speed looked at only if the count can reach the hold.
        return quiet[body] + 1 >= hold && quietAfter(body) >= hold;
    };
    const double* __restrict x = state.x.data();
    const double* __restrict y = state.y.data();
    const double wakeDistance = numerics.wakeDistance;
    // The counters formed by the last step's kick (adaptiveBodySums): only the grains quiet for the hold
    // time are left to look at.
    const bool early = a.countersStep == state.step && a.countersRevision == list.revision &&
                       a.countersHold == hold && a.countersSpeed2 == quietSpeed2;
    a.countersStep = -1;
    auto sleepTests = [&](int k) {
        const auto counterOf = quietAfter;
        const auto neighbourSettled = settled;
        std::int32_t* __restrict out = nextQuiet;
        const std::int32_t* __restrict rows = rowStart;
        const std::int32_t* __restrict partners = partner;
        const std::int32_t* __restrict reverse = reverseStart;
        const std::int32_t* __restrict reverseRows = reverseRow;
        const std::int32_t holdSteps = hold;
        const size_t c = static_cast<size_t>(chunksNow[static_cast<size_t>(k)]);
        auto& candidates = a.chunkCandidates[c];
        candidates.clear();
        auto look = [&](int i) {  // a grain quiet for the hold time
            bool ok = true;
            for (std::int32_t p = rows[i]; ok && p < rows[i + 1]; ++p) ok = neighbourSettled(partners[p]);
            for (std::int32_t q = reverse[i]; ok && q < reverse[i + 1]; ++q) ok = neighbourSettled(reverseRows[q]);
            if (ok && bladeGapOf(blade, x[i], y[i], radius[i]) > wakeDistance) candidates.push_back(i);
        };
        if (early) {
            for (const std::int32_t i : a.chunkHeld[c]) look(i);
            return;
        }
        // Per run of consecutive awake grains: the counters first (a loop over a range, wide), then the
        // few grains quiet for the hold time are looked at (settled reads the counters before this step,
        // so the order of the two passes changes nothing).
        forEachRun(a.chunkRuns[c], [&](int first, int last) {
            for (int i = first; i < last; ++i) out[i] = counterOf(i);
            for (int i = first; i < last; ++i)
                if (out[i] >= holdSteps) look(i);
        });
    };
    // Cut where the step's other loops are (sharesOf), else by the chunks' weights.
    if (const std::int32_t* shares = sharesOf(chunksNow))
        pool.forChunksInShares(static_cast<int>(chunksNow.size()), shares, sleepTests);
    else
        pool.forChunks(static_cast<int>(chunksNow.size()), weight.data(), sleepTests);
    a.countersPending = true;
    // 3. Fall asleep, in chunk order: the kinetic energy taken away is booked.
    double removed = 0;
    for (int c : chunksNow) {
        double kinetic = 0;
        for (std::int32_t i : a.chunkCandidates[static_cast<size_t>(c)]) {
            const double m = mass[i], r = state.radius[i];
            kinetic += 0.5 * m * (state.vx[i] * state.vx[i] + state.vy[i] * state.vy[i]) +
                       0.5 * (state.spin[i] * state.spin[i]) * 0.5 * (m * (r * r));
            state.vx[i] = state.vy[i] = state.spin[i] = 0.0;
            quiet[i] = kAsleep;
            a.bodyFlags[i] = Activity::kFresh;
            a.freshGrains.push_back(i);
            markChanged(i);
            countSleepingNeighbor(i, 1);
        }
        removed += kinetic;
        a.chunkCandidates[static_cast<size_t>(c)].clear();
    }
    state.ledger.sleepDissipation += removed;
    // The chunks this changed are refreshed by kickDriftAdaptive, in its loop.
}

void World::Impl::wakeCandidates(int chunk) {
    // Sleeping grains touched by an awake grain of the chunk that moves fast or is pushed hard (x(n+1),
    // v(n+1/2), F(n)); reads the awake grain and its sleeping neighbours only (they do not move).
    auto& a = activity;
    const auto& numerics = model.scene.numerics;
    const double wakeSpeed2 = numerics.wakeSpeed * numerics.wakeSpeed;
    const double quietSpeed2 = numerics.sleepSpeed * numerics.sleepSpeed;
    const double wakeForce = numerics.wakeAcceleration * std::max(model.scene.domain.gravity, 1e-300);
    const double wakeForce2 = wakeForce * wakeForce;
    const int n = state.grainCount;
    const double length = model.scene.domain.length;
    const size_t c = static_cast<size_t>(chunk);
    auto& candidates = a.chunkCandidates[c];
    candidates.clear();
    // The arrays as plain pointers (locals: push_back's call does not make the compiler reload them).
    const double* __restrict x = state.x.data();
    const double* __restrict y = state.y.data();
    const double* __restrict vx = state.vx.data();
    const double* __restrict vy = state.vy.data();
    const double* __restrict spin = state.spin.data();
    const double* __restrict fx = state.fx.data();
    const double* __restrict fy = state.fy.data();
    const double* __restrict radius = state.radius.data();
    const double* __restrict grainMass = mass.data();
    const std::uint8_t* __restrict flags = a.bodyFlags.data();
    const std::int32_t* __restrict sleeping = a.sleepingNeighbors.data();
    const std::int32_t* __restrict rowStart = list.start.data();
    const std::int32_t* __restrict partner = list.partner.data();
    const std::int32_t* __restrict reverseStart = list.reverseStart.data();
    const std::int32_t* __restrict reverseRow = list.reverseRow.data();
    auto look = [&](std::int32_t i) {
        if (sleeping[i] == 0) return;  // nothing to wake
        const double rolling = radius[i] * spin[i];
        const double speed2 = vx[i] * vx[i] + vy[i] * vy[i] + rolling * rolling;
        const double force2 = fx[i] * fx[i] + fy[i] * fy[i];
        const double m = grainMass[i];
        // Pushed: a net force above the threshold on a grain that moves (faster than sleep_speed). A
        // grain just woken carries its contacts' static load without the friction that held it
        // (regularized Coulomb has none at rest): at rest, its force alone must not wake the bed.
        const bool pushed = speed2 > quietSpeed2 && force2 > wakeForce2 * m * m;
        if (!(speed2 > wakeSpeed2) && !pushed) return;
        auto visit = [&](std::int32_t j) {
            if (j >= n || (flags[j] & Activity::kAwake)) return;
            double dx = x[i] - x[j];
            dx -= length * std::nearbyint(dx / length);
            const double dy = y[i] - y[j];
            const double touch = radius[i] + radius[j];
            if (dx * dx + dy * dy < touch * touch) candidates.push_back(j);
        };
        for (std::int32_t p = rowStart[i]; p < rowStart[i + 1]; ++p) visit(partner[p]);
        for (std::int32_t q = reverseStart[i]; q < reverseStart[i + 1]; ++q) visit(reverseRow[q]);
    };
    // Per run of consecutive awake grains (the awake list's), in eights: most awake grains have no
    // sleeping neighbour (the counts are >= 0: their OR is 0), and an eight of them is passed over by one
    // wide test instead of a test and a branch a grain.
    constexpr int kEight = 8;
    forEachRun(a.chunkRuns[c], [&](int first, int last) {
        int i = first;
        for (; i + kEight <= last; i += kEight) {
            std::int32_t any = 0;
            for (int k = 0; k < kEight; ++k) any |= sleeping[i + k];
            if (any == 0) continue;
            for (int k = 0; k < kEight; ++k) look(i + k);
        }
        for (; i < last; ++i) look(i);
    });
}

void World::Impl::wakeStage() {
    auto& a = activity;
    if (!list.hasPairs) return;
    const auto& numerics = model.scene.numerics;
    auto& chunksNow = a.scratchChunks;
    if (a.wakeCandidatesBuild == list.builds) {
        // 1. Found by kickDriftAdaptive's loop, right after each chunk's drift (the list has not been
        //    rebuilt since: the same rows, awake lists and positions as a loop here would see).
        chunksNow.swap(a.driftChunks);
    } else {
        // 1. The list was rebuilt after the drift: from its rows. A build that sorted the grains (or made
        //    new rows) marked every chunk changed, and their awake lists still name the old order: remake
        //    the changed chunks' caches first (the contact stage would; it then finds them current).
        refreshChangedChunks();  // uses scratchChunks: before chunksNow is filled
        chunksNow.clear();
        for (int c = 0; c < chunkCount(); ++c)
            if (!a.chunkAwake[static_cast<size_t>(c)].empty()) chunksNow.push_back(c);
        pool.forChunksInShares(static_cast<int>(chunksNow.size()), sharesOf(chunksNow),
                               [&](int k) { wakeCandidates(chunksNow[static_cast<size_t>(k)]); });
    }
    a.wakeCandidatesBuild = -1;
    auto& woken = a.woken;
    woken.clear();
    for (int c : chunksNow) {
        auto& candidates = a.chunkCandidates[static_cast<size_t>(c)];
        woken.insert(woken.end(), candidates.begin(), candidates.end());
        candidates.clear();
    }
    // 2. Sleeping grains near the blade, from the grains listed at the last build (listBladeCandidates).
    const Blade blade = bladeOf(model, state);
    if (blade.present)
        for (const std::int32_t j : list.bladeCandidates) {
            if (a.bodyFlags[j] & Activity::kAwake) continue;
            if (bladeGapOf(blade, state.x[j], state.y[j], state.radius[j]) <= numerics.wakeDistance) woken.push_back(j);
        }
    // 3. Wake (a grain named twice wakes once); a woken grain starts at rest, quiet from 0.
    for (std::int32_t j : woken) {
        if (a.bodyFlags[j] & Activity::kAwake) continue;
        a.bodyFlags[j] = Activity::kAwake;
        state.quietSteps[j] = 0;
        markChanged(j);
        countSleepingNeighbor(j, -1);
        a.sleepingNeighbors[static_cast<size_t>(j)] = sleepingNeighborCount(j);  // not kept while it slept
    }
}

namespace {

/// What adaptiveBodySums reads and writes, as plain pointers (its stores to v and w then do not make
/// the compiler reload them at every grain).
struct BodySumArrays {
    double* __restrict vx;
    double* __restrict vy;
    double* __restrict spin;
    const double* __restrict fx;
    const double* __restrict fy;
    const double* __restrict torque;
    const double* __restrict invMass;
    const double* __restrict invInertia;
    const double* __restrict mass;
    const double* __restrict radius;
    const double* __restrict dampingForceX;
    const double* __restrict dampingForceY;
    const double* __restrict slidingForceX;
    const double* __restrict slidingForceY;
    const double* __restrict pairTorque;
    const double* __restrict wallNormalDamping;
    const double* __restrict wallTangentialForce;
    // The next sleep stage's counters (sleepStage's quietAfter, from v(n+1)), with Counters.
    const std::int32_t* __restrict quietSteps;
    std::int32_t* __restrict nextQuietSteps;
    std::int32_t hold;
    double quietSpeed2;
};

/// v += dt/2 F / m over grains [first, last) (restrict parameters: the loop is then wide).
inline void kickRange(double* __restrict velocity, const double* __restrict force, const double* __restrict inverse,
                      double halfDt, int first, int last) {
    for (int i = first; i < last; ++i) velocity[i] += halfDt * force[i] * inverse[i];
}

/// The kick, the body sums and the powers of the awake grains, per run of consecutive ones: the kick
/// and each grain's terms over a range (wide), then the terms added one grain at a time, each sum in the
/// order of the list, as one loop per sum over the grains would (the same bits). Without Energies only
/// the kick and the powers (the kinetic energies and momentum are left at 0: a step whose outputs
/// nobody reads, see World::Impl::bodyEnergiesDeferred).
template <bool Kick, bool Energies, bool Powers, bool Wall, bool Counters = false>
void sumAwakeBodies(const BodySumArrays& a, const GrainRuns& runs, double halfDt, BodySums& sums,
                    double& collisional, double& frictional, std::vector<std::int32_t>* held = nullptr) {
    constexpr int kBlock = 32;
    double translational = 0, rotational = 0, momentumX = 0, pc = 0, pf = 0;
    forEachRun(runs, [&](int first, int last) {
        if constexpr (Kick) {
            kickRange(a.vx, a.fx, a.invMass, halfDt, first, last);
            kickRange(a.vy, a.fy, a.invMass, halfDt, first, last);
            kickRange(a.spin, a.torque, a.invInertia, halfDt, first, last);
        }
        for (int from = first; from < last; from += kBlock) {
            const int count = std::min(kBlock, last - from);
            double kinetic[kBlock], rolling[kBlock], momentum[kBlock], damping[kBlock], sliding[kBlock];
            double wallDamping[kBlock], wallSliding[kBlock];
            for (int k = 0; k < count; ++k) {
                const int i = from + k;
                const double vx = a.vx[i], vy = a.vy[i], w = a.spin[i];
                if constexpr (Energies) {
                    const double m = a.mass[i], r = a.radius[i];
                    kinetic[k] = 0.5 * m * (vx * vx + vy * vy);
                    rolling[k] = 0.5 * (w * w) * 0.5 * (m * (r * r));
                    momentum[k] = m * vx;
                }
                if constexpr (Powers) {
                    damping[k] = vx * a.dampingForceX[i] + vy * a.dampingForceY[i];
                    sliding[k] = (vx * a.slidingForceX[i] + vy * a.slidingForceY[i]) + w * a.pairTorque[i];
                    if constexpr (Wall) {
                        const ContactPowers<double> wallPower = contactPowers(
                            0.0, 1.0, vx, vy, a.radius[i] * w, a.wallNormalDamping[i], a.wallTangentialForce[i], 0.0);
                        wallDamping[k] = wallPower.collisional;
                        wallSliding[k] = wallPower.frictional;
                    }
                }
                if constexpr (Counters)
                    a.nextQuietSteps[i] = quietStepsAfter(vx, vy, a.radius[i] * w, a.quietSpeed2, a.quietSteps[i], a.hold);
            }
            if constexpr (Counters)
                for (int i = from; i < from + count; ++i)
                    if (a.nextQuietSteps[i] >= a.hold) held->push_back(i);
            for (int k = 0; k < count; ++k) {
                if constexpr (Energies) {
                    translational += kinetic[k];
                    rotational += rolling[k];
                    momentumX += momentum[k];
                }
                if constexpr (Powers) {
                    pc -= damping[k];
                    pf -= sliding[k];
                    if constexpr (Wall) {
                        pc += wallDamping[k];
                        pf += wallSliding[k];
                    }
                }
            }
        }
    });
    sums.translationalKinetic = translational;
    sums.rotationalKinetic = rotational;
    sums.momentumX = momentumX;
    collisional = pc;
    frictional = pf;
}

}  // namespace

BodySums World::Impl::adaptiveBodySums(int chunk, bool kick, DissipationSums* powers) {
    auto& a = activity;
    const size_t c = static_cast<size_t>(chunk);
    const int begin = chunk * kChunkSize, end = std::min(state.grainCount, begin + kChunkSize);
    const double halfDt = kick ? 0.5 * model.timeStep : 0.0;
    const auto& awake = a.chunkAwake[c];
    // A step's energies and momentum wait for measure, which forms them only if it publishes (with
    // the kick done, by the pass without powers below: the same terms in the same order).
    const bool energies = !(powers && kick && bodyEnergiesDeferred);
    BodySums sums;
    // The second half kick of the awake grains, and the sums a sleeping grain adds nothing to. With the
    // powers: P_c = -sum v . dampingForce, P_f = -sum (v . slidingForce + w pairTorque) over the awake
    // grains (a sleeping grain's v = w = 0 exactly: sleepStage zeroes them, no stage moves it, a state
    // file with a moving sleeper is refused), plus their flat-wall contacts (n = +y, v_wall = 0).
    if (!awake.empty()) {
        const GrainPowerTerms& t = grainPowers;
        const bool hasWall = powers && hasWallContacts(state, wall);
        const BodySumArrays arrays{state.vx.data(),
                                   state.vy.data(),
                                   state.spin.data(),
                                   state.fx.data(),
                                   state.fy.data(),
                                   state.torque.data(),
                                   invMass.data(),
                                   invInertia.data(),
                                   mass.data(),
                                   state.radius.data(),
                                   powers ? t.dampingForceX.data() : nullptr,
                                   powers ? t.dampingForceY.data() : nullptr,
                                   powers ? t.slidingForceX.data() : nullptr,
                                   powers ? t.slidingForceY.data() : nullptr,
                                   powers ? t.pairTorque.data() : nullptr,
                                   hasWall ? wall.normalDamping.data() : nullptr,
                                   hasWall ? wall.tangentialForce.data() : nullptr,
                                   state.quietSteps.data(),
                                   a.nextQuietSteps.data(),
                                   holdSteps(),
                                   model.scene.numerics.sleepSpeed * model.scene.numerics.sleepSpeed};
        double collisional = 0, frictional = 0;
        if (!powers) {
            if (kick) sumAwakeBodies<true, true, false, false>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional);
            else sumAwakeBodies<false, true, false, false>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional);
        } else if (!energies) {  // the kick and the powers only (the kick always comes with them here)
            // and the next sleep stage's counters
            auto& held = a.chunkHeld[c];
            held.clear();
            if (hasWall) sumAwakeBodies<true, false, true, true, true>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional, &held);
            else sumAwakeBodies<true, false, true, false, true>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional, &held);
        } else if (hasWall) {
            if (kick) sumAwakeBodies<true, true, true, true>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional);
            else sumAwakeBodies<false, true, true, true>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional);
        } else {
            if (kick) sumAwakeBodies<true, true, true, false>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional);
            else sumAwakeBodies<false, true, true, false>(arrays, a.chunkRuns[c], halfDt, sums, collisional, frictional);
        }
        if (powers) *powers = {collisional, frictional};
    } else if (powers) {
        *powers = {0.0, 0.0};
    }
    // Potential energy: every grain, cached while the chunk sleeps.
    if (energies) sums.gravitational = awake.empty() ? a.gravitational[c] : chunkGravitational(begin, end);
    return sums;
}

double World::Impl::chunkGravitational(int begin, int end) const {
    // In kickAndSumBodies' order (lanes of four with AVX2, then the last grains one by one): the same
    // bits as the all-grains step's sum for the same state, and four chains instead of one.
    using Ops = WideOps<WideDouble>;
    const double g = model.scene.domain.gravity;
    const WideDouble gravity = Ops::splat(g);
    WideDouble lanes = Ops::splat(0.0);
    int i = begin;
    for (; i + Ops::lanes <= end; i += Ops::lanes) lanes = lanes + (Ops::load(mass.data() + i) * gravity) * Ops::load(state.y.data() + i);
    double gravitational = Ops::sumLanes(lanes);
    for (; i < end; ++i) gravitational += mass[i] * g * state.y[i];
    return gravitational;
}

double World::Impl::adaptiveAreaMass(int chunk) const {
    // Area method (as kickAndSumBodies): a sleeping chunk's extent says when it cannot count.
    const auto& a = activity;
    const size_t c = static_cast<size_t>(chunk);
    if (state.plowDiskCount == 0) return 0.0;
    const int begin = chunk * kChunkSize, end = std::min(state.grainCount, begin + kChunkSize);
    const double tipX = state.plow.tipX, tipY = std::min(state.plow.tipY, state.plowedSurfaceHeight);
    const double toe = state.moundToeDistance, L = model.scene.domain.length;
    bool inWindow = !a.chunkAwake[c].empty();
    if (!inWindow && a.extentYMax[c] > tipY) {
        double ahead = a.extentXMin[c] - tipX;
        ahead -= L * std::floor(ahead * (1.0 / L));
        inWindow = ahead <= toe || ahead + (a.extentXMax[c] - a.extentXMin[c]) >= L;
    }
    if (!inWindow) return 0.0;
    double areaMass = 0;
    for (int i = begin; i < end; ++i) {
        if (!(state.y[i] > tipY)) continue;
        double ahead = state.x[i] - tipX;
        ahead -= L * std::floor(ahead * (1.0 / L));
        if (ahead <= toe) areaMass += mass[i];
    }
    return areaMass;
}

}  // namespace furrow
