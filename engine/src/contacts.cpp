// furrow — the contact law (MODEL.md, "Contact law") evaluated over the Verlet list.
//
// For a pair (i, j) with n the unit vector from j to i and t = (-n_y, n_x):
//   delta  = r_i + r_j - |x_i - x_j|,   d(delta)/dt = -(v_i - v_j) . n
//   F_n    = max(0, k_n delta + c_n d(delta)/dt),  k_n = 2 k r / R,  c_n = eta R / (2 r),  1/r = 1/r_i + 1/r_j
//   v_s    = (v_i - v_j) . t - (r_i w_i + r_j w_j)          (slip of the contact point, symmetric in i, j)
//   F_t    = -clamp(gamma_t v_s, mu F_n)                     (regularized Coulomb), or the spring model
//   force on i: F_n n + F_t t; torque on i: -r_i F_t; on j the opposite force and torque -r_j F_t.
// Powers: P_c = (F_n - k_n delta) d(delta)/dt (also right when F_n is clipped), P_f = -F_t v_s.
// The velocities are the half-step ones, v(n+1/2): the same the dissipation is booked with.
//
// Design note: the kernel runs over the flat pair list and only writes each pair's force (on the
// row's grain i) and F_t; gatherKick sums them per body in a fixed order. So the kernel has no
// scatter, vectorizes four pairs at a time (AVX2), and any thread count gives the same sums.
// The regularized law has an AVX2 path; the spring model (history per pair) and non-AVX builds use
// the scalar path, which performs the same IEEE operations in the same order.
#include <algorithm>
#include <cmath>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "world_impl.h"

