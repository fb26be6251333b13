// furrow — velocity Verlet for translation and rotation, the per-body force gather, the flat wall.
#include <algorithm>
#include <cmath>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "furrow/contact_law.h"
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
    deriveGrainConstants();
    chunkSums.assign(static_cast<size_t>(chunkCount()), ChunkSums{});
    list.valid = false;
    // Bodies appended at the end (the plow) keep the rows of the others meaningful.
    if (!keepPairs) list.hasPairs = false;
}

void World::Impl::sumBodyEnergies() {
    const double g = model.scene.domain.gravity;
    for (int chunk = 0; chunk < chunkCount(); ++chunk) {
        ChunkSums& sums = chunkSums[static_cast<size_t>(chunk)];
        const int begin = chunk * kChunkSize, end = std::min(state.grainCount, begin + kChunkSize);
        sums.translationalKinetic = sums.rotationalKinetic = sums.gravitational = sums.momentumX = 0;
        sums.areaMass = 0;
        for (int i = begin; i < end; ++i) {
            const double m = mass[i], r = state.radius[i];
            sums.translationalKinetic += 0.5 * m * (state.vx[i] * state.vx[i] + state.vy[i] * state.vy[i]);
            sums.rotationalKinetic += 0.5 * (state.spin[i] * state.spin[i]) * 0.5 * (m * (r * r));
            sums.gravitational += m * g * state.y[i];
            sums.momentumX += m * state.vx[i];
        }
    }
}

void World::Impl::deriveGrainConstants() {
    const size_t n = static_cast<size_t>(state.grainCount);
    mass.resize(n);
    invMass.resize(n);
    invInertia.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double r = state.radius[i];
        mass[i] = grainMass(r, model.scene.grains.polydispersity);
        invMass[i] = 1.0 / mass[i];
        invInertia[i] = 2.0 / (mass[i] * r * r);  // disk: I = m r^2 / 2 (not the sphere's 2/5)
    }
}

void World::Impl::kickDrift() {
    const double dt = model.timeStep, halfDt = 0.5 * dt;
    double* __restrict x = state.x.data();
    double* __restrict y = state.y.data();
    double* __restrict vx = state.vx.data();
    double* __restrict vy = state.vy.data();
    double* __restrict w = state.spin.data();
    const double* __restrict fx = state.fx.data();
    const double* __restrict fy = state.fy.data();
    const double* __restrict tq = state.torque.data();
    const double* __restrict im = invMass.data();
    const double* __restrict ii = invInertia.data();
    const double* __restrict rx = list.referenceX.data();
    const double* __restrict ry = list.referenceY.data();

    if (!list.valid) {  // no reference positions yet: measure displacements from here
        list.referenceX.assign(state.x.begin(), state.x.begin() + state.grainCount);
        list.referenceY.assign(state.y.begin(), state.y.begin() + state.grainCount);
        rx = list.referenceX.data();
        ry = list.referenceY.data();
    }
    const int n = state.grainCount;
    pool.forChunks(chunkCount(), [=, this](int chunk) {
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        double maxDisplacement2 = 0;
        int i = begin;
#if defined(__AVX2__)
        const __m256d h = _mm256_set1_pd(halfDt), step = _mm256_set1_pd(dt);
        __m256d farthest = _mm256_setzero_pd();
        for (; i + 4 <= end; i += 4) {
            const __m256d velocityX =
                _mm256_add_pd(_mm256_loadu_pd(vx + i),
                              _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(fx + i)), _mm256_loadu_pd(im + i)));
            const __m256d velocityY =
                _mm256_add_pd(_mm256_loadu_pd(vy + i),
                              _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(fy + i)), _mm256_loadu_pd(im + i)));
            const __m256d spin =
                _mm256_add_pd(_mm256_loadu_pd(w + i),
                              _mm256_mul_pd(_mm256_mul_pd(h, _mm256_loadu_pd(tq + i)), _mm256_loadu_pd(ii + i)));
            const __m256d px = _mm256_add_pd(_mm256_loadu_pd(x + i), _mm256_mul_pd(step, velocityX));
            const __m256d py = _mm256_add_pd(_mm256_loadu_pd(y + i), _mm256_mul_pd(step, velocityY));
            _mm256_storeu_pd(vx + i, velocityX);
            _mm256_storeu_pd(vy + i, velocityY);
            _mm256_storeu_pd(w + i, spin);
            _mm256_storeu_pd(x + i, px);
            _mm256_storeu_pd(y + i, py);
            const __m256d dx = _mm256_sub_pd(px, _mm256_loadu_pd(rx + i));
            const __m256d dy = _mm256_sub_pd(py, _mm256_loadu_pd(ry + i));
            farthest = _mm256_max_pd(farthest, _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)));
        }
        alignas(32) double lane[4];
        _mm256_store_pd(lane, farthest);
        maxDisplacement2 = std::max({lane[0], lane[1], lane[2], lane[3]});
