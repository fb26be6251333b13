// furrow — the integrators (velocity Verlet, symplectic Euler, Gear's predictor-corrector) for
// translation and rotation, the per-body force gather, the flat wall (the contact law of pair_law.h
// with 1/r_j = 0), and the body sums.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <type_traits>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "activity.h"
#include "pair_kernel.h"
#include "furrow/contact_law.h"
#include "pair_law.h"
#include "world_impl.h"

namespace furrow {

void World::Impl::resizeBodies(bool keepPairs) {
    const size_t n = static_cast<size_t>(state.bodyCount());
    for (auto* v :
         {&state.x, &state.y, &state.vx, &state.vy, &state.spin, &state.radius, &state.fx, &state.fy, &state.torque})
        v->resize(n, 0.0);
    state.grainId.resize(static_cast<size_t>(state.grainCount));
    state.plowDiskArc.resize(static_cast<size_t>(state.plowDiskCount));
    if (model.scene.material.tangentialModel == TangentialModel::spring &&
        model.scene.domain.floor == FloorKind::flatWall)
        state.wallSpringStretch.resize(static_cast<size_t>(state.grainCount), 0.0);
    else
        state.wallSpringStretch.clear();
    // A Gear history of another grain count restarts from the forces (gearPredict).
    if (state.gearHistory.size() != static_cast<size_t>(state.grainCount) * kGearHistoryRows) state.gearHistory.clear();
    deriveGrainConstants();
    chunkSums.resize(chunkCount());
    resetActivity();
    list.valid = false;
    // Bodies appended at the end (the plow) keep the rows of the others meaningful.
    if (!keepPairs) list.hasPairs = false;
}

void World::Impl::sumBodyEnergies() {
    if (activity.enabled) {
        refreshChangedChunks();
        for (int chunk = 0; chunk < chunkCount(); ++chunk) chunkSums.bodies[static_cast<size_t>(chunk)] = adaptiveBodySums(chunk, false);
        return;
    }
    const double g = model.scene.domain.gravity;
    for (int chunk = 0; chunk < chunkCount(); ++chunk) {
        BodySums sums;  // as kickAndSumBodies, without the kick; the area mass is left at 0
        const int begin = chunk * kChunkSize, end = std::min(state.grainCount, begin + kChunkSize);
        for (int i = begin; i < end; ++i) {
            const double m = mass[i], r = state.radius[i];
            sums.translationalKinetic += 0.5 * m * (state.vx[i] * state.vx[i] + state.vy[i] * state.vy[i]);
            sums.rotationalKinetic += 0.5 * (state.spin[i] * state.spin[i]) * 0.5 * (m * (r * r));
            sums.gravitational += m * g * state.y[i];
            sums.momentumX += m * state.vx[i];
        }
        chunkSums.bodies[static_cast<size_t>(chunk)] = sums;
    }
}

void World::Impl::deriveGrainConstants() {
    const size_t n = static_cast<size_t>(state.grainCount);
    mass.resize(n);
    invMass.resize(n);
    invInertia.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double r = state.radius[i];
        mass[i] = diskMass(model.density, r);  // grainDensity: mean mass m̄ over the scene's grains
        invMass[i] = 1.0 / mass[i];
        invInertia[i] = 1.0 / (kDiskInertiaFactor * mass[i] * r * r);  // disk: I = m r^2 / 2 (not the sphere's 2/5)
    }
}

double World::Impl::firstKickTime() const {
    // Velocity Verlet kicks half a step on each side of the drift; symplectic Euler kicks a whole step
    // before it (with the forces of x(n), v(n)) and none after.
    return model.scene.numerics.integrator == Integrator::symplecticEuler ? model.timeStep : 0.5 * model.timeStep;
}

double World::Impl::secondKickTime() const {
    return model.scene.numerics.integrator == Integrator::velocityVerlet ? 0.5 * model.timeStep : 0.0;
}

namespace {

/// What the first half kick and the drift read and write: the state's arrays, the grains' inverse
/// masses and the list's reference positions (for the displacement that triggers a rebuild).
struct DriftArrays {
    double* __restrict x;
    double* __restrict y;
    double* __restrict vx;
    double* __restrict vy;
    double* __restrict w;
    const double* __restrict fx;
    const double* __restrict fy;
    const double* __restrict tq;
    const double* __restrict im;
    const double* __restrict ii;
    const double* __restrict rx;
    const double* __restrict ry;
    double halfDt;  ///< the first kick's time (firstKickTime)
    double dt;
    /// kickDrift with the AVX-512 kernel: the grains' BodyRecords written as they drift (else null), from
    /// these and the radii.
    double* records = nullptr;
    const double* radius = nullptr;
    const double* invRadius = nullptr;
};

/// The first half kick and the drift of grain i, v(n+1/2) = v(n) + a(n) halfDt, x(n+1) = x(n) + v(n+1/2) dt;
/// returns its squared displacement from the reference position. The one scalar form: kickDriftRun's
/// tail after its AVX2 blocks (the same operations, lane by lane).
inline double kickDriftGrain(const DriftArrays& a, int i) {
    a.vx[i] += a.halfDt * a.fx[i] * a.im[i];
    a.vy[i] += a.halfDt * a.fy[i] * a.im[i];
    a.w[i] += a.halfDt * a.tq[i] * a.ii[i];
    a.x[i] += a.dt * a.vx[i];
    a.y[i] += a.dt * a.vy[i];
    const double dx = a.x[i] - a.rx[i], dy = a.y[i] - a.ry[i];
    return dx * dx + dy * dy;
}

DriftArrays driftArrays(State& state, const std::vector<double>& invMass, const std::vector<double>& invInertia,
                        const NeighborList& list, double halfDt, double dt) {
    return {state.x.data(),  state.y.data(),      state.vx.data(),    state.vy.data(),        state.spin.data(),
            state.fx.data(), state.fy.data(),     state.torque.data(), invMass.data(),        invInertia.data(),
            list.referenceX.data(), list.referenceY.data(), halfDt, dt};
}

}  // namespace

