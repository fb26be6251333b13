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
#include <algorithm>
#include <cmath>

#include "world_impl.h"

namespace furrow {

void World::Impl::contactForces() {
    const auto& scene = model.scene;
    const double length = scene.domain.length, invLength = 1.0 / length;
    const double fourK = 4.0 * scene.material.stiffness;  // 2 k r / R with R = 1/2
    const double quarterEta = 0.25 * model.eta;           // eta R / (2 r) = (eta / 4) (1/r_i + 1/r_j)
    const double mu = scene.material.friction;
    const double gammaT = scene.material.tangentialDamping;
    const bool spring = scene.material.tangentialModel == TangentialModel::spring;
    const double ktRatio = scene.material.tangentialStiffnessRatio;
    const double dt = model.timeStep;
    const int n = state.grainCount;
    const std::int32_t firstPlow = state.firstPlowDisk();

    const double* __restrict x = state.x.data();
    const double* __restrict y = state.y.data();
    const double* __restrict vx = state.vx.data();
    const double* __restrict vy = state.vy.data();
    const double* __restrict w = state.spin.data();
    const double* __restrict r = state.radius.data();
    double* __restrict fx = state.fx.data();
    double* __restrict fy = state.fy.data();
    double* __restrict tq = state.torque.data();
    const std::int32_t* __restrict start = list.start.data();
    const std::int32_t* __restrict partner = list.partner.data();
    double* __restrict pfx = list.pairFx.data();
    double* __restrict pfy = list.pairFy.data();
    double* __restrict pft = list.pairTangential.data();
    double* __restrict stretchOf = list.springStretch.data();
    const bool record = recordContacts;
    if (record) {
        list.pairCollisionalPower.resize(list.partner.size());
        list.pairFrictionalPower.resize(list.partner.size());
    }
    double* pairPc = list.pairCollisionalPower.data();
    double* pairPf = list.pairFrictionalPower.data();

    pool.forChunks(chunkCount(), [&](int chunk) {
        const int begin = chunk * kChunkSize, end = std::min(n, begin + kChunkSize);
        double elastic = 0, collisional = 0, frictional = 0, injected = 0, maxOverlap = 0;
        std::int64_t contacts = 0;
        for (int i = begin; i < end; ++i) {
            const double xi = x[i], yi = y[i], vxi = vx[i], vyi = vy[i], wi = w[i], ri = r[i];
            const double invRi = 1.0 / ri;
            double sumX = 0, sumY = 0, sumT = 0;
            for (std::int32_t p = start[i]; p < start[i + 1]; ++p) {
                const std::int32_t j = partner[p];
                double dx = xi - x[j];
                dx -= length * std::nearbyint(dx * invLength);
                const double dy = yi - y[j];
                const double rj = r[j];
                const double touch = ri + rj;
                const double distance2 = dx * dx + dy * dy;
                if (distance2 >= touch * touch) {
                    pfx[p] = 0;
                    pfy[p] = 0;
                    pft[p] = 0;
                    if (spring) stretchOf[p] = 0;
                    if (record) pairPc[p] = pairPf[p] = 0;
                    continue;
                }
                const double distance = std::sqrt(distance2);
                const double invDistance = 1.0 / distance;
                const double nx = dx * invDistance, ny = dy * invDistance;
                const double delta = touch - distance;
                const double invReduced = invRi + 1.0 / rj;
                const double kn = fourK / invReduced;
                const double cn = quarterEta * invReduced;
                const double dvx = vxi - vx[j], dvy = vyi - vy[j];
                const double overlapRate = -(dvx * nx + dvy * ny);
                const double fn = std::max(0.0, kn * delta + cn * overlapRate);
                const double slip = -dvx * ny + dvy * nx - (ri * wi + rj * w[j]);
                const double cap = mu * fn;
                double ft, frictionPower;
                if (spring) {
                    const double kt = ktRatio * kn;
                    const double oldStretch = stretchOf[p];
                    double stretch = oldStretch + slip * dt;
                    ft = -kt * stretch - gammaT * slip;
                    if (std::fabs(ft) > cap) {
                        ft = std::copysign(cap, ft);
                        stretch = -ft / kt;
                    }
                    stretchOf[p] = stretch;
                    elastic += 0.5 * kt * stretch * stretch;
                    frictionPower = (-ft * slip * dt - 0.5 * kt * (stretch * stretch - oldStretch * oldStretch)) / dt;
                } else {
                    ft = std::clamp(-gammaT * slip, -cap, cap);
                    frictionPower = -ft * slip;
                }
                const double collisionPower = (fn - kn * delta) * overlapRate;
                frictional += frictionPower;
                collisional += collisionPower;
                if (record) {
                    pairPc[p] = collisionPower;
                    pairPf[p] = frictionPower;
                }
                const double forceX = fn * nx - ft * ny;
                const double forceY = fn * ny + ft * nx;
                sumX += forceX;
                sumY += forceY;
                sumT -= ri * ft;
                pfx[p] = forceX;
                pfy[p] = forceY;
                pft[p] = ft;
                elastic += 0.5 * kn * delta * delta;
                ++contacts;
                if (j >= firstPlow) {
                    // Work the plow does on the grain: its force on the grain times the blade's velocity.
                    injected += forceX * vx[j] + forceY * vy[j];
                    // A grain passes through the blade when it overlaps its full thickness, 2 r_j.
                    maxOverlap = std::max(maxOverlap, delta / std::min(ri, 2 * rj));
                } else {
                    maxOverlap = std::max(maxOverlap, delta / std::min(ri, rj));
                }
            }
            fx[i] = sumX;
            fy[i] = sumY;
            tq[i] = sumT;
        }
        ChunkSums& sums = chunkSums[static_cast<size_t>(chunk)];
        sums.elastic = elastic;
        sums.collisionalPower = collisional;
        sums.frictionalPower = frictional;
        sums.injectedPower = injected;
        sums.maxOverlapFraction = maxOverlap;
        sums.contacts = contacts;
    });
}

}  // namespace furrow