#endif
        for (; i < end; ++i) {
            vx[i] += halfDt * fx[i] * im[i];
            vy[i] += halfDt * fy[i] * im[i];
            w[i] += halfDt * tq[i] * ii[i];
            x[i] += dt * vx[i];
            y[i] += dt * vy[i];
            const double dx = x[i] - rx[i], dy = y[i] - ry[i];
            maxDisplacement2 = std::max(maxDisplacement2, dx * dx + dy * dy);
        }
        chunkSums[static_cast<size_t>(chunk)].maxDisplacement2 = maxDisplacement2;
    });
}

namespace {

/// Per-grain sum of the pair forces in a fixed order: i's own row (force on i), then the pairs where
/// i is the partner (minus the stored force); torque -r_i F_t from both sides; then gravity.
void sumPairForces(const std::int32_t* __restrict rowStart, const std::int32_t* __restrict reverseStart,
                   const std::int32_t* __restrict reversePair, const double* __restrict pfx,
                   const double* __restrict pfy, const double* __restrict pft, const double* __restrict r,
                   const double* __restrict m, double g, double* __restrict fx, double* __restrict fy,
                   double* __restrict tq, int begin, int end) {
    for (int i = begin; i < end; ++i) {
        double sumX = 0, sumY = 0, tangentialSum = 0;
        const std::int32_t rowEnd = rowStart[i + 1];
        for (std::int32_t p = rowStart[i]; p < rowEnd; ++p) {
            sumX += pfx[p];
            sumY += pfy[p];
            tangentialSum += pft[p];
        }
        const std::int32_t reverseEnd = reverseStart[i + 1];
        for (std::int32_t q = reverseStart[i]; q < reverseEnd; ++q) {
            const std::int32_t p = reversePair[q];
            sumX -= pfx[p];
            sumY -= pfy[p];
            tangentialSum += pft[p];
        }
        fx[i] = sumX;
        fy[i] = sumY - m[i] * g;
        tq[i] = -r[i] * tangentialSum;
    }
}

}  // namespace

