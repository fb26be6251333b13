// furrow — cell grid, Verlet list with periodic images, and the periodic spatial sort.
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <utility>
#include <unordered_map>

#include "world_impl.h"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace furrow {

namespace {

struct Grid {
    int nx = 0, ny = 0;
    double cellWidth = 0, cellHeight = 0, yMin = 0;
};

/// The grid of cells of about cellSize over the bodies' heights [yMin, yMax] (0, 0 without bodies).
Grid makeGrid(double yMin, double yMax, double length, double cellSize) {
    Grid grid;
    grid.nx = std::max(3, static_cast<int>(std::floor(length / cellSize)));
    grid.cellWidth = length / grid.nx;
    grid.cellHeight = cellSize;
    grid.yMin = yMin - 1e-9;
    grid.ny = static_cast<int>(std::floor((yMax - grid.yMin) / cellSize)) + 1;
    return grid;
}

/// Gap along x between two extents [aLow, aHigh] and [bLow, bHigh] (each narrower than L) in the periodic
/// domain: the smallest over the images of b (unit: d).
double periodicGap(double aLow, double aHigh, double bLow, double bHigh, double length) {
    double gap = 1e300;
    for (const double shift : {-length, 0.0, length})
        gap = std::min(gap, std::max(0.0, std::max(aLow, bLow + shift) - std::min(aHigh, bHigh + shift)));
    return gap;
}

#if defined(__AVX2__)
/// Widens [low, high] to four lanes' minima and maxima (lane by lane, in lane order).
inline void foldLanes(__m256d lows, __m256d highs, double& low, double& high) {
    alignas(32) double lane[8];
    _mm256_store_pd(lane, lows);
    _mm256_store_pd(lane + 4, highs);
    low = std::min({low, lane[0], lane[1], lane[2], lane[3]});
    high = std::max({high, lane[4], lane[5], lane[6], lane[7]});
}
#endif

/// The x extent of bodies [first, last) at x (each taken to the image nearest anchor), widened to hold
/// [low, high] (unit: d).
void extendExtent(const double* x, int first, int last, double anchor, double length, double& low, double& high) {
    const double near = 0.25 * length;
    // Within a quarter of L of the anchor the nearest image is x itself (the rounded quotient is 0 and
    // x - L * (+-0) = x): no division.
    auto extend = [&](int b) {
        const double u = std::abs(x[b] - anchor) < near ? x[b] : x[b] - length * std::nearbyint((x[b] - anchor) / length);
        low = std::min(low, u);
        high = std::max(high, u);
    };
    int b = first;
#if defined(__AVX2__)
    // Four at a time while all four are near the anchor (min and max lane by lane, then over the lanes:
    // the same extent in any order); four with one far, one by one.
    const __m256d anchors = _mm256_set1_pd(anchor), nearBound = _mm256_set1_pd(near);
    const __m256d magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffLL));
    __m256d lows = _mm256_set1_pd(low), highs = _mm256_set1_pd(high);
    for (; b + 4 <= last; b += 4) {
        const __m256d u = _mm256_loadu_pd(x + b);
        const __m256d distance = _mm256_and_pd(_mm256_sub_pd(u, anchors), magnitude);
        if (_mm256_movemask_pd(_mm256_cmp_pd(distance, nearBound, _CMP_LT_OQ)) != 0xF) {
            for (int k = b; k < b + 4; ++k) extend(k);
            continue;
        }
        lows = _mm256_min_pd(u, lows);
        highs = _mm256_max_pd(u, highs);
    }
    foldLanes(lows, highs, low, high);
#endif
    for (; b < last; ++b) extend(b);
}

/// Whether a grain of [first, last) is not at its position of the last build (x != rx or y != ry).
bool anyMoved(const double* x, const double* y, const double* rx, const double* ry, int first, int last) {
    int i = first;
    bool any = false;
#if defined(__AVX2__)
    __m256d differs = _mm256_setzero_pd();
    for (; i + 4 <= last; i += 4) {  // != is true for NaN too: unordered or not equal
        differs = _mm256_or_pd(differs, _mm256_cmp_pd(_mm256_loadu_pd(x + i), _mm256_loadu_pd(rx + i), _CMP_NEQ_UQ));
        differs = _mm256_or_pd(differs, _mm256_cmp_pd(_mm256_loadu_pd(y + i), _mm256_loadu_pd(ry + i), _CMP_NEQ_UQ));
    }
    any = _mm256_movemask_pd(differs) != 0;
#endif
    for (; i < last; ++i) any |= (x[i] != rx[i]) | (y[i] != ry[i]);
    return any;
}

/// Wraps x of bodies [first, last) into [0, L) and widens [yLow, yHigh] to their y.
void wrapAndSpan(double* x, const double* y, int first, int last, double length, double& yLow, double& yHigh) {
    // Inside (0, L) less a margin the quotient's floor is 0 and x stays as it is: no division.
    const double insideHigh = length * (1 - 1e-9);
    auto wrap = [&](int i) {
        if (!(x[i] > 0 && x[i] < insideHigh)) x[i] -= length * std::floor(x[i] / length);
    };
    int i = first;
#if defined(__AVX2__)
    // Four at a time (a four with one outside wrapped one by one); the y range lane by lane, then over the
    // lanes: the same range in any order.
    const __m256d zero = _mm256_setzero_pd(), high = _mm256_set1_pd(insideHigh);
    __m256d lows = _mm256_set1_pd(yLow), highs = _mm256_set1_pd(yHigh);
    for (; i + 4 <= last; i += 4) {
        const __m256d u = _mm256_loadu_pd(x + i);
        const __m256d inside = _mm256_and_pd(_mm256_cmp_pd(u, zero, _CMP_GT_OQ), _mm256_cmp_pd(u, high, _CMP_LT_OQ));
        if (_mm256_movemask_pd(inside) != 0xF)
            for (int k = i; k < i + 4; ++k) wrap(k);
        const __m256d v = _mm256_loadu_pd(y + i);
        lows = _mm256_min_pd(v, lows);
        highs = _mm256_max_pd(v, highs);
    }
    foldLanes(lows, highs, yLow, yHigh);
#endif
    for (; i < last; ++i) {
        wrap(i);
        yLow = std::min(yLow, y[i]);
        yHigh = std::max(yHigh, y[i]);
    }
}