void World::Impl::ensureReferencePositions() {
    if (list.valid) return;  // no reference positions yet: measure displacements from here
    list.referenceX.assign(state.x.begin(), state.x.begin() + state.grainCount);
    list.referenceY.assign(state.y.begin(), state.y.begin() + state.grainCount);
}

namespace {

/// kickDriftGrain on grains [begin, end), four at a time with AVX2 (the same operations, lane by lane:
/// the same bits), the rest one by one; returns the largest squared displacement.
double kickDriftRun(const DriftArrays& a, int begin, int end) {
    double maxDisplacement2 = 0;
    int i = begin;
#if defined(__AVX2__)
    const __m256d h = _mm256_set1_pd(a.halfDt), step = _mm256_set1_pd(a.dt);
    __m256d farthest = _mm256_setzero_pd();
    for (; i + 4 <= end; i += 4) {
        const __m256d velocityX =
            _mm256_add_pd(_mm256_loadu_pd(a.vx + i),
                          _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(a.fx + i)), _mm256_loadu_pd(a.im + i)));
        const __m256d velocityY =
            _mm256_add_pd(_mm256_loadu_pd(a.vy + i),
                          _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(a.fy + i)), _mm256_loadu_pd(a.im + i)));
        const __m256d spin =
            _mm256_add_pd(_mm256_loadu_pd(a.w + i),
                          _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(a.tq + i)), _mm256_loadu_pd(a.ii + i)));
        const __m256d px = _mm256_add_pd(_mm256_loadu_pd(a.x + i), _mm256_mul_pd(step, velocityX));
        const __m256d py = _mm256_add_pd(_mm256_loadu_pd(a.y + i), _mm256_mul_pd(step, velocityY));
        _mm256_storeu_pd(a.vx + i, velocityX);
        _mm256_storeu_pd(a.vy + i, velocityY);
        _mm256_storeu_pd(a.w + i, spin);
        _mm256_storeu_pd(a.x + i, px);
        _mm256_storeu_pd(a.y + i, py);
        const __m256d dx = _mm256_sub_pd(px, _mm256_loadu_pd(a.rx + i));
        const __m256d dy = _mm256_sub_pd(py, _mm256_loadu_pd(a.ry + i));
        farthest = _mm256_max_pd(farthest, _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)));
        if (a.records) {  // the four grains' records: (x, y, v_x, v_y) and (spin, r, 1/r, 0) transposed
            const __m256d low[4] = {px, py, velocityX, velocityY};
            const __m256d high[4] = {spin, _mm256_loadu_pd(a.radius + i), _mm256_loadu_pd(a.invRadius + i),
                                     _mm256_setzero_pd()};
            double* r = a.records + kBodyRecordSize * static_cast<std::ptrdiff_t>(i);
            for (int half = 0; half < 2; ++half) {
                const __m256d* v = half == 0 ? low : high;
                const __m256d t0 = _mm256_unpacklo_pd(v[0], v[1]), t1 = _mm256_unpackhi_pd(v[0], v[1]);
                const __m256d t2 = _mm256_unpacklo_pd(v[2], v[3]), t3 = _mm256_unpackhi_pd(v[2], v[3]);
                _mm256_store_pd(r + 4 * half, _mm256_permute2f128_pd(t0, t2, 0x20));
                _mm256_store_pd(r + kBodyRecordSize + 4 * half, _mm256_permute2f128_pd(t1, t3, 0x20));
                _mm256_store_pd(r + 2 * kBodyRecordSize + 4 * half, _mm256_permute2f128_pd(t0, t2, 0x31));
                _mm256_store_pd(r + 3 * kBodyRecordSize + 4 * half, _mm256_permute2f128_pd(t1, t3, 0x31));
            }
        }
    }
    alignas(32) double lane[4];
    _mm256_store_pd(lane, farthest);
    maxDisplacement2 = std::max({lane[0], lane[1], lane[2], lane[3]});
#endif
    for (; i < end; ++i) {
        maxDisplacement2 = std::max(maxDisplacement2, kickDriftGrain(a, i));
        if (a.records) {
            double* r = a.records + kBodyRecordSize * static_cast<std::ptrdiff_t>(i);
            r[0] = a.x[i], r[1] = a.y[i], r[2] = a.vx[i], r[3] = a.vy[i];
            r[4] = a.w[i], r[5] = a.radius[i], r[6] = a.invRadius[i], r[7] = 0.0;
        }
    }
    return maxDisplacement2;
}

}  // namespace

void World::Impl::kickDrift() {
    ensureReferencePositions();
    DriftArrays a = driftArrays(state, invMass, invInertia, list, firstKickTime(), model.timeStep);
    const int n = state.grainCount;
    // The AVX-512 kernel's BodyRecords of the grains, written here from the values just drifted (the
    // kernel's fill then does only the other bodies, unless a list build comes between: BodyRecords).
    const size_t bodies = state.x.size();
    if (simd == SimdPath::avx512 && invRadius.size() == bodies) {
        bodyRecords.storage.resize(kBodyRecordSize * bodies + 8);  // as contactForces sizes it
        a.records = bodyRecords.records();
        a.radius = state.radius.data();
        a.invRadius = invRadius.data();
    }
    pool.forChunks(chunkCount(), [&a, n, this](int chunk) {
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        chunkSums.drift[static_cast<size_t>(chunk)].maxDisplacement2 = kickDriftRun(a, begin, end);
    });
    if (a.records) {
        bodyRecords.grainsStep = state.step;
        bodyRecords.grainsListRevision = list.revision;
    }
}

