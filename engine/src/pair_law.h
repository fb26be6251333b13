// furrow — THE contact law (MODEL.md, "Contact law"; paper Eq. 1), written once for every width.
//
// Everything the law decides is in this file: a pair's stiffness and damping, the normal force and its
// clipping, both tangential models, the elastic energy, and the powers booked in the ledger. The grain
// pairs (contacts.cpp), the flat wall (integrate.cpp, with 1/r_j = 0) and the analytic constants of
// contact_law.cpp all call it; a Hertzian spring or rolling resistance is a change here only (the
// analytic collision and stability limits in contact_law.cpp assume the linear spring-dashpot).
//
// For a contact with unit normal n (from j to i), t = (-n_y, n_x), overlap delta and 1/r = 1/r_i + 1/r_j:
//   k_n = 2 k r / R,  c_n = eta R / (2 r)                       (R = 1/2, the mean radius)
//   d(delta)/dt = -(v_i - v_j) . n,  v_s = (v_i - v_j) . t - (r_i w_i + r_j w_j)
//   F_n = max(0, k_n delta + c_n d(delta)/dt)
//   regularized Coulomb:  F_t = -clamp(gamma_t v_s, mu F_n)
//   spring (Cundall-Strack): xi += v_s h; F_t = -k_t xi - gamma_t v_s*; if |F_t| > mu F_n the spring is
//                            cut back so that spring and damper together give F_t = +-mu F_n
//                            (xi = -(F_t + gamma_t v_s*) / k_t, Luding 2008; LAMMPS gran/hooke/history);
//                            k_t = ratio k_n. The history is second order (MODEL.md, "Integration"):
//                            h = dt with v_s of the half step (the midpoint rule), except on the step of
//                            first touch (xi = 0 before), where the spring has only been stretched since
//                            the touch: h = delta / d(delta)/dt (< dt), from the stretch the law leaves
//                            at the touch, -gamma_t v_s(touch) / k_t (F_n = 0 there: an instant of
//                            sliding). The damper sees v_s* = the slip
//                            at t(n+1), predicted from the forces of step n (velocity Verlet; the kernels
//                            pass it), not the half step's: a half-step-old slip is an O(dt) error.
//   force on i: F_n n + F_t t (j feels the opposite); torque on i -r_i F_t, on j -r_j F_t
//   elastic energy ½ k_n delta² + ½ k_t xi²
//   P_c = (F_n - k_n delta) d(delta)/dt   (also right when F_n is clipped)
//   P_f = -F_t v_s - d/dt(½ k_t xi²)     (what the spring stores is not dissipated)
//
// The functions are templates over a wide type W (wide.h): W = double is the scalar path, W = Double4
// the AVX2 one, W = Double8 the AVX-512 one (and float, Float8, Float16 in single precision). Every
// operation is lane-wise and unfused (-ffp-contract=off), so all widths give the same bits.
// Lanes that are not in contact come out as exact zeros (force, energy), except the spring's release.
#pragma once

#include "furrow/contact_law.h"
#include "furrow/params.h"
#include "wide.h"