inline int cellOf(const Grid& grid, double x, double y) {
    int cx = static_cast<int>(x / grid.cellWidth);
    cx = std::clamp(cx, 0, grid.nx - 1);
    int cy = static_cast<int>((y - grid.yMin) / grid.cellHeight);
    cy = std::clamp(cy, 0, grid.ny - 1);
    return cy * grid.nx + cx;
}

/// A counting sort in shares (contiguous ranges of its entries, one per thread; the sorted order does not
/// depend on their number): counts[k * keys + key] holds share k's count of entries with each key. Writes
/// start[key] (keys + 1 values: where each key's entries begin, then their total) and turns each count into
/// where share k's first entry of that key goes, after the key's entries of the shares before it. In
/// parallel over one range of keys per share: each range's total (more than one share), then its starts.
void shareStarts(ThreadPool& pool, int shares, int keys, std::int32_t* counts, std::int32_t* start,
                 std::vector<std::int32_t>& rangeBase) {
    auto firstKey = [&](int t) { return static_cast<int>(static_cast<std::int64_t>(keys) * t / shares); };
    rangeBase.assign(static_cast<size_t>(shares) + 1, 0);
    if (shares == 1) {  // one pass
        std::int32_t next = 0;
        for (int key = 0; key < keys; ++key) {
            start[key] = next;
            const std::int32_t entries = counts[key];
            counts[key] = next;
            next += entries;
        }
        start[keys] = next;
        return;
    }
    pool.forChunks(shares, [&](int t) {
        std::int32_t total = 0;
        const int first = firstKey(t), last = firstKey(t + 1);
        for (int k = 0; k < shares; ++k) {
            const std::int32_t* count = counts + static_cast<size_t>(k) * static_cast<size_t>(keys);
            for (int key = first; key < last; ++key) total += count[key];
        }
        rangeBase[static_cast<size_t>(t) + 1] = total;
    });
    for (int t = 0; t < shares; ++t) rangeBase[static_cast<size_t>(t) + 1] += rangeBase[static_cast<size_t>(t)];
    pool.forChunks(shares, [&](int t) {
        std::int32_t next = rangeBase[static_cast<size_t>(t)];
        for (int key = firstKey(t), last = firstKey(t + 1); key < last; ++key) {
            start[key] = next;
            for (int k = 0; k < shares; ++k) {
                std::int32_t& count = counts[static_cast<size_t>(k) * static_cast<size_t>(keys) + static_cast<size_t>(key)];
                const std::int32_t entries = count;
                count = next;
                next += entries;
            }
        }
        if (t == shares - 1) start[keys] = next;
    });
}

/// Rows of at most this many entries are copied or filled as one block of this many (one wide store).
constexpr std::int32_t kRowBlock = 8;

/// What a row search reads: the grid of this build and the bodies' positions and radii.
struct CellSearch {
    Grid grid;
    const std::int32_t* cellStart;
    const std::int32_t* cellBody;
    const std::int32_t* bodyCell;
    const double* x;
    const double* y;
    const double* r;
    double length, skin;
};

/// Room for `count` more entries after the first `used` of a chunk's buffer of rows (its size is its
/// capacity: the entries past `used` are scratch, so no step fills them).
inline std::int32_t* roomFor(std::vector<std::int32_t>& buffer, size_t used, size_t count) {
    if (buffer.size() < used + count) buffer.resize(std::max(2 * buffer.size(), used + count));
    return buffer.data() + used;
}

/// Grain i's row: its partners j > i within r_i + r_j + skin, written to `partners` after its first
/// `used` entries, in the order of the 3 x 3 cells around its cell (rows -1, 0, 1; in each, columns -1,
/// 0, 1 with the periodic wrap), index order within a cell. Returns the row's length.
std::int32_t searchRow(const CellSearch& s, int i, std::vector<std::int32_t>& partners, size_t used) {
    const int nx = s.grid.nx;
    const int c = s.bodyCell[i];
    const int cy = c / nx, cx = c - cy * nx;
    const int left = cx == 0 ? nx - 1 : cx - 1, right = cx == nx - 1 ? 0 : cx + 1;
    // Per cell, the range of cellBody from its first body after i: a cell lists its bodies in index
    // order, so the rest (j <= i: not in i's row) are skipped, and a cell whose last body is not after
    // i is skipped whole (with the sort, about the cells of the column or row before i's).
    // A range that starts where the last one ends (consecutive cells whose bodies are all after i) extends
    // it: the same bodies in the same order, in fewer ranges.
    std::int32_t from[9], to[9];
    int ranges = 0;
    std::int32_t candidates = 0;
    const std::int32_t* cellBody = s.cellBody;
    auto add = [&](std::int32_t first, std::int32_t last) {
        if (first == last || cellBody[last - 1] <= i) return;
        while (cellBody[first] <= i) ++first;
        candidates += last - first;
        if (ranges > 0 && to[ranges - 1] == first) {
            to[ranges - 1] = last;
            return;
        }
        from[ranges] = first;
        to[ranges] = last;
        ++ranges;
    };
    const bool inside = cx > 0 && cx < nx - 1;
    for (int oy = -1; oy <= 1; ++oy) {
        const int rowOfCells = cy + oy;
        if (rowOfCells < 0 || rowOfCells >= s.grid.ny) continue;
        const int base = rowOfCells * nx;
        if (inside) {  // the three cells are consecutive cells: four starts
            const std::int32_t* start = s.cellStart + base + cx - 1;
            const std::int32_t s0 = start[0], s1 = start[1], s2 = start[2], s3 = start[3];
            add(s0, s1);
            add(s1, s2);
            add(s2, s3);
        } else {
            for (const int column : {left, cx, right}) add(s.cellStart[base + column], s.cellStart[base + column + 1]);
        }
    }
    std::int32_t* out = roomFor(partners, used, static_cast<size_t>(candidates));
    std::int32_t found = 0;
    const double xi = s.x[i], yi = s.y[i], ri = s.r[i];
    const double length = s.length, invLength = 1.0 / length, skin = s.skin;
    const double* x = s.x;
    const double* y = s.y;
    const double* r = s.r;
    auto test = [&](auto periodic) {
        for (int k = 0; k < ranges; ++k)
            for (std::int32_t q = from[k]; q < to[k]; ++q) {
                const std::int32_t j = cellBody[q];
                double dx = xi - x[j];
                if constexpr (decltype(periodic)::value) dx -= length * std::nearbyint(dx * invLength);
                const double dy = yi - y[j];
                const double reach = ri + r[j] + skin;
                out[found] = j;
                found += dx * dx + dy * dy < reach * reach;  // j > i: the ranges start after i
            }
    };
    // Away from the wrap the cells around i's are its neighbours in x (every x is in [0, L)): |dx| is a
    // few cell widths, its rounded quotient by L is +-0 and the minimum image is dx itself.
    if (inside) test(std::false_type{});
    else test(std::true_type{});
    return found;
}