void World::Impl::kickDriftAdaptive() {
    // kickDrift over the awake grains only (kickDriftRun over each run of them); a chunk's
    // largest displacement includes its sleeping grains', cached (they do not move). The chunks the
    // sleep stage changed have their lists and caches remade first, in the same loop (refreshChunkCaches
    // reads no awake grain of another chunk, and this loop moves only awake grains).
    ensureReferencePositions();
    auto& act = activity;
    auto& chunks = act.driftChunks;
    chunks.clear();
    auto& weight = act.loopWeight;
    weight.clear();
    for (int c = 0; c < chunkCount(); ++c) {
        const size_t chunk = static_cast<size_t>(c);
        if (act.chunkChanged[chunk] || !act.chunkAwake[chunk].empty()) {
            chunks.push_back(c);
            weight.push_back(chunkWeight(c, act.chunkChanged[chunk] != 0));  // a changed chunk's caches are remade
        } else {
            chunkSums.drift[chunk].maxDisplacement2 = act.sleepingDisplacement2[chunk];
        }
    }
    const DriftArrays a = driftArrays(state, invMass, invInertia, list, firstKickTime(), model.timeStep);
    const bool counters = act.countersPending;
    act.countersPending = false;
    std::int32_t* quiet = state.quietSteps.data();
    const std::int32_t* next = act.nextQuietSteps.data();
    // The wake stage's first part rides along when the list has rows (and is not rebuilt before it).
    const bool wake = list.hasPairs;
    act.wakeCandidatesBuild = wake ? list.builds : -1;
    auto drift = [&](int k) {
        const size_t chunk = static_cast<size_t>(chunks[static_cast<size_t>(k)]);
        if (act.chunkChanged[chunk]) refreshChunkCaches(static_cast<int>(chunk));
        double maxDisplacement2 = act.sleepingDisplacement2[chunk];
        // Per run of consecutive awake grains (kickDriftRun: the same bits as one grain at a time), with
        // the sleep stage's counters of the grains still awake (those that fell asleep hold kAsleep).
        forEachRun(act.chunkRuns[chunk], [&](int begin, int end) {
            if (counters) std::copy(next + begin, next + end, quiet + begin);
            maxDisplacement2 = std::max(maxDisplacement2, kickDriftRun(a, begin, end));
        });
        chunkSums.drift[chunk].maxDisplacement2 = maxDisplacement2;
        if (wake) wakeCandidates(static_cast<int>(chunk));
    };
    // Cut where the last contact stage's loops were (sharesOf), else by the chunks' weights.
    if (const std::int32_t* shares = sharesOf(chunks)) pool.forChunksInShares(static_cast<int>(chunks.size()), shares, drift);
    else pool.forChunks(static_cast<int>(chunks.size()), weight.data(), drift);
}

namespace {

// Gear's corrector coefficients for a second-order equation with five values (x, x' dt, x'' dt^2/2,
// x(3) dt^3/6, x(4) dt^4/24): Allen & Tildesley, "Computer Simulation of Liquids", Table E.1
// (c0 = 19/120, c1 = 3/4, c2 = 1, c3 = 1/2, c4 = 1/12). Here with unscaled derivatives, so a change of
// dt between steps keeps the history meaningful. The spin is the same scheme with the angle dropped
// (nothing depends on it).
constexpr double kGearC0 = 19.0 / 120.0, kGearC1 = 3.0 / 4.0, kGearC3 = 1.0 / 2.0, kGearC4 = 1.0 / 12.0;

/// What gearPredict and gearCorrect read and write: the state's arrays and the history's rows.
struct GearArrays {
    double* x;
    double* y;
    double* vx;
    double* vy;
    double* w;
    double* ax;
    double* ay;
    double* jx;  ///< da_x/dt
    double* jy;
    double* sx;  ///< d2a_x/dt2
    double* sy;
    double* alpha;      ///< dw/dt
    double* alphaRate;  ///< d2w/dt2
    double* alphaCurl;  ///< d3w/dt3
    const double* fx;
    const double* fy;
    const double* tq;
    const double* im;
    const double* ii;
    double dt;
};

GearArrays gearArrays(State& state, const std::vector<double>& invMass, const std::vector<double>& invInertia,
                      double dt) {
    const size_t n = static_cast<size_t>(state.grainCount);
    double* h = state.gearHistory.data();
    return {state.x.data(),  state.y.data(),      state.vx.data(),     state.vy.data(),  state.spin.data(),
            h,               h + n,               h + 2 * n,           h + 3 * n,        h + 4 * n,
            h + 5 * n,       h + 6 * n,           h + 7 * n,           h + 8 * n,        state.fx.data(),
            state.fy.data(), state.torque.data(), invMass.data(),      invInertia.data(), dt};
}

/// The predictor (a Taylor step of every value) of grains [begin, end); returns the largest squared
/// displacement from the list's reference positions.
double gearPredictRun(const GearArrays& a, const double* rx, const double* ry, int begin, int end) {
    const double dt = a.dt;
    double farthest = 0;
    for (int i = begin; i < end; ++i) {
        a.x[i] += dt * (a.vx[i] + dt * (a.ax[i] / 2 + dt * (a.jx[i] / 6 + dt * a.sx[i] / 24)));
        a.y[i] += dt * (a.vy[i] + dt * (a.ay[i] / 2 + dt * (a.jy[i] / 6 + dt * a.sy[i] / 24)));
        a.vx[i] += dt * (a.ax[i] + dt * (a.jx[i] / 2 + dt * a.sx[i] / 6));
        a.vy[i] += dt * (a.ay[i] + dt * (a.jy[i] / 2 + dt * a.sy[i] / 6));
        a.ax[i] += dt * (a.jx[i] + dt * a.sx[i] / 2);
        a.ay[i] += dt * (a.jy[i] + dt * a.sy[i] / 2);
        a.jx[i] += dt * a.sx[i];
        a.jy[i] += dt * a.sy[i];
        a.w[i] += dt * (a.alpha[i] + dt * (a.alphaRate[i] / 2 + dt * a.alphaCurl[i] / 6));
        a.alpha[i] += dt * (a.alphaRate[i] + dt * a.alphaCurl[i] / 2);
        a.alphaRate[i] += dt * a.alphaCurl[i];
        const double dx = a.x[i] - rx[i], dy = a.y[i] - ry[i];
        farthest = std::max(farthest, dx * dx + dy * dy);
    }
    return farthest;
}

/// The corrector of grains [begin, end): the forces at the predicted state give the acceleration; its
/// difference from the predicted one corrects every value.
void gearCorrectRun(const GearArrays& a, int begin, int end) {
    const double dt = a.dt, position = kGearC0 * dt * dt / 2, velocity = kGearC1 * dt / 2;
    const double rate = 3 * kGearC3 / dt, curl = 12 * kGearC4 / (dt * dt);
    for (int i = begin; i < end; ++i) {
        const double dax = a.fx[i] * a.im[i] - a.ax[i], day = a.fy[i] * a.im[i] - a.ay[i];
        const double dalpha = a.tq[i] * a.ii[i] - a.alpha[i];
        a.x[i] += position * dax;
        a.y[i] += position * day;
        a.vx[i] += velocity * dax;
        a.vy[i] += velocity * day;
        a.ax[i] += dax;
        a.ay[i] += day;
        a.jx[i] += rate * dax;
        a.jy[i] += rate * day;
        a.sx[i] += curl * dax;
        a.sy[i] += curl * day;
        a.w[i] += velocity * dalpha;
        a.alpha[i] += dalpha;
        a.alphaRate[i] += rate * dalpha;
        a.alphaCurl[i] += curl * dalpha;
    }
}

}  // namespace