namespace furrow {

namespace {

struct PairKernel {
    const double* x;
    const double* y;
    const double* vx;
    const double* vy;
    const double* w;
    const double* r;
    const double* invR;
    const std::int32_t* row;
    const std::int32_t* partner;
    double* pfx;
    double* pfy;
    double* pft;
    double* stretch;
    double* normalX;
    double* normalY;
    double* normalDamping;
    double* springPower;  ///< null unless recording with the spring model
    double length, invLength, fourK, quarterEta, mu, gammaT, ktRatio, dt;
    std::int32_t firstPlow;
};

struct PairSums {
    double elastic = 0, springEnergyChange = 0, injected = 0, maxOverlap = 0;
    std::int64_t contacts = 0;
};

template <bool Spring, bool Advance>
void scalarPairs(const PairKernel& kernel, std::int32_t begin, std::int32_t end, PairSums& sums) {
    const PairKernel k = kernel;  // a local copy: no store can alias its pointers
    const double* __restrict x = k.x;
    const double* __restrict y = k.y;
    const double* __restrict vx = k.vx;
    const double* __restrict vy = k.vy;
    const double* __restrict w = k.w;
    const double* __restrict r = k.r;
    const double* __restrict invR = k.invR;
    double* __restrict pfx = k.pfx;
    double* __restrict pfy = k.pfy;
    double* __restrict pft = k.pft;
    for (std::int32_t p = begin; p < end; ++p) {
        const std::int32_t i = k.row[p], j = k.partner[p];
        double dx = x[i] - x[j];
        dx -= k.length * std::nearbyint(dx * k.invLength);
        const double dy = y[i] - y[j];
        const double touch = r[i] + r[j];
        const double distance2 = dx * dx + dy * dy;
        if (distance2 >= touch * touch) {
            pfx[p] = pfy[p] = pft[p] = 0;
            k.normalDamping[p] = 0;
            if constexpr (Spring && Advance) {
                const double released = 0.5 * k.ktRatio * k.fourK / (invR[i] + invR[j]) * k.stretch[p] * k.stretch[p];
                sums.springEnergyChange -= released;
                if (k.springPower) k.springPower[p] = -released / k.dt;
                k.stretch[p] = 0;
            }
            continue;
        }
        const double distance = std::sqrt(distance2);
        const double invDistance = 1.0 / distance;
        const double nx = dx * invDistance, ny = dy * invDistance;
        const double delta = touch - distance;
        const double invReduced = invR[i] + invR[j];
        const double kn = k.fourK / invReduced;
        const double cn = k.quarterEta * invReduced;
        const double dvx = vx[i] - vx[j], dvy = vy[i] - vy[j];
        const double overlapRate = -(dvx * nx + dvy * ny);
        const double fn = std::max(0.0, kn * delta + cn * overlapRate);
        const double slip = (dvy * nx - dvx * ny) - (r[i] * w[i] + r[j] * w[j]);
        const double cap = k.mu * fn;
        double ft;
        if constexpr (Spring) {
            const double kt = k.ktRatio * kn;
            const double oldStretch = k.stretch[p];
            double stretch = Advance ? oldStretch + slip * k.dt : oldStretch;  // a dry run only measures
            ft = -kt * stretch - k.gammaT * slip;
            if (std::fabs(ft) > cap) {  // sliding: the spring is cut back to carry mu F_n
                ft = std::copysign(cap, ft);
                stretch = -ft / kt;
            }
            if constexpr (Advance) {
                k.stretch[p] = stretch;
                const double gained = 0.5 * kt * (stretch * stretch - oldStretch * oldStretch);
                sums.springEnergyChange += gained;
                if (k.springPower) k.springPower[p] = gained / k.dt;
            }
            sums.elastic += 0.5 * kt * stretch * stretch;
        } else {
            ft = std::min(std::max(-k.gammaT * slip, -cap), cap);
        }
        const double forceX = fn * nx - ft * ny;
        const double forceY = fn * ny + ft * nx;
        pfx[p] = forceX;
        pfy[p] = forceY;
        pft[p] = ft;
        k.normalX[p] = nx;
        k.normalY[p] = ny;
        k.normalDamping[p] = fn - kn * delta;
        sums.elastic += 0.5 * kn * delta * delta;
        ++sums.contacts;
        if (j >= k.firstPlow) {
            // Work the plow does on the grain: its force on the grain times the blade's velocity.
            sums.injected += forceX * vx[j] + forceY * vy[j];
            // The blade is only 2 r_j thick: the guard's "half a radius" becomes "the grain's
            // surface has reached the back face", delta = 2 r_j, i.e. delta / (4 r_j) = 0.5.
            sums.maxOverlap = std::max(sums.maxOverlap, delta / std::min(r[i], 4 * r[j]));
        } else {
            sums.maxOverlap = std::max(sums.maxOverlap, delta / std::min(r[i], r[j]));
        }
    }
}

#if defined(__AVX2__)
/// Four doubles base[idx[0..3]] (the masked form: GCC 12 warns about the plain one's undefined source).
inline __m256d gather(const double* base, __m128i idx) {
    return _mm256_mask_i32gather_pd(_mm256_setzero_pd(), base, idx, _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), 8);
}

// Four pairs per iteration; lanes that are not in contact carry zero force. Sums are kept per lane
// and reduced in lane order at the end of the chunk (deterministic, thread-count independent).
void vectorPairs(const PairKernel& kernel, std::int32_t begin, std::int32_t end, PairSums& sums) {
    const PairKernel k = kernel;  // a local copy: no store can alias its pointers
    const __m256d zero = _mm256_setzero_pd(), half = _mm256_set1_pd(0.5), one = _mm256_set1_pd(1.0);
    const __m256d length = _mm256_set1_pd(k.length), invLength = _mm256_set1_pd(k.invLength);
    const __m256d fourK = _mm256_set1_pd(k.fourK), quarterEta = _mm256_set1_pd(k.quarterEta);
    const __m256d mu = _mm256_set1_pd(k.mu), minusGamma = _mm256_set1_pd(-k.gammaT), quarter = _mm256_set1_pd(0.25);
    const __m256d signMask = _mm256_set1_pd(-0.0);
    const __m128i firstPlow = _mm_set1_epi32(k.firstPlow);
    __m256d elastic = zero, injected = zero, maxOverlap = zero;
    __m256d contacts = zero;
    std::int32_t p = begin;
    for (; p + 4 <= end; p += 4) {
        const __m128i i = _mm_loadu_si128(reinterpret_cast<const __m128i*>(k.row + p));
        const __m128i j = _mm_loadu_si128(reinterpret_cast<const __m128i*>(k.partner + p));
        __m256d dx = _mm256_sub_pd(gather(k.x, i), gather(k.x, j));
        dx = _mm256_sub_pd(dx, _mm256_mul_pd(length, _mm256_round_pd(_mm256_mul_pd(dx, invLength),
                                                                     _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)));
        const __m256d dy = _mm256_sub_pd(gather(k.y, i), gather(k.y, j));
        const __m256d ri = gather(k.r, i), rj = gather(k.r, j);
        const __m256d touch = _mm256_add_pd(ri, rj);
        const __m256d distance2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
        const __m256d inContact = _mm256_cmp_pd(distance2, _mm256_mul_pd(touch, touch), _CMP_LT_OQ);
        if (_mm256_movemask_pd(inContact) == 0) {
            _mm256_storeu_pd(k.pfx + p, zero);
            _mm256_storeu_pd(k.pfy + p, zero);
            _mm256_storeu_pd(k.pft + p, zero);
            _mm256_storeu_pd(k.normalDamping + p, zero);
            continue;
        }
        // Lanes out of contact get distance = touch (delta = 0) so nothing divides by zero.
        const __m256d distance = _mm256_blendv_pd(touch, _mm256_sqrt_pd(distance2), inContact);
        const __m256d invDistance = _mm256_div_pd(one, distance);
        const __m256d nx = _mm256_mul_pd(dx, invDistance), ny = _mm256_mul_pd(dy, invDistance);
        const __m256d delta = _mm256_sub_pd(touch, distance);
        const __m256d invRi = gather(k.invR, i), invRj = gather(k.invR, j);
        const __m256d invReduced = _mm256_add_pd(invRi, invRj);
        const __m256d kn = _mm256_div_pd(fourK, invReduced);
        const __m256d cn = _mm256_mul_pd(quarterEta, invReduced);
        const __m256d vxj = gather(k.vx, j), vyj = gather(k.vy, j);
        const __m256d dvx = _mm256_sub_pd(gather(k.vx, i), vxj);
        const __m256d dvy = _mm256_sub_pd(gather(k.vy, i), vyj);
        const __m256d overlapRate =
            _mm256_xor_pd(_mm256_add_pd(_mm256_mul_pd(dvx, nx), _mm256_mul_pd(dvy, ny)), signMask);
        const __m256d fn = _mm256_and_pd(
            inContact, _mm256_max_pd(zero, _mm256_add_pd(_mm256_mul_pd(kn, delta), _mm256_mul_pd(cn, overlapRate))));
        const __m256d spin = _mm256_add_pd(_mm256_mul_pd(ri, gather(k.w, i)),
                                           _mm256_mul_pd(rj, gather(k.w, j)));
        const __m256d slip = _mm256_sub_pd(_mm256_sub_pd(_mm256_mul_pd(dvy, nx), _mm256_mul_pd(dvx, ny)), spin);
        const __m256d cap = _mm256_mul_pd(mu, fn);
        const __m256d minusCap = _mm256_xor_pd(cap, signMask);
        const __m256d ft = _mm256_min_pd(_mm256_max_pd(_mm256_mul_pd(minusGamma, slip), minusCap), cap);
        const __m256d forceX = _mm256_sub_pd(_mm256_mul_pd(fn, nx), _mm256_mul_pd(ft, ny));
        const __m256d forceY = _mm256_add_pd(_mm256_mul_pd(fn, ny), _mm256_mul_pd(ft, nx));
        _mm256_storeu_pd(k.pfx + p, forceX);
        _mm256_storeu_pd(k.pfy + p, forceY);
        _mm256_storeu_pd(k.pft + p, ft);
        _mm256_storeu_pd(k.normalX + p, nx);
        _mm256_storeu_pd(k.normalY + p, ny);
        // Out-of-contact lanes: delta = 0, fn = 0, ft = 0, so every sum below gets exact zeros from them.
        _mm256_storeu_pd(k.normalDamping + p, _mm256_sub_pd(fn, _mm256_mul_pd(kn, delta)));
        elastic = _mm256_add_pd(elastic, _mm256_mul_pd(_mm256_mul_pd(half, kn), _mm256_mul_pd(delta, delta)));
        contacts = _mm256_add_pd(contacts, _mm256_and_pd(inContact, one));
        const __m256d plow = _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm_cmpgt_epi32(j, _mm_sub_epi32(firstPlow, _mm_set1_epi32(1)))));
        const __m256d power = _mm256_add_pd(_mm256_mul_pd(forceX, vxj), _mm256_mul_pd(forceY, vyj));
        injected = _mm256_add_pd(injected, _mm256_and_pd(_mm256_and_pd(plow, inContact), power));
        // delta / min(r_i, r_j or 4 r_j) = delta * max(1/r_i, 1/r_j or 1/(4 r_j)): no division.
        const __m256d invReference = _mm256_max_pd(invRi, _mm256_blendv_pd(invRj, _mm256_mul_pd(quarter, invRj), plow));
        maxOverlap = _mm256_max_pd(maxOverlap, _mm256_mul_pd(delta, invReference));
    }
    alignas(32) double lane[4];
    auto reduce = [&](__m256d v) {
        _mm256_store_pd(lane, v);
        return ((lane[0] + lane[1]) + lane[2]) + lane[3];
    };
    sums.elastic += reduce(elastic);
    sums.injected += reduce(injected);
    sums.contacts += static_cast<std::int64_t>(reduce(contacts));
    _mm256_store_pd(lane, maxOverlap);
    sums.maxOverlap = std::max({sums.maxOverlap, lane[0], lane[1], lane[2], lane[3]});
    scalarPairs<false, true>(k, p, end, sums);  // the last few pairs of the chunk
}
#endif

}  // namespace