/// Whether any of the 3 x 3 cells around `cell` (periodic in x) is marked in `touched`.
bool nearTouchedCell(const Grid& grid, int cell, const std::uint8_t* touched) {
    const int nx = grid.nx;
    const int cy = cell / nx, cx = cell - cy * nx;
    const int left = cx == 0 ? nx - 1 : cx - 1, right = cx == nx - 1 ? 0 : cx + 1;
    for (int rowOfCells = std::max(0, cy - 1); rowOfCells <= std::min(grid.ny - 1, cy + 1); ++rowOfCells) {
        const std::uint8_t* row = touched + static_cast<size_t>(rowOfCells) * nx;
        if (row[left] | row[cx] | row[right]) return true;
    }
    return false;
}

/// A build that keeps some chunks' rows (adaptive activity) moves their per-pair entries from the last
/// build's offsets (`from`, per grain) to this build's (`to`) in place. The kept segments keep their order
/// and do not overlap, before or after: those moving left are moved first, in ascending order, then those
/// moving right, in descending order, so none is overwritten before it has moved. The entries of the
/// chunks searched anew are the caller's to write (after this: their new ranges may hold kept entries
/// not yet moved).
template <class T>
void moveKeptRows(std::vector<T>& values, const std::vector<std::int32_t>& from, const std::vector<std::int32_t>& to,
                  const std::vector<std::uint8_t>& keep, int grains, size_t pairs) {
    const int chunks = static_cast<int>(keep.size());
    if (values.size() < pairs) values.resize(pairs);
    auto move = [&](int chunk, int direction) {
        const int begin = chunk * kChunkSize, end = std::min(grains, begin + kChunkSize);
        const std::int32_t source = from[begin], target = to[begin];
        if (!keep[static_cast<size_t>(chunk)] || (target - source) * direction <= 0) return;
        const size_t count = static_cast<size_t>(to[end] - target);
        std::memmove(values.data() + target, values.data() + source, count * sizeof(T));
    };
    for (int c = 0; c < chunks; ++c) move(c, -1);
    for (int c = chunks - 1; c >= 0; --c) move(c, +1);
    values.resize(pairs);
}

}  // namespace

void World::Impl::rebuildIfNeeded() {
    if (!list.valid) {
        rebuild();
        return;
    }
    double maxDisplacement2 = 0;
    for (const auto& sums : chunkSums.drift) maxDisplacement2 = std::max(maxDisplacement2, sums.maxDisplacement2);
    const double grainShift = std::sqrt(maxDisplacement2);
    const double plowDx = state.plow.tipX - list.referencePlowX, plowDy = state.plow.tipY - list.referencePlowY;
    const double plowShift = state.plowDiskCount > 0 ? std::sqrt(plowDx * plowDx + plowDy * plowDy) : 0.0;
    // A pair can close at most the sum of both bodies' displacements since the build.
    const double skin = model.scene.numerics.skin;
    if (2 * grainShift > skin || grainShift + plowShift > skin) rebuild();
}