void World::Impl::gearPredict() {
    const int n = state.grainCount;
    const size_t grains = static_cast<size_t>(n);
    if (state.gearHistory.size() != grains * kGearHistoryRows) {
        // No history (a fresh start, a bed prepared by another integrator): a = F / m from the forces of
        // the current state, higher derivatives zero. Gear is then second order over its first steps.
        state.gearHistory.assign(grains * kGearHistoryRows, 0.0);
        for (size_t i = 0; i < grains; ++i) {
            state.gearHistory[i] = state.fx[i] * invMass[i];
            state.gearHistory[grains + i] = state.fy[i] * invMass[i];
            state.gearHistory[6 * grains + i] = state.torque[i] * invInertia[i];
        }
    }
    ensureReferencePositions();
    const GearArrays a = gearArrays(state, invMass, invInertia, model.timeStep);
    const double* rx = list.referenceX.data();
    const double* ry = list.referenceY.data();
    pool.forChunks(chunkCount(), [&, n](int chunk) {
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        chunkSums.drift[static_cast<size_t>(chunk)].maxDisplacement2 = gearPredictRun(a, rx, ry, begin, end);
    });
}

namespace {

/// What gatherPairForces reads and writes: the list's rows and reverse rows, the pair results (of the
/// law's precision T, widened as they are read), the grains' radius and mass, their forces, and the
/// dissipated powers' per-grain terms (GrainPowerTerms; only when booked).
template <class T>
struct GatherArrays {
    const std::int32_t* rowStart;
    const std::int32_t* reverseStart;
    const std::int32_t* reversePair;
    const T* forceX;
    const T* forceY;
    const T* tangentialForce;
    const T* normalX;
    const T* normalY;
    const T* normalDamping;
    const T* springPower;  ///< spring model only
    const double* r;
    const double* m;
    double g;
    double* fx;
    double* fy;
    double* tq;
    double* dampingForceX;  ///< GrainPowerTerms, when booked
    double* dampingForceY;
    double* slidingForceX;
    double* slidingForceY;
    double* pairTorque;
};

template <class T>
GatherArrays<T> gatherArrays(const NeighborList& list, const PairResults<T>& f, State& state,
                             const std::vector<double>& mass, double g, GrainPowerTerms* powers) {
    return {list.start.data(),
            list.reverseStart.data(),
            list.reversePair.data(),
            f.forceX.data(),
            f.forceY.data(),
            f.tangentialForce.data(),
            f.normalX.data(),
            f.normalY.data(),
            f.normalDamping.data(),
            f.springPower.empty() ? nullptr : f.springPower.data(),
            state.radius.data(),
            mass.data(),
            g,
            state.fx.data(),
            state.fy.data(),
            state.torque.data(),
            powers ? powers->dampingForceX.data() : nullptr,
            powers ? powers->dampingForceY.data() : nullptr,
            powers ? powers->slidingForceX.data() : nullptr,
            powers ? powers->slidingForceY.data() : nullptr,
            powers ? powers->pairTorque.data() : nullptr};
}

/// Per-grain sum of the pair forces in a fixed order: i's own row (force on i), then the pairs where
/// i is the partner (minus the stored force); torque -r_i F_t from both sides; then gravity.
/// Book: in the same pass over the same entries, the powers' per-grain terms (GrainPowerTerms): the
/// damping part (F_n - k_n delta) n and the sliding part F_t t, t = (-n_y, n_x), with the sign the
/// pair acts on i. Returns (Spring and Book) the spring power of the rows' pairs (each pair once).
// GCC vectorizes the gather's row loop into four-lane loads and an in-order sum of the lanes taken out
// one by one, slower than the plain loop for rows of 2.5 entries on average (same bits either way;
// bench/RESULTS.md, session 11: 2-4 % of the adaptive step, 3-5 % of the all-grains step on two threads).
#if defined(__GNUC__) && !defined(__clang__)
#define FURROW_NOT_VECTORIZED [[gnu::optimize("no-tree-vectorize")]]
#else
#define FURROW_NOT_VECTORIZED
#endif

template <bool Book, bool Spring, class T>
FURROW_NOT_VECTORIZED double gatherPairForces(const GatherArrays<T>& a, int begin, int end) {
    const std::int32_t* __restrict rowStart = a.rowStart;
    const std::int32_t* __restrict reverseStart = a.reverseStart;
    const std::int32_t* __restrict reversePair = a.reversePair;
    const T* __restrict pfx = a.forceX;
    const T* __restrict pfy = a.forceY;
    const T* __restrict pft = a.tangentialForce;
    [[maybe_unused]] const T* __restrict pnx = a.normalX;
    [[maybe_unused]] const T* __restrict pny = a.normalY;
    [[maybe_unused]] const T* __restrict pnd = a.normalDamping;
    double* __restrict fx = a.fx;
    double* __restrict fy = a.fy;
    double* __restrict tq = a.tq;
    double springPower = 0;
    for (int i = begin; i < end; ++i) {
        double sumX = 0, sumY = 0, tangentialSum = 0;
        [[maybe_unused]] double dampingX = 0, dampingY = 0, slidingX = 0, slidingY = 0;
        const std::int32_t rowEnd = rowStart[i + 1];
        for (std::int32_t p = rowStart[i]; p < rowEnd; ++p) {
            const double tangential = pft[p];
            sumX += static_cast<double>(pfx[p]);
            sumY += static_cast<double>(pfy[p]);
            tangentialSum += tangential;
            if constexpr (Book) {
                const double nx = pnx[p], ny = pny[p], damping = pnd[p];
                dampingX += damping * nx;
                dampingY += damping * ny;
                slidingX -= tangential * ny;
                slidingY += tangential * nx;
                if constexpr (Spring) springPower += static_cast<double>(a.springPower[p]);
            }
        }
        const std::int32_t reverseEnd = reverseStart[i + 1];
        for (std::int32_t q = reverseStart[i]; q < reverseEnd; ++q) {
            const std::int32_t p = reversePair[q];
            const double tangential = pft[p];
            sumX -= static_cast<double>(pfx[p]);
            sumY -= static_cast<double>(pfy[p]);
            tangentialSum += tangential;
            if constexpr (Book) {
                const double nx = pnx[p], ny = pny[p], damping = pnd[p];
                dampingX -= damping * nx;
                dampingY -= damping * ny;
                slidingX += tangential * ny;
                slidingY -= tangential * nx;
            }
        }
        fx[i] = sumX;
        fy[i] = sumY - a.m[i] * a.g;
        const double torque = -a.r[i] * tangentialSum;
        tq[i] = torque;
        if constexpr (Book) {
            a.dampingForceX[i] = dampingX;
            a.dampingForceY[i] = dampingY;
            a.slidingForceX[i] = slidingX;
            a.slidingForceY[i] = slidingY;
            a.pairTorque[i] = torque;
        }
    }
    return springPower;
}

}  // namespace