void World::Impl::gatherKick(bool kick) {
    const auto& scene = model.scene;
    const double halfDt = kick ? 0.5 * model.timeStep : 0.0;
    const double g = scene.domain.gravity;
    const double k = scene.material.stiffness;
    const double eta = model.eta;
    const double mu = scene.material.friction;
    const double gammaT = scene.material.tangentialDamping;
    const bool spring = scene.material.tangentialModel == TangentialModel::spring;
    const double ktRatio = scene.material.tangentialStiffnessRatio;
    const double dt = model.timeStep;
    const bool wall = scene.domain.floor == FloorKind::flatWall;
    const bool plow = state.plowDiskCount > 0;
    const double L = scene.domain.length;
    // Area method (paper Sec. III): grains between the tip and the mound's toe above the level the mound
    // slides on: the plowed surface behind the tip, or the tip itself if that is lower.
    const double tipX = state.plow.tipX, toe = state.moundToeDistance;
    const double tipY = std::min(state.plow.tipY, state.plowedSurfaceHeight);

    double* __restrict vx = state.vx.data();
    double* __restrict vy = state.vy.data();
    double* __restrict w = state.spin.data();
    double* __restrict fx = state.fx.data();
    double* __restrict fy = state.fy.data();
    double* __restrict tq = state.torque.data();
    const double* __restrict x = state.x.data();
    const double* __restrict y = state.y.data();
    const double* __restrict r = state.radius.data();
    const double* __restrict m = mass.data();
    const double* __restrict im = invMass.data();
    const double* __restrict ii = invInertia.data();
    const std::int32_t* __restrict rowStart = list.start.data();
    const std::int32_t* __restrict reverseStart = list.reverseStart.data();
    const std::int32_t* __restrict reversePair = list.reversePair.data();
    const double* __restrict pfx = list.pairFx.data();
    const double* __restrict pfy = list.pairFy.data();
    const double* __restrict pft = list.pairTangential.data();
    double* wallStretch = state.wallSpringStretch.data();
    const int n = state.grainCount;
    const bool record = recordContacts && wall;
    if (record) {
        for (auto* v : {&wallNormalForce, &wallTangentialForce, &wallCollisionalPower, &wallFrictionalPower})
            v->assign(static_cast<size_t>(n), 0.0);
    }
    if (wall) {
        wallNormalDamping.resize(static_cast<size_t>(n));
        wallTangentialDamping.resize(static_cast<size_t>(n));
    } else {
        wallNormalDamping.clear();
        wallTangentialDamping.clear();
    }
    if (record && spring) wallSpringPower.assign(static_cast<size_t>(n), 0.0);
    else wallSpringPower.clear();
    double* wallSpring = wallSpringPower.data();
    double* wallNormalPart = wallNormalDamping.data();
    double* wallTangentialPart = wallTangentialDamping.data();
    const double invDt = 1.0 / dt;

    pool.forChunks(chunkCount(), [=, this](int chunk) {
        ChunkSums& sums = chunkSums[static_cast<size_t>(chunk)];
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        double kinetic = 0, rotational = 0, gravitational = 0, momentumX = 0, areaMass = 0;
        double elastic = 0, frictional = 0, maxOverlap = sums.maxOverlapFraction;
        std::int64_t contacts = 0;
        sumPairForces(rowStart, reverseStart, reversePair, pfx, pfy, pft, r, m, g, fx, fy, tq, begin, end);
        if (wall) {
            for (int i = begin; i < end; ++i) {
                if (y[i] >= r[i]) {
                    if (spring && kick && wallStretch[i] != 0.0) {  // lift-off releases the spring's energy
                        const double kt = ktRatio * normalStiffness(k, r[i]);
                        const double released = 0.5 * kt * wallStretch[i] * wallStretch[i];
                        frictional += released * invDt;
                        if (wallSpring) wallSpring[i] = -released * invDt;
                        wallStretch[i] = 0.0;
                    }
                    wallNormalPart[i] = wallTangentialPart[i] = 0.0;
                    continue;
                }
                double sumX = fx[i], sumY = fy[i], sumT = tq[i];
                // Flat wall at y = 0: a contact with 1/r = 1/r_i (infinite wall radius), n = +y, t = -x.
                const double delta = r[i] - y[i];
                const double kn = normalStiffness(k, r[i]), cn = normalDamping(eta, r[i]);
                const double overlapRate = -vy[i];
                const double fn = std::max(0.0, kn * delta + cn * overlapRate);
                const double slip = -vx[i] - r[i] * w[i];
                const double cap = mu * fn;
                double ft;
                if (spring) {
                    const double kt = ktRatio * kn;
                    const double oldStretch = wallStretch[i];
                    double stretch = oldStretch + slip * dt;
                    ft = -kt * stretch - gammaT * slip;
                    if (std::fabs(ft) > cap) {
                        ft = std::copysign(cap, ft);
                        stretch = -ft / kt;
                    }
                    if (kick) {
                        wallStretch[i] = stretch;
                        const double gained = 0.5 * kt * (stretch * stretch - oldStretch * oldStretch);
                        frictional -= gained * invDt;
                        if (wallSpring) wallSpring[i] = gained * invDt;
                    }
                    elastic += 0.5 * kt * stretch * stretch;
                } else {
                    ft = std::clamp(-gammaT * slip, -cap, cap);
                }
                wallNormalPart[i] = fn - kn * delta;
                wallTangentialPart[i] = ft;
                if (record) {
                    wallNormalForce[i] = fn;
                    wallTangentialForce[i] = ft;
                }
                sumX -= ft;
                sumY += fn;
                sumT -= r[i] * ft;
                elastic += 0.5 * kn * delta * delta;
                maxOverlap = std::max(maxOverlap, delta / r[i]);
                ++contacts;
                fx[i] = sumX;
                fy[i] = sumY;
                tq[i] = sumT;
            }
        }

        // Second half kick and the energies, four grains at a time.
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
        alignas(32) double lane[4];
        auto reduce = [&](__m256d v) {
            _mm256_store_pd(lane, v);
            return ((lane[0] + lane[1]) + lane[2]) + lane[3];
        };
        kinetic = reduce(kineticLanes);
        rotational = reduce(rotationalLanes);
        gravitational = reduce(gravitationalLanes);
        momentumX = reduce(momentumLanes);
        areaMass = reduce(areaLanes);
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
        sums.translationalKinetic = kinetic;
        sums.rotationalKinetic = rotational;
        sums.gravitational = gravitational;
        sums.momentumX = momentumX;
        sums.areaMass = areaMass;
        sums.elastic += elastic;
        sums.frictionalPower += frictional;
        sums.maxOverlapFraction = maxOverlap;
        sums.contacts += contacts;
    });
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