void World::Impl::sortGrains() {
    // Reorder grains by cell (row-major), so neighbours sit close in memory.
    const double length = model.scene.domain.length;
    const int n = state.grainCount;
    double yMin = 0, yMax = 0;
    if (state.bodyCount() > 0) {
        const auto [low, high] = std::minmax_element(state.y.begin(), state.y.begin() + state.bodyCount());
        yMin = *low, yMax = *high;
    }
    const Grid grid = makeGrid(yMin, yMax, length, 2 * model.maxGrainRadius + model.scene.numerics.skin);
    std::vector<std::int32_t>& cell = list.bodyCell;
    cell.resize(static_cast<size_t>(n));
    // Adaptive activity sorts by column (x, then y): a chunk is then a narrow vertical strip, so the
    // few awake grains around the blade fill few chunks and the sleeping ones are skipped chunk by chunk.
    const bool byColumn = activity.enabled;
    pool.forChunks(chunkCount(), [&](int chunk) {
        for (int i = chunk * kChunkSize, end = std::min(n, i + kChunkSize); i < end; ++i) {
            const int c = cellOf(grid, state.x[i], state.y[i]);
            cell[i] = byColumn ? (c % grid.nx) * grid.ny + c / grid.nx : c;
        }
    });
    // The grains in the order of their keys, in index order within a key (a stable sort): a counting
    // sort in shares of the grains, one per thread.
    const int keys = grid.nx * grid.ny;
    std::vector<std::int32_t> order(static_cast<size_t>(n));
    {
        const int shares = std::max(1, std::min(pool.threads(), n));
        auto firstGrain = [&](int k) { return static_cast<int>(static_cast<std::int64_t>(n) * k / shares); };
        auto& counts = list.cellShareCount;
        counts.resize(static_cast<size_t>(shares) * static_cast<size_t>(keys));
        pool.forChunks(shares, [&](int k) {
            std::int32_t* count = counts.data() + static_cast<size_t>(k) * static_cast<size_t>(keys);
            std::fill(count, count + keys, 0);
            for (int i = firstGrain(k), last = firstGrain(k + 1); i < last; ++i) ++count[cell[i]];
        });
        list.cellStart.resize(static_cast<size_t>(keys) + 1);  // scratch here (the build remakes it)
        shareStarts(pool, shares, keys, counts.data(), list.cellStart.data(), list.shareBase);
        pool.forChunks(shares, [&](int k) {
            std::int32_t* fill = counts.data() + static_cast<size_t>(k) * static_cast<size_t>(keys);
            for (int i = firstGrain(k), last = firstGrain(k + 1); i < last; ++i) order[static_cast<size_t>(fill[cell[i]]++)] = i;
        });
    }

    // Every per-grain array in the new order, one array per task (the Gear history row by row: each row
    // is one derivative of every grain).
    std::vector<std::vector<double>*> doubles{&state.x,      &state.y,  &state.vx,     &state.vy,
                                              &state.spin,   &state.radius, &state.fx, &state.fy,
                                              &state.torque, &mass,     &invMass,      &invInertia};
    if (!state.wallSpringStretch.empty()) doubles.push_back(&state.wallSpringStretch);
    for (auto* v : {&wall.normalForce, &wall.tangentialForce, &wall.normalDamping, &wall.springPower,
                    &wall.collisionalPower, &wall.frictionalPower})
        if (v->size() == static_cast<size_t>(n)) doubles.push_back(v);
    std::vector<std::vector<std::int32_t>*> integers{&state.grainId};
    if (state.quietSteps.size() == static_cast<size_t>(n)) integers.push_back(&state.quietSteps);
    const int gearRows = state.gearHistory.size() == static_cast<size_t>(n) * kGearHistoryRows ? kGearHistoryRows : 0;
    auto permute = [&](auto* values) {
        using T = std::remove_pointer_t<decltype(values)>;
        std::vector<T> sorted(static_cast<size_t>(n));
        for (int i = 0; i < n; ++i) sorted[static_cast<size_t>(i)] = values[order[static_cast<size_t>(i)]];
        std::copy(sorted.begin(), sorted.end(), values);
    };
    const int arrays = static_cast<int>(doubles.size() + integers.size());
    pool.forChunks(arrays + gearRows, [&](int k) {
        if (k < static_cast<int>(doubles.size())) permute(doubles[static_cast<size_t>(k)]->data());
        else if (k < arrays) permute(integers[static_cast<size_t>(k) - doubles.size()]->data());
        else permute(state.gearHistory.data() + static_cast<size_t>(k - arrays) * static_cast<size_t>(n));
    });

    // Carry spring histories over to the new indices: remember them by id, re-applied after the build.
    if (model.scene.material.tangentialModel == TangentialModel::spring && list.hasPairs && pendingHistory.empty()) {
        std::vector<std::int32_t> newOfOld(static_cast<size_t>(n));
        for (int i = 0; i < n; ++i) newOfOld[order[i]] = i;
        auto idOf = [&](std::int32_t oldBody) {
            return oldBody < n ? state.grainId[newOfOld[oldBody]] : -1 - (oldBody - n);
        };
        for (std::int32_t i = 0; i < n; ++i)
            for (std::int32_t p = list.start[i]; p < list.start[i + 1]; ++p)
                if (list.springStretch[p] != 0.0)
                    pendingHistory.push_back({idOf(i), idOf(list.partner[p]), list.springStretch[p]});
    }
    list.valid = false;
    list.hasPairs = false;  // the rows refer to the old order now
}