namespace {

/// What the flat wall's stage reads and writes, per grain.
struct WallArrays {
    const double* y;
    const double* vx;
    const double* vy;
    const double* w;
    const double* r;
    const double* invR;
    double* fx;
    double* fy;
    double* tq;
    double* normalForce;
    double* tangentialForce;
    double* normalDamping;
    double* springPower;  ///< spring model only
    double* stretch;      ///< spring model only
    const double* dampingVx;  ///< spring model: the velocities the tangential damper sees (DampingVelocities)
    const double* dampingW;
    double invDt;         ///< 1/dt when the springs advance, else 0
    bool advanceHistory;
    const std::uint8_t* activityFlags = nullptr;  ///< adaptive activity: the force goes to awake grains only
};

/// wallContacts on grains [i, end) in blocks of W's lanes: the law with n = +y, delta = r_i - y_i,
/// 1/r = 1/r_i (the wall's radius is infinite), v_j = 0. Adds the force to the grain's; returns the
/// first grain left.
template <class W, bool Spring>
int wallContactsRun(const WallArrays& a, const ContactLawConstants<W>& law, int i, int end, WallSums& sums) {
    using Ops = WideOps<W>;
    constexpr int lanes = Ops::lanes;
    const W zero = Ops::splat(0.0), one = Ops::splat(1.0), invDt = Ops::splat(a.invDt);
    W elastic = zero, maxOverlap = zero, contacts = zero;
    for (; i + lanes <= end; i += lanes) {
        const W yi = Ops::load(a.y + i), ri = Ops::load(a.r + i);
        ContactKinematics<W> c;
        c.inContact = yi < ri;
        c.stretch = Spring ? Ops::load(a.stretch + i) : zero;
        if (!anyLane(c.inContact) && (!Spring || !anyLane(absOf(c.stretch) > zero))) {
            for (double* out : {a.normalForce, a.tangentialForce, a.normalDamping}) Ops::store(out + i, zero);
            if constexpr (Spring) Ops::store(a.springPower + i, zero);
            continue;
        }
        c.normalX = zero;
        c.normalY = one;
        c.overlap = select(c.inContact, ri - yi, zero);
        const W invRi = Ops::load(a.invR + i);
        c.curvature = invRi;
        c.relativeVx = Ops::load(a.vx + i);
        c.relativeVy = Ops::load(a.vy + i);
        c.rollingSpeed = ri * Ops::load(a.w + i);
        // n = +y, v_j = 0: v_s = -v_x - r w.
        c.dampingSlip = Spring ? -Ops::load(a.dampingVx + i) - ri * Ops::load(a.dampingW + i) : zero;
        const ContactForce<W> f = contactLaw<Spring>(law, c);
        if (a.activityFlags) {  // a sleeping grain keeps its force (and is evaluated at rest: v = 0)
            const auto awake = awakeLanes<W>(a.activityFlags, i);
            const W fx = Ops::load(a.fx + i), fy = Ops::load(a.fy + i), tq = Ops::load(a.tq + i);
            Ops::store(a.fx + i, select(awake, fx + f.forceX, fx));
            Ops::store(a.fy + i, select(awake, fy + f.forceY, fy));
            Ops::store(a.tq + i, select(awake, tq - ri * f.tangentialForce, tq));
        } else {
            Ops::store(a.fx + i, Ops::load(a.fx + i) + f.forceX);
            Ops::store(a.fy + i, Ops::load(a.fy + i) + f.forceY);
            Ops::store(a.tq + i, Ops::load(a.tq + i) - ri * f.tangentialForce);
        }
        Ops::store(a.normalForce + i, f.normalForce);
        Ops::store(a.tangentialForce + i, f.tangentialForce);
        Ops::store(a.normalDamping + i, f.normalDamping);
        if constexpr (Spring) {
            Ops::store(a.springPower + i, f.springEnergyGain * invDt);
            if (a.advanceHistory) Ops::store(a.stretch + i, f.stretch);
        }
        elastic += f.elasticEnergy;
        maxOverlap = maxOf(maxOverlap, c.overlap * invRi);
        contacts += Ops::count(c.inContact);
    }
    sums.elastic += Ops::sumLanes(elastic);
    sums.maxOverlapFraction = maxOf(sums.maxOverlapFraction, Ops::maxLanes(maxOverlap));
    sums.contacts += Ops::sumLanes(contacts);
    return i;
}

template <bool Spring>
WallSums wallContactsChunk(const WallArrays& a, const ContactLawConstants<WideDouble>& wideLaw,
                           const ContactLawConstants<double>& law, int begin, int end) {
    WallSums sums;
    const int next = wallContactsRun<WideDouble, Spring>(a, wideLaw, begin, end, sums);
    if constexpr (!std::is_same_v<WideDouble, double>) wallContactsRun<double, Spring>(a, law, next, end, sums);
    return sums;
}

/// The wall stage's arrays for gatherKick and gatherKickAdaptive, with WallContacts sized for the grains
/// (cleared without a flat wall; the spring's outputs only with the spring model).
WallArrays wallContactArrays(State& state, const std::vector<double>& invRadius, WallContacts& wall, const Model& model,
                             const DampingVelocities& damping, bool spring, bool hasWall, bool kick) {
    const size_t grains = static_cast<size_t>(state.grainCount);
    if (hasWall) {
        if (spring) state.wallSpringStretch.resize(grains, 0.0);  // also after a switch to the spring model
        for (auto* v : {&wall.normalForce, &wall.tangentialForce, &wall.normalDamping}) v->resize(grains);
        if (spring) wall.springPower.resize(grains);
        else wall.springPower.clear();
    } else {
        wall = WallContacts{};
    }
    return {state.y.data(),
            state.vx.data(),
            state.vy.data(),
            state.spin.data(),
            state.radius.data(),
            invRadius.data(),
            state.fx.data(),
            state.fy.data(),
            state.torque.data(),
            wall.normalForce.data(),
            wall.tangentialForce.data(),
            wall.normalDamping.data(),
            spring && hasWall ? wall.springPower.data() : nullptr,
            spring && hasWall ? state.wallSpringStretch.data() : nullptr,
            damping.vx(state),
            damping.spin(state),
            kick ? 1.0 / model.timeStep : 0.0,
            kick};
}

/// What kickAndSumBodies reads and writes.
struct KickArrays {
    double* vx;
    double* vy;
    double* w;
    const double* fx;
    const double* fy;
    const double* tq;
    const double* x;
    const double* y;
    const double* r;
    const double* m;
    const double* im;
    const double* ii;
    double halfDt, g, tipX, tipY, toe, length;
    bool plow;
};

/// The second half kick v(n+1) = v(n+1/2) + a(n+1) dt/2 of grains [begin, end), fused with the sums of
/// the kicked state: energies, momentum, and the area method's plowed mass (paper Sec. III: grains
/// between the tip and the mound's toe above the level the mound slides on).
BodySums kickAndSumBodies(const KickArrays& a, int begin, int end) {
    double* __restrict vx = a.vx;
    double* __restrict vy = a.vy;
    double* __restrict w = a.w;
    const double* __restrict fx = a.fx;
    const double* __restrict fy = a.fy;
    const double* __restrict tq = a.tq;
    const double* __restrict x = a.x;
    const double* __restrict y = a.y;
    const double* __restrict r = a.r;
    const double* __restrict m = a.m;
    const double* __restrict im = a.im;
    const double* __restrict ii = a.ii;
    const double halfDt = a.halfDt, g = a.g, tipX = a.tipX, tipY = a.tipY, toe = a.toe, L = a.length;
    const bool plow = a.plow;
    double kinetic = 0, rotational = 0, gravitational = 0, momentumX = 0, areaMass = 0;
    int i = begin;
#if defined(__AVX2__)
    const __m256d h = _mm256_set1_pd(halfDt), half = _mm256_set1_pd(0.5), gravity = _mm256_set1_pd(g);
    const __m256d tip = _mm256_set1_pd(tipX), tipHeight = _mm256_set1_pd(tipY), toeDistance = _mm256_set1_pd(toe);
    const __m256d period = _mm256_set1_pd(L), invPeriod = _mm256_set1_pd(1.0 / L);
    const __m256d countArea = _mm256_castsi256_pd(_mm256_set1_epi64x(plow ? -1 : 0));
    __m256d kineticLanes = _mm256_setzero_pd(), rotationalLanes = kineticLanes, gravitationalLanes = kineticLanes;
    __m256d momentumLanes = kineticLanes, areaLanes = kineticLanes;
    for (; i + 4 <= end; i += 4) {
        const __m256d mi = _mm256_loadu_pd(m + i), invM = _mm256_loadu_pd(im + i);
        const __m256d velocityX =
            _mm256_add_pd(_mm256_loadu_pd(vx + i), _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(fx + i)), invM));
        const __m256d velocityY =
            _mm256_add_pd(_mm256_loadu_pd(vy + i), _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(fy + i)), invM));
        const __m256d spin =
            _mm256_add_pd(_mm256_loadu_pd(w + i),
                          _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(tq + i)), _mm256_loadu_pd(ii + i)));
        _mm256_storeu_pd(vx + i, velocityX);
        _mm256_storeu_pd(vy + i, velocityY);
        _mm256_storeu_pd(w + i, spin);
        const __m256d ri = _mm256_loadu_pd(r + i), yi = _mm256_loadu_pd(y + i);
        kineticLanes = _mm256_add_pd(
            kineticLanes,
            _mm256_mul_pd(_mm256_mul_pd(half, mi),
                          _mm256_add_pd(_mm256_mul_pd(velocityX, velocityX), _mm256_mul_pd(velocityY, velocityY))));
        // I = m r^2 / 2
        rotationalLanes = _mm256_add_pd(
            rotationalLanes, _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(half, _mm256_mul_pd(spin, spin)), half),
                                           _mm256_mul_pd(mi, _mm256_mul_pd(ri, ri))));
        gravitationalLanes = _mm256_add_pd(gravitationalLanes, _mm256_mul_pd(_mm256_mul_pd(mi, gravity), yi));
        momentumLanes = _mm256_add_pd(momentumLanes, _mm256_mul_pd(mi, velocityX));
        __m256d ahead = _mm256_sub_pd(_mm256_loadu_pd(x + i), tip);
        ahead = _mm256_sub_pd(ahead, _mm256_mul_pd(period, _mm256_floor_pd(_mm256_mul_pd(ahead, invPeriod))));
        const __m256d inMound = _mm256_and_pd(
            _mm256_and_pd(_mm256_cmp_pd(yi, tipHeight, _CMP_GT_OQ), _mm256_cmp_pd(ahead, toeDistance, _CMP_LE_OQ)),
            countArea);
        areaLanes = _mm256_add_pd(areaLanes, _mm256_and_pd(inMound, mi));
    }
    kinetic = WideOps<Double4>::sumLanes(kineticLanes);
    rotational = WideOps<Double4>::sumLanes(rotationalLanes);
    gravitational = WideOps<Double4>::sumLanes(gravitationalLanes);
    momentumX = WideOps<Double4>::sumLanes(momentumLanes);
    areaMass = WideOps<Double4>::sumLanes(areaLanes);
