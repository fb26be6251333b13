// furrow — velocity Verlet for translation and rotation, the per-body force gather, the flat wall.
#include <algorithm>
#include <cmath>

#include "furrow/contact_law.h"
#include "world_impl.h"

namespace furrow {

void World::Impl::resizeBodies() {
    const size_t n = static_cast<size_t>(state.bodyCount());
    for (auto* v : {&state.x, &state.y, &state.vx, &state.vy, &state.spin, &state.radius, &state.fx, &state.fy,
                    &state.torque})
        v->resize(n, 0.0);
    state.grainId.resize(static_cast<size_t>(state.grainCount));
    state.plowDiskArc.resize(static_cast<size_t>(state.plowDiskCount));
    if (model.scene.material.tangentialModel == TangentialModel::spring && model.scene.domain.floor == FloorKind::flatWall)
        state.wallSpringStretch.resize(static_cast<size_t>(state.grainCount), 0.0);
    else
        state.wallSpringStretch.clear();
    deriveGrainConstants();
    chunkSums.assign(static_cast<size_t>(chunkCount()), ChunkSums{});
    list.valid = false;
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
    const bool track = list.valid;
    const int n = state.grainCount;
    pool.forChunks(chunkCount(), [&](int chunk) {
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        double maxDisplacement2 = 0;
        for (int i = begin; i < end; ++i) {
            vx[i] += halfDt * fx[i] * im[i];
            vy[i] += halfDt * fy[i] * im[i];
            w[i] += halfDt * tq[i] * ii[i];
            x[i] += dt * vx[i];
            y[i] += dt * vy[i];
            if (track) {
                const double dx = x[i] - rx[i], dy = y[i] - ry[i];
                maxDisplacement2 = std::max(maxDisplacement2, dx * dx + dy * dy);
            }
        }
        chunkSums[static_cast<size_t>(chunk)].maxDisplacement2 = maxDisplacement2;
    });
}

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
    const double tipX = state.plow.tipX, tipY = state.plow.tipY, toe = state.moundToeDistance;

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

    pool.forChunks(chunkCount(), [&](int chunk) {
        ChunkSums& sums = chunkSums[static_cast<size_t>(chunk)];
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        double kinetic = 0, rotational = 0, gravitational = 0, momentumX = 0, areaMass = 0;
        double elastic = 0, collisional = 0, frictional = 0, maxOverlap = sums.maxOverlapFraction;
        std::int64_t contacts = 0;
        for (int i = begin; i < end; ++i) {
            // The j side of pairs listed in lower grains' rows: minus the stored force on i.
            double sumX = fx[i], sumY = fy[i], sumT = tq[i];
            double tangentialSum = 0;
            for (std::int32_t q = reverseStart[i]; q < reverseStart[i + 1]; ++q) {
                const std::int32_t p = reversePair[q];
                sumX -= pfx[p];
                sumY -= pfy[p];
                tangentialSum += pft[p];
            }
            sumT -= r[i] * tangentialSum;

            if (wall && y[i] < r[i]) {
                // Flat wall at y = 0: a contact with 1/r = 1/r_i (infinite wall radius), n = +y, t = -x.
                const double delta = r[i] - y[i];
                const double kn = normalStiffness(k, r[i]), cn = normalDamping(eta, r[i]);
                const double overlapRate = -vy[i];
                const double fn = std::max(0.0, kn * delta + cn * overlapRate);
                const double slip = -vx[i] - r[i] * w[i];
                const double cap = mu * fn;
                double ft, frictionPower = 0;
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
                        frictionPower = (-ft * slip * dt - 0.5 * kt * (stretch * stretch - oldStretch * oldStretch)) / dt;
                    }
                    elastic += 0.5 * kt * stretch * stretch;
                } else {
                    ft = std::clamp(-gammaT * slip, -cap, cap);
                    frictionPower = -ft * slip;
                }
                const double collisionPower = (fn - kn * delta) * overlapRate;
                frictional += frictionPower;
                collisional += collisionPower;
                if (record) {
                    wallNormalForce[i] = fn;
                    wallTangentialForce[i] = ft;
                    wallCollisionalPower[i] = collisionPower;
                    wallFrictionalPower[i] = frictionPower;
                }
                sumX -= ft;
                sumY += fn;
                sumT -= r[i] * ft;
                elastic += 0.5 * kn * delta * delta;
                maxOverlap = std::max(maxOverlap, delta / r[i]);
                ++contacts;
            } else if (wall && spring && kick) {
                wallStretch[i] = 0.0;
            }

            sumY -= m[i] * g;
            fx[i] = sumX;
            fy[i] = sumY;
            tq[i] = sumT;
            vx[i] += halfDt * sumX * im[i];
            vy[i] += halfDt * sumY * im[i];
            w[i] += halfDt * sumT * ii[i];

            kinetic += 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i]);
            rotational += 0.5 * w[i] * w[i] / ii[i];
            gravitational += m[i] * g * y[i];
            momentumX += m[i] * vx[i];
            if (plow && y[i] > tipY) {
                double ahead = x[i] - tipX;
                ahead -= L * std::floor(ahead / L);  // in [0, L)
                if (ahead <= toe) areaMass += m[i];
            }
        }
        sums.translationalKinetic = kinetic;
        sums.rotationalKinetic = rotational;
        sums.gravitational = gravitational;
        sums.momentumX = momentumX;
        sums.areaMass = areaMass;
        sums.elastic += elastic;
        sums.collisionalPower += collisional;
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
    measure(false);
}

}  // namespace furrow