void World::Impl::rebuild(bool allowSort) {
    const double length = model.scene.domain.length;
    const double skin = model.scene.numerics.skin;
    const bool spring = model.scene.material.tangentialModel == TangentialModel::spring;
    const int n = state.grainCount;
    const int bodies = state.bodyCount();
    const int sortInterval = model.scene.numerics.sortInterval;
    // The reference positions are the last build's only while the list is valid (else kickDrift may
    // have reset them): adaptive activity reuses rows only then.
    const bool referencesAreBuild = list.valid;

    const bool sorting = allowSort && sortInterval > 0 && list.builds % sortInterval == 0;
    // Adaptive activity: a chunk's rows can only change where something moved since the last build.
    // A partner comes from the 3 x 3 cells around a grain, so less than two cell widths away in x; if
    // no grain of the chunk moved and no moved grain or blade disk, then or now, comes that close to
    // its grains, its rows are the last build's (same cells: the grid is checked to be the same, below)
    // and so are their pair forces. Those chunks keep both; the others are searched anew and their pairs
    // all evaluated at the next contact stage (Activity::chunkFull). The same rows as a full build, bit
    // for bit. (A sort changes the grain order: no row is kept.)
    const int chunks = chunkCount();
    const bool mayReuse = activity.enabled && !spring && !sorting && referencesAreBuild && list.hasPairs &&
                          list.builtBodies == bodies && list.start.size() == static_cast<size_t>(n) + 1 &&
                          list.referenceX.size() == static_cast<size_t>(n) &&
                          pairForces.visit([](const auto& results) { return results.forceX.size(); }) == list.partner.size();
    auto& moved = list.chunkMoved;
    if (mayReuse) {
        moved.assign(static_cast<size_t>(chunks), 0);
        list.chunkLow.resize(static_cast<size_t>(chunks));
        list.chunkHigh.resize(static_cast<size_t>(chunks));
    }

    // One pass over the bodies by chunks: wrap x into [0, L) (pair displacements use the minimum image, so
    // wrapping never moves a pair), the chunk's range of y (for the grid), and for a build that may keep
    // rows whether a grain of the chunk moved since the last build and the x extent of its grains now and,
    // if one moved, then.
    const int bodyChunks = (bodies + kChunkSize - 1) / kChunkSize;
    list.chunkYLow.resize(static_cast<size_t>(bodyChunks));
    list.chunkYHigh.resize(static_cast<size_t>(bodyChunks));
    pool.forChunks(bodyChunks, [&](int chunk) {
        const int begin = chunk * kChunkSize, end = std::min(bodies, begin + kChunkSize);
        double* x = state.x.data();
        const double* y = state.y.data();
        double yLow = y[begin], yHigh = y[begin];
        wrapAndSpan(x, y, begin, end, length, yLow, yHigh);
        list.chunkYLow[static_cast<size_t>(chunk)] = yLow;
        list.chunkYHigh[static_cast<size_t>(chunk)] = yHigh;
        if (!mayReuse || chunk >= chunks) return;
        const int grainEnd = std::min(n, end);
        const bool any = anyMoved(x, y, list.referenceX.data(), list.referenceY.data(), begin, grainEnd);
        double low = 1e300, high = -1e300;
        const double anchor = list.referenceX[begin];
        extendExtent(x, begin, grainEnd, anchor, length, low, high);
        if (any) extendExtent(list.referenceX.data(), begin, grainEnd, anchor, length, low, high);
        moved[static_cast<size_t>(chunk)] = any;
        list.chunkLow[static_cast<size_t>(chunk)] = low;
        list.chunkHigh[static_cast<size_t>(chunk)] = high;
    });
    if (sorting) sortGrains();  // permutes the bodies' y: their range stays

    // Old rows, kept to carry spring histories when the grain order did not change.
    std::vector<std::int32_t> oldStart, oldPartner;
    std::vector<double> oldStretch;
    if (spring && list.hasPairs && pendingHistory.empty()) {
        oldStart.swap(list.start);
        oldPartner.swap(list.partner);
        oldStretch.swap(list.springStretch);
    }

    // Cell grid by counting sort: cellBody lists bodies cell by cell, in index order within a cell.
    // The last build's cells stay in previousBodyCell (the row reuse below marks where bodies moved).
    list.previousBodyCell.swap(list.bodyCell);
    double yMin = 0, yMax = 0;
    if (bodyChunks > 0) {
        yMin = *std::min_element(list.chunkYLow.begin(), list.chunkYLow.end());
        yMax = *std::max_element(list.chunkYHigh.begin(), list.chunkYHigh.end());
    }
    const Grid grid = makeGrid(yMin, yMax, length, 2 * model.maxGrainRadius + skin);
    const int cells = grid.nx * grid.ny;
    const bool sameGrid = grid.nx == list.gridNx && grid.cellWidth == list.gridCellWidth &&
                          grid.cellHeight == list.gridCellHeight && grid.yMin == list.gridYMin;
    list.gridNx = grid.nx;
    list.gridNy = grid.ny;
    list.gridCellWidth = grid.cellWidth;
    list.gridCellHeight = grid.cellHeight;
    list.gridYMin = grid.yMin;
    const bool reuse = mayReuse && sameGrid;
    // A build that keeps rows marks the cells a moved body (a grain or a blade disk) is in now or was in
    // at the last build (see the row search below). (The grid may have lost rows at the top since: a
    // cell above it marks the top row's cell below.)
    auto& touchedCells = list.cellTouched;
    if (reuse) touchedCells.assign(static_cast<size_t>(cells), 0);
    // In shares of the bodies, one per thread: each share finds its bodies' cells and counts them per
    // cell (and marks the touched cells), then (after the starts) places its bodies after those of the
    // shares before it.
    {
        const int shares = std::max(1, std::min(pool.threads(), bodies));
        auto firstBody = [&](int k) { return static_cast<int>(static_cast<std::int64_t>(bodies) * k / shares); };
        auto& counts = list.cellShareCount;  // share k's counts at [k * cells, (k + 1) * cells)
        counts.resize(static_cast<size_t>(shares) * static_cast<size_t>(cells));
        list.bodyCell.resize(static_cast<size_t>(bodies));
        pool.forChunks(shares, [&](int k) {
            std::int32_t* count = counts.data() + static_cast<size_t>(k) * static_cast<size_t>(cells);
            std::fill(count, count + cells, 0);
            std::int32_t* bodyCell = list.bodyCell.data();
            const int firstPlow = state.firstPlowDisk();
            const int first = firstBody(k), last = firstBody(k + 1);
            const double* x = state.x.data();
            const double* y = state.y.data();
            const Grid g = grid;
            for (int i = first; i < last; ++i) bodyCell[i] = cellOf(g, x[i], y[i]);
            for (int i = first; i < last; ++i) ++count[bodyCell[i]];
            if (!reuse) return;
            // Both shares may mark a cell: the same byte, stored atomically.
            auto touch = [&](int body) {
                const int before = list.previousBodyCell[body];
                std::atomic_ref<std::uint8_t>(touchedCells[static_cast<size_t>(bodyCell[body])]).store(1, std::memory_order_relaxed);
                std::atomic_ref<std::uint8_t>(
                    touchedCells[static_cast<size_t>(before < cells ? before : (grid.ny - 1) * grid.nx + before % grid.nx)])
                    .store(1, std::memory_order_relaxed);
            };
            for (int c = first / kChunkSize; c < chunks && c * kChunkSize < last; ++c) {
                if (!moved[static_cast<size_t>(c)]) continue;
                for (int i = std::max(first, c * kChunkSize), end = std::min({last, n, (c + 1) * kChunkSize}); i < end; ++i)
                    if (x[i] != list.referenceX[i] || y[i] != list.referenceY[i]) touch(i);
            }
            for (int b = std::max(first, firstPlow); b < last; ++b) touch(b);
        });
        list.cellStart.resize(static_cast<size_t>(cells) + 1);
        shareStarts(pool, shares, cells, counts.data(), list.cellStart.data(), list.shareBase);
        list.cellBody.resize(static_cast<size_t>(bodies));
        pool.forChunks(shares, [&](int k) {
            std::int32_t* fill = counts.data() + static_cast<size_t>(k) * static_cast<size_t>(cells);
            const std::int32_t* bodyCell = list.bodyCell.data();
            std::int32_t* cellBody = list.cellBody.data();
            const int first = firstBody(k), last = firstBody(k + 1);
            for (int i = first; i < last; ++i) cellBody[fill[bodyCell[i]]++] = i;
        });
    }

    auto& keep = list.keepRows;
    keep.assign(static_cast<size_t>(chunks), 0);
    if (reuse) {
        // What moved: the moved chunks' extents, the blade's now and at the build.
        std::vector<std::pair<double, double>> moving;
        for (int c = 0; c < chunks; ++c)
            if (moved[static_cast<size_t>(c)]) moving.emplace_back(list.chunkLow[static_cast<size_t>(c)], list.chunkHigh[static_cast<size_t>(c)]);
        if (state.plowDiskCount > 0) {
            const int first = state.firstPlowDisk();
            double low = 1e300, high = -1e300;
            extendExtent(state.x.data(), first, bodies, state.x[first], length, low, high);
            moving.emplace_back(low, high);
            moving.emplace_back(list.bladeLow, list.bladeHigh);
        }
        const double reach = 2 * grid.cellWidth + skin;
        for (int c = 0; c < chunks; ++c) {
            if (moved[static_cast<size_t>(c)]) continue;
            bool clear = true;
            for (const auto& [low, high] : moving)
                clear = clear && periodicGap(list.chunkLow[static_cast<size_t>(c)], list.chunkHigh[static_cast<size_t>(c)], low,
                                             high, length) > reach;
            keep[static_cast<size_t>(c)] = clear;
        }
        // A grain's count of sleeping neighbours changes only with its rows: the rows of its chunk and
        // of the chunks whose rows hold its pairs (reverseChunks, of this build and of the last).
        auto& recount = list.chunkRecount;
        recount.assign(static_cast<size_t>(chunks), 0);
        for (int c = 0; c < chunks; ++c) {
            bool changed = !keep[static_cast<size_t>(c)];
            for (std::int32_t other : list.reverseChunks[static_cast<size_t>(c)]) changed = changed || !keep[static_cast<size_t>(other)];
            recount[static_cast<size_t>(c)] = changed;
        }
        // In the chunks searched anew, a grain keeps its row too if it did not move and no moved body
        // (a grain or a blade disk, now or at the build) lies in the 3 x 3 cells around it (cellTouched,
        // marked above): its partners are in those cells, within them in index order, and none of them
        // changed.
        // The last build's rows stay in partner (and their pair entries in pairForces) until they are
        // moved to this build's offsets, below.
        list.previousStart.swap(list.start);
    }

    // Rows per chunk, in parallel; each chunk writes only its own buffer.
    list.chunkPartners.resize(static_cast<size_t>(chunks));
    list.partnerChunks.resize(static_cast<size_t>(chunks));
    list.farPartnerChunks.resize(static_cast<size_t>(chunks));
    list.rowCount.resize(static_cast<size_t>(n));
    const double* x = state.x.data();
    const double* y = state.y.data();
    const double* r = state.radius.data();
    const CellSearch search{grid, list.cellStart.data(), list.cellBody.data(), list.bodyCell.data(), x, y, r, length, skin};
    // A kept chunk only copies its rows: weigh the loop so the searched ones (bunched around the blade)
    // are shared between the threads.
    auto& weight = list.searchWeight;
    weight.resize(static_cast<size_t>(chunks));
    for (int c = 0; c < chunks; ++c) weight[static_cast<size_t>(c)] = keep[static_cast<size_t>(c)] ? 16 : kChunkSize;
    pool.forChunks(chunks, weight.data(), [&](int chunk) {
        auto& partners = list.chunkPartners[static_cast<size_t>(chunk)];
        size_t used = 0;  // entries of partners written (start's differences give them back below)
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        if (keep[static_cast<size_t>(chunk)]) {  // the last build's rows (copied below)
            const auto& built = list.previousStart;
            for (int i = begin; i < end; ++i) list.rowCount[i] = built[i + 1] - built[i];
            return;
        }
        bool allKept = reuse;
        for (int i = begin; i < end; ++i) {
            if (reuse && state.x[i] == list.referenceX[i] && state.y[i] == list.referenceY[i] &&
                !nearTouchedCell(grid, list.bodyCell[i], list.cellTouched.data())) {
                const auto& built = list.previousStart;
                const std::int32_t count = built[i + 1] - built[i];
                // A short row as one block of kRowBlock entries (the entries past it are scratch), without
                // a call or a loop of its length.
                const std::int32_t* from = list.partner.data() + built[i];
                if (count <= kRowBlock && static_cast<size_t>(built[i]) + kRowBlock <= list.partner.size()) {
                    std::int32_t* to = roomFor(partners, used, kRowBlock);
                    for (std::int32_t k = 0; k < kRowBlock; ++k) to[k] = from[k];
                } else {
                    std::copy(from, from + count, roomFor(partners, used, static_cast<size_t>(count)));
                }
                used += static_cast<size_t>(count);
                list.rowCount[i] = count;
                continue;
            }
            allKept = false;
            list.rowCount[i] = searchRow(search, i, partners, used);
            used += static_cast<size_t>(list.rowCount[i]);
        }
        // Every grain kept its row (none moved): the chunk keeps its pair forces too, as a kept chunk.
        if (allKept) keep[static_cast<size_t>(chunk)] = 1;
        // The other chunks its rows' grain partners are in, ascending (a kept chunk's are the last build's).
        // A partner j > i is in this chunk or after it: the 63 chunks after it are marked in a mask, without
        // a branch; the farther ones (across the periodic wrap) are listed. Non-grain partners do not count.
        auto& others = list.partnerChunks[static_cast<size_t>(chunk)];
        others.clear();
        std::uint64_t near = 0;
        auto& far = list.farPartnerChunks[static_cast<size_t>(chunk)];
        far.clear();
        for (size_t q = 0; q < used; ++q) {
            const std::int32_t j = partners[q];
            const std::uint32_t offset = static_cast<std::uint32_t>(j / kChunkSize - chunk) - 1u;  // 0: the next chunk
            const bool grain = j < n;
            near |= static_cast<std::uint64_t>(grain && offset < 63u) << (offset & 63u);
            if (grain && offset >= 63u && offset != ~0u) far.push_back(j / kChunkSize);
        }
        for (; near != 0; near &= near - 1) others.push_back(chunk + 1 + std::countr_zero(near));
        std::sort(far.begin(), far.end());
        far.erase(std::unique(far.begin(), far.end()), far.end());
        others.insert(others.end(), far.begin(), far.end());
    });
    // Per chunk, the chunks whose rows hold a pair with one of its grains, ascending: the chunks k
    // whose partnerChunks hold it, in the order of k.
    list.reverseChunks.resize(static_cast<size_t>(chunks));
    for (auto& touches : list.reverseChunks) touches.clear();
    for (int k = 0; k < chunks; ++k)
        for (const std::int32_t c : list.partnerChunks[static_cast<size_t>(k)]) list.reverseChunks[static_cast<size_t>(c)].push_back(k);

    // Concatenate rows; then the reverse index (pairs by partner, in pair order).
    list.start.resize(static_cast<size_t>(n) + 1);
    list.start[0] = 0;
    for (int i = 0; i < n; ++i) list.start[i + 1] = list.start[i] + list.rowCount[i];
    const std::int32_t pairs = list.start[n];
    if (reuse) {
        // The kept chunks' rows, their pairs' row indices and pair forces (the same pairs in the same
        // order) moved to this build's offsets in place, one array per task; then the searched chunks'
        // new rows, and zero pair forces until contactForces runs. The two index arrays lead the two halves
        // of the tasks (partner, 3 force arrays; row, 3 force arrays): as many bytes in each half.
        pool.forChunks(8, [&](int k) {
            if (k == 0) moveKeptRows(list.partner, list.previousStart, list.start, keep, n, static_cast<size_t>(pairs));
            if (k == 4) moveKeptRows(list.row, list.previousStart, list.start, keep, n, static_cast<size_t>(pairs));
            if (k % 4 == 0) return;
            pairForces.visit([&](auto& results) {
                auto& values = *results.vectors()[static_cast<size_t>(k < 4 ? k - 1 : k - 2)];
                using T = typename std::decay_t<decltype(values)>::value_type;
                moveKeptRows(values, list.previousStart, list.start, keep, n, static_cast<size_t>(pairs));
                for (int c = 0; c < chunks; ++c)
                    if (!keep[static_cast<size_t>(c)]) {
                        const int begin = c * kChunkSize, end = std::min(n, begin + kChunkSize);
                        std::fill(values.begin() + list.start[begin], values.begin() + list.start[end], T(0));
                    }
            });
        });
    } else {
        list.partner.resize(static_cast<size_t>(pairs));
        list.row.resize(static_cast<size_t>(pairs));
    }
    pool.forChunks(chunks, [&](int chunk) {
        if (keep[static_cast<size_t>(chunk)]) return;  // moved above
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        const std::int32_t* partners = list.chunkPartners[static_cast<size_t>(chunk)].data();
        std::copy(partners, partners + (list.start[end] - list.start[begin]), list.partner.data() + list.start[begin]);
        std::int32_t* __restrict row = list.row.data();
        const std::int32_t* __restrict start = list.start.data();
        // A row of at most kRowBlock pairs is written as a block of kRowBlock entries (one wide store; the
        // next rows overwrite the excess, in order), not by a loop of its length (its exit mispredicted
        // at every short row); the chunk's last rows, and longer ones, entry by entry.
        const std::int32_t chunkEnd = start[end];
        for (int i = begin; i < end; ++i) {
            const std::int32_t first = start[i], last = start[i + 1];
            if (last - first <= kRowBlock && first + kRowBlock <= chunkEnd) {
                for (std::int32_t k = 0; k < kRowBlock; ++k) row[first + k] = i;
            } else {
                for (std::int32_t p = first; p < last; ++p) row[p] = i;
            }
        }
    });
    // 1/r of every body; a build that keeps rows has the last build's bodies in the same order, whose
    // radii only a placement, a preparation or a restore changes (each makes the list invalid).
    if (!reuse || invRadius.size() != static_cast<size_t>(bodies)) {
        invRadius.resize(static_cast<size_t>(bodies));
        pool.forChunks(bodyChunks, [&](int chunk) {
            for (int b = chunk * kChunkSize, end = std::min(bodies, b + kChunkSize); b < end; ++b) invRadius[b] = 1.0 / state.radius[b];
        });
    }
    // A counting sort by partner, the rows cut in shares of about equal pairs, one per thread: each share
    // counts its pairs per partner, then fills its entries after those of the shares before it, so the
    // entries are in pair order whatever the number of shares.
    {
        const int shares = std::max(1, std::min(pool.threads(), n));
        auto& firstRow = list.reverseShareRow;
        firstRow.resize(static_cast<size_t>(shares) + 1);
        for (int k = 0; k <= shares; ++k)
            firstRow[static_cast<size_t>(k)] = static_cast<std::int32_t>(
                std::lower_bound(list.start.begin(), list.start.end() - 1,
                                 static_cast<std::int32_t>(static_cast<std::int64_t>(pairs) * k / shares)) -
                list.start.begin());
        firstRow[static_cast<size_t>(shares)] = n;
        auto& counts = list.reverseShareCount;  // share k's counts at [k * bodies, (k + 1) * bodies)
        counts.resize(static_cast<size_t>(shares) * static_cast<size_t>(bodies));
        pool.forChunks(shares, [&](int k) {
            std::int32_t* count = counts.data() + static_cast<size_t>(k) * static_cast<size_t>(bodies);
            std::fill(count, count + bodies, 0);
            const std::int32_t* partner = list.partner.data();
            for (std::int32_t p = list.start[firstRow[static_cast<size_t>(k)]]; p < list.start[firstRow[static_cast<size_t>(k) + 1]]; ++p)
                ++count[partner[p]];
        });
        // Partner b's entries start at reverseStart[b]; share k's, after the shares' before it.
        list.reverseStart.resize(static_cast<size_t>(bodies) + 1);
        shareStarts(pool, shares, bodies, counts.data(), list.reverseStart.data(), list.shareBase);
        list.reversePair.resize(static_cast<size_t>(pairs));
        list.reverseRow.resize(static_cast<size_t>(pairs));
        // One loop over the share's pairs, each pair's row from list.row (written above): no loop per row.
        pool.forChunks(shares, [&](int k) {
            std::int32_t* __restrict fill = counts.data() + static_cast<size_t>(k) * static_cast<size_t>(bodies);
            const std::int32_t* __restrict partner = list.partner.data();
            const std::int32_t* __restrict row = list.row.data();
            std::int32_t* __restrict reversePair = list.reversePair.data();
            std::int32_t* __restrict reverseRow = list.reverseRow.data();
            const std::int32_t end = list.start[firstRow[static_cast<size_t>(k) + 1]];
            for (std::int32_t p = list.start[firstRow[static_cast<size_t>(k)]]; p < end; ++p) {
                const std::int32_t q = fill[partner[p]]++;
                reversePair[q] = p;
                reverseRow[q] = row[p];
            }
        });
    }

    // The chunks whose rows hold a pair with a blade disk, ascending (marked per chunk, then listed).
    {
        auto& marked = list.plowChunkMarks;
        marked.assign(static_cast<size_t>(chunks), 0);
        for (std::int32_t q = list.reverseStart[state.firstPlowDisk()]; q < list.reverseStart[bodies]; ++q)
            marked[static_cast<size_t>(list.reverseRow[q] / kChunkSize)] = 1;
        list.plowChunks.clear();
        for (int c = 0; c < chunks; ++c)
            if (marked[static_cast<size_t>(c)]) list.plowChunks.push_back(c);
    }
    // The per-pair forces of the old rows mean nothing for the new ones: zero until contactForces runs
    // (kept rows keep theirs, moved above: the same pairs in the same order).
    if (!reuse) pairForces.zero(static_cast<size_t>(pairs));
    pairRecording = PairRecording{};
    lastStepRecorded = false;

    // Spring histories: from the previous rows (same order), or by id after a sort or a restore.
    if (spring) {
        list.springStretch.assign(static_cast<size_t>(pairs), 0.0);
        if (!pendingHistory.empty()) {
            auto key = [](std::int32_t a, std::int32_t b) {
                if (a > b) std::swap(a, b);
                return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
            };
            std::unordered_map<std::uint64_t, double> byId;
            for (const auto& h : pendingHistory) byId[key(h.idA, h.idB)] = h.springStretch;
            auto idOf = [&](std::int32_t body) { return body < n ? state.grainId[body] : -1 - (body - n); };
            for (int i = 0; i < n; ++i)
                for (std::int32_t p = list.start[i]; p < list.start[i + 1]; ++p) {
                    auto found = byId.find(key(idOf(i), idOf(list.partner[p])));
                    if (found != byId.end()) list.springStretch[p] = found->second;
                }
            pendingHistory.clear();
        } else if (!oldStart.empty()) {
            for (int i = 0; i < n; ++i)
                for (std::int32_t p = list.start[i]; p < list.start[i + 1]; ++p)
                    for (std::int32_t q = oldStart[i]; q < oldStart[i + 1]; ++q)
                        if (oldPartner[q] == list.partner[p]) {
                            list.springStretch[p] = oldStretch[q];
                            break;
                        }
        }
    }

    // The reference positions: a build that keeps rows copies only the chunks in which a grain moved
    // (in the others every grain is at its reference).
    list.referenceX.resize(static_cast<size_t>(n));
    list.referenceY.resize(static_cast<size_t>(n));
    pool.forChunks(chunks, [&](int chunk) {
        if (reuse && !moved[static_cast<size_t>(chunk)]) return;
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        std::copy(state.x.begin() + begin, state.x.begin() + end, list.referenceX.begin() + begin);
        std::copy(state.y.begin() + begin, state.y.begin() + end, list.referenceY.begin() + begin);
    });
    list.referencePlowX = state.plow.tipX;
    list.referencePlowY = state.plow.tipY;
    list.builtBodies = bodies;
    if (state.plowDiskCount > 0) {
        const int first = state.firstPlowDisk();
        list.bladeLow = 1e300, list.bladeHigh = -1e300;
        extendExtent(state.x.data(), first, bodies, state.x[first], length, list.bladeLow, list.bladeHigh);
    }
    for (auto& sums : chunkSums.drift) sums.maxDisplacement2 = 0;
    ++list.builds;
    ++list.revision;
    list.valid = true;
    list.hasPairs = true;
    if (reuse) {
        // The grain order did not change: the flags stay (grains fresh at this step are still evaluated
        // at rest); the chunks searched anew are evaluated in full and their caches remade; the others'
        // caches hold (same rows, flags and positions), but for the displacement from the new references.
        for (int c = 0; c < chunks; ++c) {
            if (keep[static_cast<size_t>(c)]) continue;
            activity.chunkChanged[static_cast<size_t>(c)] = 1;
            if (activity.chunkFull[static_cast<size_t>(c)]) continue;
            activity.chunkFull[static_cast<size_t>(c)] = 1;
            activity.fullChunks.push_back(c);
        }
        std::fill(activity.sleepingDisplacement2.begin(), activity.sleepingDisplacement2.end(), 0.0);
    } else if (activity.enabled) {
        // New rows (and maybe a new grain order): every pair is evaluated again at the next contact
        // stage and every chunk's caches are remade; the flags follow the (permuted) quiet counters.
        for (int i = 0; i < n; ++i) activity.bodyFlags[i] = state.quietSteps[i] == kAsleep ? 0 : Activity::kAwake;
        activity.freshGrains.clear();
        std::fill(activity.chunkChanged.begin(), activity.chunkChanged.end(), std::uint8_t{1});
        activity.fullPass = true;
    }
    if (reuse) {
        auto& recount = list.chunkRecount;
        list.recountChunks.clear();
        for (int c = 0; c < chunks; ++c) {
            bool changed = recount[static_cast<size_t>(c)] != 0;
            for (std::int32_t other : list.reverseChunks[static_cast<size_t>(c)]) changed = changed || !keep[static_cast<size_t>(other)];
            if (changed) list.recountChunks.push_back(c);
        }
        countSleepingNeighbors(&list.recountChunks);
        listBladeCandidates();
    } else if (activity.enabled) {
        countSleepingNeighbors();
        listBladeCandidates();
    }
}

}  // namespace furrow