#endif
    for (; i < end; ++i) {
        vx[i] += halfDt * fx[i] * im[i];
        vy[i] += halfDt * fy[i] * im[i];
        w[i] += halfDt * tq[i] * ii[i];
        kinetic += 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i]);
        rotational += 0.5 * (w[i] * w[i]) * 0.5 * (m[i] * (r[i] * r[i]));
        gravitational += m[i] * g * y[i];
        momentumX += m[i] * vx[i];
        if (plow && y[i] > tipY) {
            double ahead = x[i] - tipX;
            ahead -= L * std::floor(ahead * (1.0 / L));  // in [0, L)
            if (ahead <= toe) areaMass += m[i];
        }
    }
    BodySums sums;
    sums.translationalKinetic = kinetic;
    sums.rotationalKinetic = rotational;
    sums.gravitational = gravitational;
    sums.momentumX = momentumX;
    sums.areaMass = areaMass;
    return sums;
}

}  // namespace

void World::Impl::contactForcesAndGatherKick(bool kick) {
    if (pool.threads() == 1 || activity.enabled) {
        gatherKick(kick, true);
        return;
    }
    contactForces();
    gatherKick(kick);
}

void World::Impl::gatherKick(bool kick, bool withContactForces) {
    if (activity.enabled) {
        gatherKickAdaptive(kick, withContactForces);
        return;
    }
    const auto& scene = model.scene;
    const bool spring = scene.material.tangentialModel == TangentialModel::spring;
    const bool hasWall = scene.domain.floor == FloorKind::flatWall;
    const int n = state.grainCount;
    const WallArrays wallArrays = wallContactArrays(state, invRadius, wall, model, damping, spring, hasWall, kick);
    // The wall's springs advance with the kick (a forces-only evaluation leaves them as they are).
    const auto wideLaw = contactLawConstants<WideDouble>(scene.material, model.eta, model.timeStep, kick);
    const auto law = contactLawConstants<double>(scene.material, model.eta, model.timeStep, kick);
    // Area method: the mound slides on the plowed surface behind the tip, or the tip itself if lower.
    const KickArrays kickArrays{state.vx.data(),
                                state.vy.data(),
                                state.spin.data(),
                                state.fx.data(),
                                state.fy.data(),
                                state.torque.data(),
                                state.x.data(),
                                state.y.data(),
                                state.radius.data(),
                                mass.data(),
                                invMass.data(),
                                invInertia.data(),
                                kick ? secondKickTime() : 0.0,
                                scene.domain.gravity,
                                state.plow.tipX,
                                std::min(state.plow.tipY, state.plowedSurfaceHeight),
                                state.moundToeDistance,
                                scene.domain.length,
                                state.plowDiskCount > 0};
    const double g = scene.domain.gravity;
    prepareGrainPowers();
    const bool gearCorrector = kick && scene.numerics.integrator == Integrator::gear;
    const GearArrays gear = gearCorrector ? gearArrays(state, invMass, invInertia, model.timeStep) : GearArrays{};
    auto chunkStages = [&, hasWall, spring, gearCorrector](int chunk) {
        // Whether this evaluation's kernel wrote the gather's lines (contactForces decides before its
        // kernels run, so with withContactForces this is read after the decision).
        const bool lines = gatherRecords.written;
        pairForces.visit([&](const auto& results) {
            // (per chunk: with withContactForces, the kernel sizes the results after this function starts)
            const auto gather = gatherArrays(list, results, state, mass, g, &grainPowers);
            const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
            // 5a. gatherPairForces, with the powers' per-grain terms (from the kernel's lines if it wrote
            // them: the same sums)
            double springPower = 0;
#if defined(FURROW_AVX512_KERNEL)
            if (lines) {
                const GatherLineArrays lineArrays{gather.rowStart,     gather.reverseStart,  gather.reversePair,
                                                  static_cast<std::int32_t>(list.reversePair.size()),
                                                  gatherRecords.lines(), gatherRecords.mask, gather.r,
                                                  gather.m,             gather.g,            gather.fx,
                                                  gather.fy,            gather.tq,           gather.dampingForceX,
                                                  gather.dampingForceY, gather.slidingForceX, gather.slidingForceY,
                                                  gather.pairTorque};
                gatherLinesAvx512(lineArrays, begin, end);
            }
#endif
            if (!lines)
                springPower = spring ? gatherPairForces<true, true>(gather, begin, end)
                                     : gatherPairForces<true, false>(gather, begin, end);
            // 5b. wallContacts
            WallSums wallSums;
            if (hasWall)
                wallSums = spring ? wallContactsChunk<true>(wallArrays, wideLaw, law, begin, end)
                                  : wallContactsChunk<false>(wallArrays, wideLaw, law, begin, end);
            chunkSums.wall[static_cast<size_t>(chunk)] = wallSums;
            // 5c'. Gear: the corrector, with the forces of the predicted state (no kick follows)
            if (gearCorrector) gearCorrectRun(gear, begin, end);
            // 5c. kickAndSumBodies
            chunkSums.bodies[static_cast<size_t>(chunk)] = kickAndSumBodies(kickArrays, begin, end);
            // 5d. bookGrainPowers: the grains' velocities are v(n+1) now (or Gear's corrected ones)
            chunkSums.dissipation[static_cast<size_t>(chunk)] = bookGrainPowers(begin, end, springPower);
        });
    };
    if (withContactForces) contactForces(true, ChunkTask::of(chunkStages));
    else pool.forChunks(chunkCount(), chunkStages);
    grainPowersBooked = true;
}