void World::Impl::contactForces(bool advanceHistory) {
    const auto& scene = model.scene;
    const bool spring = scene.material.tangentialModel == TangentialModel::spring;
    const size_t pairs = list.partner.size();
    for (auto* v : {&list.pairNormalX, &list.pairNormalY, &list.pairNormalDamping}) v->resize(pairs);
    const bool recordSpring = spring && recordContacts && advanceHistory;
    if (recordSpring) list.pairSpringPower.assign(pairs, 0.0);
    PairKernel k{state.x.data(),
                 state.y.data(),
                 state.vx.data(),
                 state.vy.data(),
                 state.spin.data(),
                 state.radius.data(),
                 invRadius.data(),
                 list.row.data(),
                 list.partner.data(),
                 list.pairFx.data(),
                 list.pairFy.data(),
                 list.pairTangential.data(),
                 list.springStretch.data(),
                 list.pairNormalX.data(),
                 list.pairNormalY.data(),
                 list.pairNormalDamping.data(),
                 recordSpring ? list.pairSpringPower.data() : nullptr,
                 scene.domain.length,
                 1.0 / scene.domain.length,
                 4.0 * scene.material.stiffness,  // 2 k r / R with R = 1/2
                 0.25 * model.eta,                // eta R / (2 r) = (eta / 4) (1/r_i + 1/r_j)
                 scene.material.friction,
                 scene.material.tangentialDamping,
                 scene.material.tangentialStiffnessRatio,
                 model.timeStep,
                 state.firstPlowDisk()};
    const int n = state.grainCount;
    const double invDt = 1.0 / model.timeStep;
    pool.forChunks(chunkCount(), [&, spring, advanceHistory](int chunk) {
        const int firstGrain = chunk * kChunkSize, lastGrain = std::min(n, firstGrain + kChunkSize);
        const std::int32_t begin = list.start[firstGrain], end = list.start[lastGrain];
        PairSums sums;
        if (spring) {
            if (advanceHistory) scalarPairs<true, true>(k, begin, end, sums);
            else scalarPairs<true, false>(k, begin, end, sums);
        } else {
#if defined(__AVX2__)
            vectorPairs(k, begin, end, sums);
#else
            scalarPairs<false, true>(k, begin, end, sums);
#endif
        }
        ChunkSums& out = chunkSums[static_cast<size_t>(chunk)];
        out.elastic = sums.elastic;
        out.collisionalPower = 0;
        // The spring model stores tangential energy: what the springs gained is not dissipated.
        out.frictionalPower = -sums.springEnergyChange * invDt;  // bookDissipation adds -F_t v_s
        out.injectedPower = sums.injected;
        out.maxOverlapFraction = sums.maxOverlap;
        out.contacts = sums.contacts;
    });
}