namespace furrow {
inline namespace FURROW_ISA_NAMESPACE {  // wide.h: one copy per instruction set

/// The material's constants, broadcast to the lanes once per stage.
template <class W>
struct ContactLawConstants {
    W stiffnessPerCurvature;  ///< 2 k / R: k_n = this / (1/r) (unit: m̄ g / d²)
    W dampingPerCurvature;    ///< eta R / 2: c_n = this (1/r) (unit: m̄ sqrt(g / d) d)
    W friction;               ///< mu (dimensionless)
    W tangentialDamping;      ///< gamma_t (unit: m̄ sqrt(g / d))
    W tangentialStiffnessRatio;  ///< k_t / k_n, spring model (dimensionless)
    W historyStep;            ///< dt when the spring history advances this evaluation, 0 for a measurement
};

template <class W>
ContactLawConstants<W> contactLawConstants(const MaterialParams& material, double eta, double timeStep,
                                           bool advanceHistory) {
    using Ops = WideOps<W>;
    return {Ops::splat(2.0 * material.stiffness / kMeanRadius), Ops::splat(eta * kMeanRadius / 2.0),
            Ops::splat(material.friction),   Ops::splat(material.tangentialDamping),
            Ops::splat(material.tangentialStiffnessRatio), Ops::splat(advanceHistory ? timeStep : 0.0)};
}

/// k_n = 2 k r / R of a pair with curvature 1/r = 1/r_i + 1/r_j (unit: m̄ g / d).
template <class W>
W pairStiffness(const ContactLawConstants<W>& law, W curvature) {
    return law.stiffnessPerCurvature / curvature;
}

/// c_n = eta R / (2 r) (unit: m̄ sqrt(g / d)).
template <class W>
W pairDamping(const ContactLawConstants<W>& law, W curvature) {
    return law.dampingPerCurvature * curvature;
}

/// d(delta)/dt = -(v_i - v_j) . n.
template <class W>
W overlapRate(W normalX, W normalY, W relativeVx, W relativeVy) {
    return -(relativeVx * normalX + relativeVy * normalY);
}

/// v_s = (v_i - v_j) . t - (r_i w_i + r_j w_j), t = (-n_y, n_x): the slip of the contact point.
template <class W>
W slipVelocity(W normalX, W normalY, W relativeVx, W relativeVy, W rollingSpeed) {
    return (relativeVy * normalX - relativeVx * normalY) - rollingSpeed;
}

/// What the law needs to know of one contact (per lane).
template <class W>
struct ContactKinematics {
    typename WideOps<W>::Mask inContact;  ///< the bodies overlap (else no force; a spring lets go)
    W normalX, normalY;  ///< unit normal from j to i (any finite value where not in contact)
    W overlap;           ///< delta (unit: d); 0 where not in contact
    W curvature;         ///< 1/r = 1/r_i + 1/r_j; 1/r_j = 0 for a flat wall (unit: 1/d)
    W relativeVx, relativeVy;  ///< v_i - v_j (unit: sqrt(g d))
    W rollingSpeed;      ///< r_i w_i + r_j w_j (unit: sqrt(g d))
    W stretch;           ///< spring model: xi before this evaluation (unit: d)
    /// Spring model: the slip velocity v_s* the tangential damper sees, from the predicted velocities
    /// v(n+1/2) + dt/2 F(n)/m (velocity Verlet), or v_s itself (unit: sqrt(g d)). Unused otherwise.
    W dampingSlip;
};

/// What the law gives back (per lane).
template <class W>
struct ContactForce {
    W normalForce;      ///< F_n >= 0 (unit: m̄ g)
    W tangentialForce;  ///< F_t along t (unit: m̄ g)
    W forceX, forceY;   ///< F_n n + F_t t, on i (unit: m̄ g)
    W normalDamping;    ///< F_n - k_n delta, the dissipative part of F_n (unit: m̄ g)
    W elasticEnergy;    ///< ½ k_n delta² + ½ k_t xi² (unit: m̄ g d)
    W stretch;          ///< spring model: xi after this evaluation, 0 where not in contact (unit: d)
    W springEnergyGain; ///< spring model: ½ k_t (xi² - xi_before²), negative when it lets go (unit: m̄ g d)
};

/// The contact law: forces and energies of a contact from its kinematics (velocities of the half step).
template <bool Spring, class W>
[[gnu::always_inline]] inline ContactForce<W> contactLaw(const ContactLawConstants<W>& law, const ContactKinematics<W>& c) {
    const W zero = WideOps<W>::splat(0.0), half = WideOps<W>::splat(0.5);
    const W kn = pairStiffness(law, c.curvature);
    const W cn = pairDamping(law, c.curvature);
    const W rate = overlapRate(c.normalX, c.normalY, c.relativeVx, c.relativeVy);
    const W fn = select(c.inContact, maxOf(kn * c.overlap + cn * rate, zero), zero);  // no attraction
    const W slip = slipVelocity(c.normalX, c.normalY, c.relativeVx, c.relativeVy, c.rollingSpeed);
    const W cap = law.friction * fn;
    ContactForce<W> out;
    W tangentialElastic = zero;
    if constexpr (Spring) {
        const W kt = law.tangentialStiffnessRatio * kn;
        // The step the history advances by: dt, or on the step of first touch the time since the touch,
        // delta / d(delta)/dt (exact to O(dt^2); a full dt there would be an O(dt) error in xi that
        // lasts the whole contact: first order).
        // First touch: no stretch yet, and the overlap is younger than a step (delta < d(delta)/dt dt). A
        // contact a scene starts with has no touch to go back to: it starts from xi = 0 as it is.
        const W one = WideOps<W>::splat(1.0);
        const auto firstTouch = !(absOf(c.stretch) > zero) && rate > zero && c.overlap < rate * law.historyStep;
        const W sinceTouch = c.overlap / select(firstTouch, rate, one);
        const W historyStep = select(firstTouch, sinceTouch, law.historyStep);
        // At the touch F_n = 0, so the law slides there for an instant and leaves the spring holding the
        // damper's force, xi = -gamma_t v_s(touch) / k_t (the cut below, with mu F_n = 0); v_s(touch) is
        // the slip at that time, between the half step's and the predicted one.
        const W touchFraction = one - (historyStep + historyStep) / select(firstTouch, law.historyStep, one);
        const W touchSlip = slip + touchFraction * (c.dampingSlip - slip);
        const W start = select(firstTouch, -(law.tangentialDamping * touchSlip) / kt, c.stretch);
        W stretch = start + slip * historyStep;
        const W damping = law.tangentialDamping * c.dampingSlip;
        W ft = -(kt * stretch) - damping;
        // Sliding: the spring is cut back so that spring and damper together carry mu F_n. (Cut to
        // -F_t / k_t, the next step's trial lacks the damper's force: a contact leaving sliding with its
        // slip along F_t drops its force by gamma_t |v_s| at once and can flicker; MODEL.md.)
        const auto sliding = absOf(ft) > cap;
        ft = select(sliding, copySign(cap, ft), ft);
        stretch = select(sliding, -(ft + damping) / kt, stretch);
        out.tangentialForce = select(c.inContact, ft, zero);
        out.stretch = select(c.inContact, stretch, zero);
        tangentialElastic = half * kt * (out.stretch * out.stretch);
        out.springEnergyGain = tangentialElastic - half * kt * (c.stretch * c.stretch);
    } else {
        out.tangentialForce = minOf(maxOf(-(law.tangentialDamping * slip), -cap), cap);
        out.stretch = zero;
        out.springEnergyGain = zero;
    }
    const W ft = out.tangentialForce;
    out.normalForce = fn;
    out.forceX = select(c.inContact, fn * c.normalX - ft * c.normalY, zero);
    out.forceY = select(c.inContact, fn * c.normalY + ft * c.normalX, zero);
    out.normalDamping = select(c.inContact, fn - kn * c.overlap, zero);
    out.elasticEnergy = select(c.inContact, half * kn * (c.overlap * c.overlap) + tangentialElastic, zero);
    return out;
}

/// Dissipated powers of a contact whose force the law gave (normalDamping, tangentialForce,
/// springPower = springEnergyGain / dt), with the velocities they are booked with (the full step).
template <class W>
struct ContactPowers {
    W collisional;  ///< P_c = (F_n - k_n delta) d(delta)/dt (unit: m̄ g sqrt(g d))
    W frictional;   ///< P_f = -F_t v_s - d/dt(½ k_t xi²) (unit: m̄ g sqrt(g d))
};

template <class W>
ContactPowers<W> contactPowers(W normalX, W normalY, W relativeVx, W relativeVy, W rollingSpeed, W normalDamping,
                               W tangentialForce, W springPower) {
    const W rate = overlapRate(normalX, normalY, relativeVx, relativeVy);
    const W slip = slipVelocity(normalX, normalY, relativeVx, relativeVy, rollingSpeed);
    return {normalDamping * rate, -(tangentialForce * slip) - springPower};
}

}  // namespace FURROW_ISA_NAMESPACE
}  // namespace furrow