void World::Impl::gatherKickAdaptive(bool kick, bool withContactForces) {
    // gatherKick for the awake grains of the touched chunks: their pair forces and the wall's, then the
    // second half kick. The wall is evaluated for every grain of a touched chunk (a sleeping grain at
    // rest: its entries hold its static contact), its force added to the awake ones.
    const auto& scene = model.scene;
    const bool hasWall = scene.domain.floor == FloorKind::flatWall;
    const int n = state.grainCount;
    WallArrays wallArrays = wallContactArrays(state, invRadius, wall, model, damping, false, hasWall, kick);
    wallArrays.activityFlags = activity.bodyFlags.data();
    const auto wideLaw = contactLawConstants<WideDouble>(scene.material, model.eta, model.timeStep, kick);
    const auto law = contactLawConstants<double>(scene.material, model.eta, model.timeStep, kick);
    const double g = scene.domain.gravity;
    prepareGrainPowers();
    // The pool runs over the touched chunks (every chunk with an awake grain is one); the others only
    // add their cached sums, on the calling thread (a parallel loop's claims would cost more). One more
    // task after the chunks forms the boundary bodies' terms for bookDissipation (weighTouched weighs it).
    const auto& touched = activity.touchedChunks;
    listBoundaryBodies();
    const bool bookBoundary = !bladeIsFree();  // a free blade's disks get v(n+1) from kickBlade, after this
    auto boundaryTask = [&] {
        boundaryForceTerms();
        if (bookBoundary) chunkSums.dissipation[static_cast<size_t>(chunkCount())] = boundaryPowers();
    };
    auto chunkStages = [&, hasWall, g](int chunk) {
        const size_t c = static_cast<size_t>(chunk);
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        pairForces.visit([&](const auto& results) {
            // Per run of consecutive awake grains (each grain's sum is its own), with the powers'
            // per-grain terms (GrainPowerTerms) from the same entries.
            const auto gather = gatherArrays(list, results, state, mass, g, &grainPowers);
            forEachRun(activity.chunkRuns[c], [&](int first, int last) { gatherPairForces<true, false>(gather, first, last); });
        });
        chunkSums.wall[c] = hasWall ? wallContactsChunk<false>(wallArrays, wideLaw, law, begin, end) : WallSums{};
        // The kick, with the awake grains' P_c, P_f booked with their v(n+1) (a sleeping grain has v = w = 0:
        // no term); the boundary bodies' side is left to bookDissipation.
        chunkSums.bodies[c] = adaptiveBodySums(chunk, kick, &chunkSums.dissipation[c]);
    };
    // withContactForces: the kernels' loop runs chunkStages(chunk) after the kernels each reads, in chunk
    // order on one thread (as contactForcesAndGatherKick's), and the boundary task after every kernel.
    auto afterKernels = [&](int chunk) {
        if (chunk == chunkCount()) boundaryTask();
        else chunkStages(chunk);
    };
    if (withContactForces) {
        contactForces(true, ChunkTask::of(afterKernels));
    } else {
        pool.forChunksInShares(static_cast<int>(touched.size()) + 1, sharesOf(touched), [&](int k) {
            if (k == static_cast<int>(touched.size())) boundaryTask();
            else chunkStages(touched[static_cast<size_t>(k)]);
        });
    }
    for (int chunk = 0; chunk < chunkCount(); ++chunk)
        if (!activity.chunkTouched[static_cast<size_t>(chunk)]) {
            chunkSums.bodies[static_cast<size_t>(chunk)] = adaptiveBodySums(chunk, kick);
            chunkSums.dissipation[static_cast<size_t>(chunk)] = {};  // all asleep: at rest
        }
    grainPowersBooked = true;
    boundaryTermsFormed = true;
    boundaryPowersBooked = bookBoundary;
}