void World::Impl::bookDissipation() {
    // P_c = sum (F_n - k_n delta) d(delta)/dt and P_f = -sum F_t v_s (minus, for the spring model, what
    // the springs stored), with the full-step velocities: the energy the forces of this step take out
    // of the grains over their two half kicks.
    const bool record = recordContacts;
    lastStepRecorded = record;
    if (record) {
        list.pairCollisionalPower.resize(list.partner.size());
        list.pairFrictionalPower.resize(list.partner.size());
    }
    const double* vx = state.vx.data();
    const double* vy = state.vy.data();
    const double* w = state.spin.data();
    const double* r = state.radius.data();
    const std::int32_t* row = list.row.data();
    const std::int32_t* partner = list.partner.data();
    const double* nxOf = list.pairNormalX.data();
    const double* nyOf = list.pairNormalY.data();
    const double* normalDamping = list.pairNormalDamping.data();
    const double* tangentialForce = list.pairTangential.data();
    double* pairPc = list.pairCollisionalPower.data();
    double* pairPf = list.pairFrictionalPower.data();
    const double* springPower = list.pairSpringPower.size() == list.partner.size() ? list.pairSpringPower.data() : nullptr;
    const bool wall = !wallNormalDamping.empty();
    const int n = state.grainCount;
    pool.forChunks(chunkCount(), [=, this](int chunk) {
        const int firstGrain = chunk * kChunkSize, lastGrain = std::min(n, firstGrain + kChunkSize);
        const std::int32_t begin = list.start[firstGrain], end = list.start[lastGrain];
        double collisional = 0, frictional = 0;
        std::int32_t p = begin;
#if defined(__AVX2__)
        if (!record) {
            const __m256d signMask = _mm256_set1_pd(-0.0);
            __m256d collisionalLanes = _mm256_setzero_pd(), frictionalLanes = collisionalLanes;
            for (; p + 4 <= end; p += 4) {
                const __m128i i = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + p));
                const __m128i j = _mm_loadu_si128(reinterpret_cast<const __m128i*>(partner + p));
                const __m256d nx = _mm256_loadu_pd(nxOf + p), ny = _mm256_loadu_pd(nyOf + p);
                const __m256d dvx = _mm256_sub_pd(gather(vx, i), gather(vx, j));
                const __m256d dvy = _mm256_sub_pd(gather(vy, i), gather(vy, j));
                const __m256d overlapRate =
                    _mm256_xor_pd(_mm256_add_pd(_mm256_mul_pd(dvx, nx), _mm256_mul_pd(dvy, ny)), signMask);
                const __m256d spin = _mm256_add_pd(_mm256_mul_pd(gather(r, i), gather(w, i)),
                                                   _mm256_mul_pd(gather(r, j), gather(w, j)));
                const __m256d slip = _mm256_sub_pd(_mm256_sub_pd(_mm256_mul_pd(dvy, nx), _mm256_mul_pd(dvx, ny)), spin);
                collisionalLanes =
                    _mm256_add_pd(collisionalLanes, _mm256_mul_pd(_mm256_loadu_pd(normalDamping + p), overlapRate));
                frictionalLanes =
                    _mm256_sub_pd(frictionalLanes, _mm256_mul_pd(_mm256_loadu_pd(tangentialForce + p), slip));
            }
            alignas(32) double lane[4];
            _mm256_store_pd(lane, collisionalLanes);
            collisional = ((lane[0] + lane[1]) + lane[2]) + lane[3];
            _mm256_store_pd(lane, frictionalLanes);
            frictional = ((lane[0] + lane[1]) + lane[2]) + lane[3];
        }
#endif
        for (; p < end; ++p) {
            const std::int32_t i = row[p], j = partner[p];
            const double dvx = vx[i] - vx[j], dvy = vy[i] - vy[j];
            const double overlapRate = -(dvx * nxOf[p] + dvy * nyOf[p]);
            const double slip = (dvy * nxOf[p] - dvx * nyOf[p]) - (r[i] * w[i] + r[j] * w[j]);
            const double collisionPower = normalDamping[p] * overlapRate;
            const double frictionPower = -tangentialForce[p] * slip;
            collisional += collisionPower;
            frictional += frictionPower;
            if (record) {
                pairPc[p] = collisionPower;
                pairPf[p] = springPower ? frictionPower - springPower[p] : frictionPower;
            }
        }
        if (wall) {
            // Flat wall: n = +y, t = -x, so d(delta)/dt = -v_y and v_s = -v_x - r w.
            for (int i = firstGrain; i < lastGrain; ++i) {
                if (wallNormalDamping[i] == 0.0 && wallTangentialDamping[i] == 0.0) {
                    // Lift-off with the spring model releases its energy: dissipated, with no force left.
                    if (record && !wallSpringPower.empty() && wallSpringPower[i] != 0.0) {
                        wallCollisionalPower[i] = 0.0;
                        wallFrictionalPower[i] = -wallSpringPower[i];
                    }
                    continue;
                }
                const double collisionPower = wallNormalDamping[i] * -vy[i];
                const double frictionPower = -wallTangentialDamping[i] * (-vx[i] - r[i] * w[i]);
                collisional += collisionPower;
                frictional += frictionPower;
                if (record) {
                    wallCollisionalPower[i] = collisionPower;
                    wallFrictionalPower[i] =
                        wallSpringPower.empty() ? frictionPower : frictionPower - wallSpringPower[i];
                }
            }
        }
        ChunkSums& out = chunkSums[static_cast<size_t>(chunk)];
        out.collisionalPower += collisional;
        out.frictionalPower += frictional;
    });
}

}  // namespace furrow