void World::Impl::predictDampingVelocities() {
    // v(n+1) ~ v(n+1/2) + dt/2 F(n)/m: the state's forces are still those of step n here (the first
    // half kick used them; gatherKick overwrites them after the contact stage).
    const size_t bodies = static_cast<size_t>(state.bodyCount());
    damping.velocityX.resize(bodies);
    damping.velocityY.resize(bodies);
    damping.spinRate.resize(bodies);
    const double halfDt = 0.5 * model.timeStep;
    const int n = state.grainCount;
    pool.forChunks(chunkCount(), [&, n, halfDt](int chunk) {
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        for (int i = begin; i < end; ++i) {
            damping.velocityX[i] = state.vx[i] + halfDt * state.fx[i] * invMass[i];
            damping.velocityY[i] = state.vy[i] + halfDt * state.fy[i] * invMass[i];
            damping.spinRate[i] = state.spin[i] + halfDt * state.torque[i] * invInertia[i];
        }
    });
    for (size_t i = static_cast<size_t>(n); i < bodies; ++i) {  // floor and plow: imposed
        damping.velocityX[i] = state.vx[i];
        damping.velocityY[i] = state.vy[i];
        damping.spinRate[i] = state.spin[i];
    }
    damping.predicted = true;
}

void World::Impl::computeForces() {
    // Forces at the current positions and velocities, for the first half kick of the next step.
    updatePlowDisks();
    if (!list.valid) rebuild();
    contactForces();
    gatherKick(false);
    bookDissipation();
    measure(false);
}

}  // namespace furrow
