// furrow tests — the integrators ([numerics] integrator): their order of convergence measured on a
// harmonic contact and a two-disk collision, velocity Verlet's stability limit, the Gear history in the
// state (exact resume, thread count), and refusals.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>

#include "furrow/contact_law.h"
#include "furrow/world.h"
#include "test_support.h"

namespace furrow {
namespace {

using testing::analyticPair;
using testing::measureCollision;
using testing::twoDiskScene;

/// One disk (r = 1/2, mass 1: polydispersity 0) on a frictionless flat wall under gravity, pressed in
/// to `overlap` and let go at rest: a harmonic contact y'' = -g + (k_n/m)(r - y) while it stays in
/// contact. eta sets the damping; a strong gravity makes the oscillation large against the rounding of y.
SceneParams wallContactScene(double overlap, double eta, double gravity = 1.0) {
    SceneParams scene;
    scene.name = "harmonic contact";
    scene.domain.length = 10;
    scene.domain.gravity = gravity;
    scene.domain.floor = FloorKind::flatWall;
    scene.plow.enabled = false;
    scene.material.friction = 0.0;
    scene.material.eta = eta;
    scene.grains.polydispersity = 0.0;
    scene.grains.explicitGrains = {ExplicitGrain{5.0, 0.5 - overlap, 0.5, 0.0, 0.0, 0.0}};
    return scene;
}

/// Runs the harmonic contact for `periods` periods of the undamped oscillation at dt/tau and returns the
/// error against the exact damped oscillator (it never leaves the contact: amplitude < equilibrium overlap).
double harmonicError(Integrator integrator, double dtOverTau, double eta, double periods = 0.7) {
    // A strong gravity (1000 g) holds the disk in at 0.1 r; let go at rest from a small overlap (the scene
    // refuses more than 1 % of the radius), it swings between 0.008 r and 0.19 r, always in contact.
    const double k = 1e4, kn = normalStiffness(k, 0.5), cn = normalDamping(eta, 0.5), m = 1.0, g = 1000.0;
    const double equilibrium = m * g / kn, start = 0.004;
    SceneParams scene = wallContactScene(start, eta, g);
    scene.numerics.integrator = integrator;
    const double tau = collisionTime(k), omega = std::sqrt(kn / m);
    // Whole steps that land on `periods` periods (dt rounded so that halving it halves the step).
    const auto steps = static_cast<std::int64_t>(std::llround(periods * 2 * std::numbers::pi / omega / (dtOverTau * tau)));
    scene.numerics.timeStepOverTau = periods * 2 * std::numbers::pi / omega / tau / static_cast<double>(steps);
    World world(scene);
    world.prepareBed();
    world.step(steps);
    const double t = world.state().time;
    // x = overlap - equilibrium: x'' = -(kn x + cn x') / m, x(0) = start - equilibrium, x'(0) = 0.
    const double zeta = cn / (2 * std::sqrt(kn * m)), wd = omega * std::sqrt(1 - zeta * zeta);
    const double x0 = start - equilibrium, decay = std::exp(-zeta * omega * t);
    const double x = x0 * decay * (std::cos(wd * t) + zeta * omega / wd * std::sin(wd * t));
    const double v = -x0 * decay * (omega * omega / wd) * std::sin(wd * t);
    const double y = 0.5 - equilibrium - x, vy = -v;
    return std::fabs(world.state().y[0] - y) + std::fabs(world.state().vy[0] - vy) / omega;
}

struct OrderCase {
    const char* name;
    Integrator integrator;
    double eta;
    double order;  ///< expected p: the error ratio on halving dt is 2^p within 10 %
    double dtOverTau;
};

class HarmonicContactOrder : public ::testing::TestWithParam<OrderCase> {};

// Halving dt divides the error by 2^p within 10 %, twice. Undamped: symplectic Euler 1, velocity Verlet
// 2, Gear 4. Damped (zeta ~ 0.35): velocity Verlet's damper sees v(n+1/2), half a step old, which is an
// O(dt) error in the force: first order; Gear starts from zero higher derivatives, an O(dt^2) error
// that stays: second order (MODEL.md, "Integration").
TEST_P(HarmonicContactOrder, ErrorRatioOnHalvingDt) {
    const OrderCase& c = GetParam();
    double previous = harmonicError(c.integrator, c.dtOverTau, c.eta);
    for (int halving = 1; halving <= 2; ++halving) {
        const double error = harmonicError(c.integrator, c.dtOverTau / (1 << halving), c.eta);
        const double ratio = previous / error;
        EXPECT_NEAR(ratio / std::pow(2.0, c.order), 1.0, 0.1)
            << c.name << ": error " << previous << " -> " << error << " (ratio " << ratio << ", order "
            << std::log2(ratio) << ")";
        previous = error;
    }
}

INSTANTIATE_TEST_SUITE_P(
    Integrators, HarmonicContactOrder,
    ::testing::Values(OrderCase{"SymplecticEuler", Integrator::symplecticEuler, 0.0, 1.0, 0.01},
                      OrderCase{"VelocityVerlet", Integrator::velocityVerlet, 0.0, 2.0, 0.01},
                      OrderCase{"Gear", Integrator::gear, 0.0, 4.0, 0.004},
                      OrderCase{"DampedSymplecticEuler", Integrator::symplecticEuler, 50.0, 1.0, 0.01},
                      OrderCase{"DampedVelocityVerlet", Integrator::velocityVerlet, 50.0, 1.0, 0.01},
                      OrderCase{"DampedGear", Integrator::gear, 50.0, 2.0, 0.01}),
    [](const ::testing::TestParamInfo<OrderCase>& param) { return std::string(param.param.name); });

/// Restitution error of a head-on collision of two mean disks (e = 0.8) that touch at t = 0.
double collisionError(Integrator integrator, double dtOverTau) {
    SceneParams scene = twoDiskScene();
    scene.grains.polydispersity = 0.0;
    scene.material.restitution = 0.8;
    scene.numerics.integrator = integrator;
    scene.numerics.timeStepOverTau = dtOverTau;
    scene.grains.explicitGrains = {ExplicitGrain{9.5, 5.0, 0.5, 1.0, 0.0, 0.0},
                                   ExplicitGrain{10.5, 5.0, 0.5, -1.0, 0.0, 0.0}};
    World world(scene);
    world.prepareBed();
    const PairCollision expected = analyticPair(world, 0.5, 0.5);
    const auto measured = measureCollision(world);
    return std::fabs(measured.restitution - expected.restitution);
}

class CollisionOrder : public ::testing::TestWithParam<OrderCase> {};

// The damped collision is first order for every integrator: the law's damper switches on at full
// strength at first touch (F_n jumps from 0 to c_n v), and a fixed step cannot resolve a jump to better
// than O(dt). So a higher-order integrator buys nothing on collisions (`furrow accuracy` shows it).
TEST_P(CollisionOrder, ErrorRatioOnHalvingDt) {
    const OrderCase& c = GetParam();
    double previous = collisionError(c.integrator, c.dtOverTau);
    for (int halving = 1; halving <= 2; ++halving) {
        const double error = collisionError(c.integrator, c.dtOverTau / (1 << halving));
        const double ratio = previous / error;
        EXPECT_NEAR(ratio / std::pow(2.0, c.order), 1.0, 0.1)
            << c.name << ": error " << previous << " -> " << error << " (order " << std::log2(ratio) << ")";
        previous = error;
    }
}

INSTANTIATE_TEST_SUITE_P(
    Integrators, CollisionOrder,
    ::testing::Values(OrderCase{"SymplecticEuler", Integrator::symplecticEuler, 0.0, 1.0, 0.01},
                      OrderCase{"VelocityVerlet", Integrator::velocityVerlet, 0.0, 1.0, 0.01},
                      OrderCase{"Gear", Integrator::gear, 0.0, 1.0, 0.01}),
    [](const ::testing::TestParamInfo<OrderCase>& param) { return std::string(param.param.name); });

// ---------------------------------------------------------------------------------------------
// The spring model's tangential history (issue 14 item 20): a disk meeting the flat wall obliquely, its
// contact sliding at first touch (F_n = 0 there), then sticking, then sliding again as F_n falls, against
// an independent integration of the same law. The normal law is elastic (e = 1, eta = 0), whose force
// starts from zero at first touch, so only the tangential law's discretisation is measured.

/// The law of pair_law.h for one disk (radius r, mass m, I = m r^2 / 2) on the flat wall (n = +y, t = -x),
/// in continuous time: F_n = k_n delta; v_s = -v_x - r w. Sticking: xi' = v_s, F_t = -k_t xi - gamma v_s.
/// Sliding with sign s: F_t = s mu F_n (the spring is held at xi = -(F_t + gamma v_s) / k_t), which goes on
/// while the sticking force would keep pushing past the cap, s d/dt(-k_t xi - gamma v_s) > d/dt(mu F_n).
struct WallSpringLaw {
    double kn, kt, gamma, mu, mass, radius, gravity;
};

/// {y, v_x, v_y, w, xi}
using WallDisk = std::array<double, 5>;

struct WallDiskForces {
    double normal, tangential, slip;
};

/// phase: 0 sticking, +1 / -1 sliding with F_t = +- mu F_n.
WallDiskForces wallForces(const WallSpringLaw& law, const WallDisk& u, int phase) {
    const double overlap = law.radius - u[0];
    const double fn = std::max(0.0, law.kn * overlap);
    const double slip = -u[1] - law.radius * u[3];
    const double ft = phase == 0 ? -law.kt * u[4] - law.gamma * slip : phase * law.mu * fn;
    return {fn, ft, slip};
}

WallDisk wallDerivative(const WallSpringLaw& law, const WallDisk& u, int phase) {
    const WallDiskForces f = wallForces(law, u, phase);
    const double inertia = 0.5 * law.mass * law.radius * law.radius;
    // force on the disk F_n n + F_t t = (-F_t, F_n), torque -r F_t
    return {u[2], -f.tangential / law.mass, f.normal / law.mass - law.gravity, -law.radius * f.tangential / inertia,
            phase == 0 ? f.slip : 0.0};
}

WallDisk rk4Step(const WallSpringLaw& law, const WallDisk& u, int phase, double h) {
    auto add = [](const WallDisk& a, const WallDisk& b, double scale) {
        WallDisk out;
        for (size_t k = 0; k < a.size(); ++k) out[k] = a[k] + scale * b[k];
        return out;
    };
    const WallDisk k1 = wallDerivative(law, u, phase);
    const WallDisk k2 = wallDerivative(law, add(u, k1, h / 2), phase);
    const WallDisk k3 = wallDerivative(law, add(u, k2, h / 2), phase);
    const WallDisk k4 = wallDerivative(law, add(u, k3, h), phase);
    WallDisk out;
    for (size_t k = 0; k < u.size(); ++k) out[k] = u[k] + h / 6 * (k1[k] + 2 * k2[k] + 2 * k3[k] + k4[k]);
    return out;
}

/// The event that ends a phase (or the contact) has happened in state u.
bool phaseEnds(const WallSpringLaw& law, const WallDisk& u, int phase) {
    if (u[0] >= law.radius) return true;  // released
    const WallDiskForces f = wallForces(law, u, phase);
    const double cap = law.mu * f.normal;
    if (phase == 0) return std::fabs(f.tangential) > cap;
    // Sliding: the rate of the sticking force against the cap's rate (d(delta)/dt = -v_y).
    const WallDisk du = wallDerivative(law, u, phase);
    const double slipRate = -du[1] - law.radius * du[3];
    const double stickingForceRate = -law.kt * f.slip - law.gamma * slipRate;
    const double capRate = law.mu * law.kn * -u[2];
    return phase * stickingForceRate - capRate <= 0;
}

struct ReferenceCollision {
    double vx = 0, spin = 0;  ///< after the contact (unit: sqrt(g d), sqrt(g / d))
    double stuckTime = 0;     ///< time the contact stuck (unit: sqrt(d / g))
};

/// Final v_x and spin of a disk released at height y0 with velocity (vx0, vy0): flight to first touch in
/// closed form, then RK4 with steps h through the phases, each switch located by bisection.
ReferenceCollision referenceWallCollision(const WallSpringLaw& law, double y0, double vx0, double vy0, double h) {
    const double g = law.gravity, drop = y0 - law.radius;
    const double toTouch = (vy0 + std::sqrt(vy0 * vy0 + 2 * g * drop)) / g;
    WallDisk u = {law.radius, vx0, vy0 - g * toTouch, 0.0, 0.0};
    // At first touch F_n = 0: a slipping contact slides (F_t = 0 = mu F_n), against the slip; the
    // first step of the phase logic decides whether it sticks at once.
    const double slip0 = -u[1] - law.radius * u[3];
    int phase = slip0 > 0 ? -1 : 1;
    u[0] = law.radius - 1e-15;
    ReferenceCollision out;
    for (int steps = 0; steps < 10000000; ++steps) {
        WallDisk next = rk4Step(law, u, phase, h);
        if (!phaseEnds(law, next, phase)) {
            u = next;
            if (phase == 0) out.stuckTime += h;
            continue;
        }
        double low = 0, high = h;  // the event lies in (low, high]
        for (int i = 0; i < 80; ++i) {
            const double mid = 0.5 * (low + high);
            (phaseEnds(law, rk4Step(law, u, phase, mid), phase) ? high : low) = mid;
        }
        u = rk4Step(law, u, phase, high);
        if (phase == 0) out.stuckTime += high;
        if (u[0] >= law.radius) {
            out.vx = u[1];
            out.spin = u[3];
            return out;
        }
        if (phase == 0) {
            phase = wallForces(law, u, 0).tangential > 0 ? 1 : -1;
        } else {
            const WallDiskForces f = wallForces(law, u, phase);
            u[4] = -(f.tangential + law.gamma * f.slip) / law.kt;  // the spring as the law holds it
            phase = 0;
        }
    }
    ADD_FAILURE() << "the reference collision did not end";
    return out;
}

struct SpringCollision {
    double vx, spin;
    double vxReference, spinReference;
};

/// The engine's oblique collision with the wall at dt/tau, first touch a fraction `phase` of a step after
/// t = 0.
SpringCollision springWallCollision(double dtOverTau, double tangentialDamping, double phase) {
    const double r = 0.5, vx0 = 0.1, vy0 = -1.0;
    SceneParams scene = wallContactScene(0.0, 0.0);
    scene.material.friction = 0.3;
    scene.material.tangentialModel = TangentialModel::spring;
    scene.material.tangentialDamping = tangentialDamping;
    scene.numerics.timeStepOverTau = dtOverTau;
    const double tau = collisionTime(scene.material.stiffness), dt = dtOverTau * tau;
    const double y0 = r + phase * dt * -vy0;
    scene.grains.explicitGrains = {ExplicitGrain{5.0, y0, r, vx0, vy0, 0.0}};
    World world(scene);
    world.prepareBed();
    // The contact lasts about tau; then it flies (v_x and w constant).
    world.step(static_cast<std::int64_t>(std::llround(2.5 / dtOverTau)));
    const State& s = world.state();
    EXPECT_GT(s.y[0], r + 0.01) << "still on the wall";
    const WallSpringLaw law{normalStiffness(scene.material.stiffness, r),
                            scene.material.tangentialStiffnessRatio * normalStiffness(scene.material.stiffness, r),
                            tangentialDamping, scene.material.friction, 1.0, r, scene.domain.gravity};
    const ReferenceCollision reference = referenceWallCollision(law, y0, vx0, vy0, tau / 4000);
    return {s.vx[0], s.spin[0], reference.vx, reference.spin};
}

/// The error of the final v_x and r w, each averaged (with its sign) over 16 phases of first touch
/// within a step. A contact's events (first touch, the switches between sticking and sliding, release)
/// fall between steps, each at a phase that changes with dt; each leaves an O(dt^2) error whose
/// coefficient depends on that phase, so one collision's error is O(dt^2) but not smooth in dt. Over
/// the phases of first touch, every event's phase is sampled evenly, and the mean error is C dt^2.
double springCollisionError(double dtOverTau, double tangentialDamping) {
    constexpr int phases = 16;
    double vx = 0, spin = 0;
    for (int k = 0; k < phases; ++k) {
        const SpringCollision c = springWallCollision(dtOverTau, tangentialDamping, (k + 0.5) / phases);
        vx += (c.vx - c.vxReference) / phases;
        spin += (c.spin - c.spinReference) / phases;
    }
    return std::fabs(vx) + 0.5 * std::fabs(spin);
}

// The reference is converged: halving its step changes it by far less than the engine's smallest error.
TEST(SpringModel, ReferenceCollisionIsConverged) {
    const double k = 1e4, kn = normalStiffness(k, 0.5), tau = collisionTime(k);
    const WallSpringLaw law{kn, 0.5 * kn, 100.0, 0.3, 1.0, 0.5, 1.0};
    const ReferenceCollision coarse = referenceWallCollision(law, 0.5 + 1e-4, 0.1, -1.0, tau / 2000);
    const ReferenceCollision fine = referenceWallCollision(law, 0.5 + 1e-4, 0.1, -1.0, tau / 4000);
    EXPECT_LT(std::fabs(coarse.vx - fine.vx) + 0.5 * std::fabs(coarse.spin - fine.spin), 1e-10);
    // It is a sticking collision: stuck for most of the contact (which lasts about tau).
    EXPECT_GT(fine.stuckTime, 0.5 * tau) << fine.stuckTime / tau;
}

struct SpringOrderCase {
    const char* name;
    double tangentialDamping;
    double dtOverTau;  ///< the first of three steps, each half the last
};

class SpringCollisionOrder : public ::testing::TestWithParam<SpringOrderCase> {};

// Velocity Verlet with the spring model is second order on a collision that slides at first touch,
// sticks, and slides again as F_n falls: halving dt divides the error of the final v_x and spin by 4
// within 10 %, twice. With the default damper from dt = tau/100; without it from tau/200 (at tau/100
// its first halving gives 4.6: not yet asymptotic). Measured here: 6.1e-6, 1.65e-6, 3.9e-7 from tau/100
// (the speeds are 0.1). Before issue 14 item 20 it was first order: the same formulas as the old code,
// converging on themselves over the same phases, 3.2e-3 at tau/100, 1.6e-3 at tau/200, 8.1e-4 at
// tau/400 (the history's first step counted a whole dt, and the damper saw the half step's slip).
TEST_P(SpringCollisionOrder, ErrorRatioOnHalvingDtIsFour) {
    const SpringOrderCase& c = GetParam();
    double previous = springCollisionError(c.dtOverTau, c.tangentialDamping);
    for (int halving = 1; halving <= 2; ++halving) {
        const double error = springCollisionError(c.dtOverTau / (1 << halving), c.tangentialDamping);
        const double ratio = previous / error;
        EXPECT_NEAR(ratio / 4, 1.0, 0.1) << c.name << ": error " << previous << " -> " << error << " (order "
                                         << std::log2(ratio) << ")";
        previous = error;
    }
}

INSTANTIATE_TEST_SUITE_P(SpringModel, SpringCollisionOrder,
                         ::testing::Values(SpringOrderCase{"SpringAndDamper", 100.0, 0.01},
                                           SpringOrderCase{"SpringOnly", 0.0, 0.005}),
                         [](const ::testing::TestParamInfo<SpringOrderCase>& param) { return std::string(param.param.name); });

/// A disk held on the flat wall by a strong gravity (1000 g; F_n stays above 80 while the tangential force
/// stays below 8, so mu F_n is never reached), thrown sideways at v_x0 = 0.05 without spin: its contact
/// sticks and swings, m_t xi'' = -k_t xi - gamma xi' with 1/m_t = 1/m + r^2/I = 3/m, whatever the normal
/// oscillation does. Error of v_x and spin after one natural time 1/omega_t, against that damped
/// oscillator in closed form (v_x = v_x0 - (v_s - v_s0)/3, w = -2 (v_s - v_s0) / (3 r)).
double stickingContactError(double dtOverTau, double gamma) {
    const double k = 1e4, r = 0.5, m = 1.0, g = 1000.0, vx0 = 0.05;
    const double kt = 0.5 * normalStiffness(k, r), tau = collisionTime(k);
    SceneParams scene = wallContactScene(0.004, 0.0, g);
    scene.material.friction = 0.3;
    scene.material.tangentialModel = TangentialModel::spring;
    scene.material.tangentialDamping = gamma;
    scene.grains.explicitGrains[0].vx = vx0;
    const double omega = std::sqrt(3 * kt / m), beta = 1.5 * gamma / m, omegaD = std::sqrt(omega * omega - beta * beta);
    const double duration = 1 / omega;
    const auto steps = static_cast<std::int64_t>(std::llround(duration / (dtOverTau * tau)));
    scene.numerics.timeStepOverTau = duration / tau / static_cast<double>(steps);
    World world(scene);
    world.prepareBed();
    world.step(steps);
    const double t = world.state().time, slip0 = -vx0;
    const double slip = slip0 * std::exp(-beta * t) * (std::cos(omegaD * t) - beta / omegaD * std::sin(omegaD * t));
    const double vx = vx0 - (slip - slip0) / 3, spin = -2 * (slip - slip0) / (3 * r);
    return std::fabs(world.state().vx[0] - vx) + r * std::fabs(world.state().spin[0] - spin);
}

class StickingContactOrder : public ::testing::TestWithParam<double> {};

// A sticking contact is second order with the spring model, damped or not: halving dt divides the error
// by 4 within 10 %, twice. (With the damper at the half step's slip it was first order when damped.)
TEST_P(StickingContactOrder, ErrorRatioOnHalvingDtIsFour) {
    const double gamma = GetParam();
    double previous = stickingContactError(0.01, gamma);
    for (int halving = 1; halving <= 2; ++halving) {
        const double error = stickingContactError(0.01 / (1 << halving), gamma);
        const double ratio = previous / error;
        EXPECT_NEAR(ratio / 4, 1.0, 0.1) << "gamma_t " << gamma << ": error " << previous << " -> " << error
                                         << " (order " << std::log2(ratio) << ")";
        previous = error;
    }
}

INSTANTIATE_TEST_SUITE_P(SpringModel, StickingContactOrder, ::testing::Values(0.0, 100.0),
                         [](const ::testing::TestParamInfo<double>& param) {
                             return param.param == 0 ? std::string("SpringOnly") : std::string("SpringAndDamper");
                         });

/// Whether the harmonic wall contact (damped, e = 0.8 for the grain-wall pair's own constants) grows at
/// dt/tau: its energy after `steps` steps beyond ten times the start, or the guard fired.
bool wallContactBlowsUp(Integrator integrator, double dtOverTau, std::int64_t steps = 20000) {
    double largest = 0;
    const double k = 1e4, kn = normalStiffness(k, 0.5), m = 1.0;
    SceneParams scene = wallContactScene(1.5 * m / kn, 7.085);
    scene.numerics.integrator = integrator;
    scene.numerics.timeStepOverTau = dtOverTau;
    scene.numerics.maxOverlapFraction = 1.0;
    World world(scene);
    world.prepareBed();
    // The oscillation's energy about the resting state (the grain leaving the wall also counts as growth).
    auto excess = [&] {
        const State& s = world.state();
        const double x = (0.5 - s.y[0]) - m / kn;  // overlap beyond equilibrium
        return 0.5 * kn * x * x + 0.5 * m * s.vy[0] * s.vy[0];
    };
    const double start = excess();
    try {
        for (std::int64_t i = 0; i < steps; ++i) {
            world.step(1);
            largest = std::max(largest, excess() / start);
            if (!(largest < 2)) return true;
        }
    } catch (const std::exception&) {
        return true;  // the guard
    }
    return false;
}

// Velocity Verlet's critical dt/tau for an isolated pair (a grain on the flat wall, damped) found by
// bisection is the analytic omega_0 dt < 2 (sqrt(1 + zeta^2) - zeta) within 2 %.
TEST(VelocityVerletStability, CriticalTimeStepMatchesAnalytic) {
    const double k = 1e4, kn = normalStiffness(k, 0.5), cn = normalDamping(7.085, 0.5);
    const double analytic = analyzeCollision(kn, cn, 1.0).stableTimeStep / collisionTime(k);
    double low = 0.5 * analytic, high = 1.5 * analytic;
    ASSERT_FALSE(wallContactBlowsUp(Integrator::velocityVerlet, low));
    ASSERT_TRUE(wallContactBlowsUp(Integrator::velocityVerlet, high));
    for (int i = 0; i < 12; ++i) {
        const double mid = 0.5 * (low + high);
        (wallContactBlowsUp(Integrator::velocityVerlet, mid) ? high : low) = mid;
    }
    EXPECT_NEAR(low / analytic, 1.0, 0.02) << "measured " << low << ", analytic " << analytic;
    // The engine's own limit for the scene is the same number.
    SceneParams scene = wallContactScene(1e-4, 7.085);
    World world(scene);
    EXPECT_NEAR(world.model().stability.stableTimeStep / world.model().tau, analytic, 1e-12);
}

// Gear's limit from its step matrix, checked the same way (no closed form).
TEST(GearStability, CriticalTimeStepMatchesStepMatrix) {
    const double k = 1e4, kn = normalStiffness(k, 0.5), cn = normalDamping(7.085, 0.5);
    const double predicted = linearStableTimeStep(Integrator::gear, kn, cn, 1.0) / collisionTime(k);
    EXPECT_FALSE(wallContactBlowsUp(Integrator::gear, 0.98 * predicted));
    EXPECT_TRUE(wallContactBlowsUp(Integrator::gear, 1.05 * predicted));
}

// The analytic formula and the step matrix agree for velocity Verlet and symplectic Euler.
TEST(StabilityLimits, StepMatrixMatchesFormula) {
    for (double zeta : {0.0, 0.05, 0.3}) {
        const double formula = 2 * (std::sqrt(1 + zeta * zeta) - zeta);
        for (Integrator integrator : {Integrator::velocityVerlet, Integrator::symplecticEuler})
            EXPECT_NEAR(linearStableTimeStep(integrator, 1.0, 2 * zeta, 1.0), formula, 1e-6);
    }
    EXPECT_NEAR(linearStableTimeStep(Integrator::velocityVerlet, 0.0, 1.0, 1.0), 2.0, 1e-6);  // a pure damper
}

/// A small plow bed, prepared once, for the Gear runs below.
SceneParams gearPlowScene() {
    SceneParams scene = testing::smallPlowScene(300, 30, 4, 1.5);
    scene.numerics.integrator = Integrator::gear;
    return scene;
}

// Gear with the plow: a run resumed from a captured state (with its Gear history) continues
// bit-identically, and two threads give the same bits as one.
TEST(GearIntegrator, ResumeAndThreadsAreBitIdentical) {
    SceneParams scene = gearPlowScene();
    World world(scene);
    world.prepareBed();
    world.placePlow();
    world.step(300);
    const State saved = world.captureState();
    ASSERT_EQ(saved.gearHistory.size(), static_cast<size_t>(saved.grainCount) * kGearHistoryRows);
    world.step(300);
    const std::uint64_t straight = stateHash(world.state());

    World resumed(scene);
    resumed.restoreState(saved);
    resumed.step(300);
    EXPECT_EQ(stateHash(resumed.state()), straight);

    SceneParams two = scene;
    two.numerics.threads = 2;
    World threaded(two);
    threaded.restoreState(saved);
    threaded.step(300);
    EXPECT_EQ(stateHash(threaded.state()), straight);
}

// Gear's ledger closes in a bed with the plow coming down, at dt = tau / 200, with the pair kernel in
// either precision (float: the ledger stays double, tests/test_precision.cpp). (At tau / 100 this bed's
// tangential dampers sit at 70 % of Gear's own limit, 0.014 tau, and the ledger opens by 0.5 m g d in 20
// time units against 4e-6 for velocity Verlet: Gear wants smaller steps than Verlet.)
class GearLedger : public ::testing::TestWithParam<Precision> {};

TEST_P(GearLedger, ClosesInABed) {
    SceneParams scene = gearPlowScene();
    scene.numerics.timeStepOverTau = 0.005;
    scene.numerics.precision = GetParam();
    World world(scene);
    world.prepareBed();
    world.placePlow();
    world.resetLedger();
    world.step(2000);
    const Observables& o = world.observables();
    ASSERT_GT(o.frictionalDissipation + o.collisionalDissipation, 1e-3);
    EXPECT_LT(std::fabs(o.energyResidual), 1e-4) << "residual " << o.energyResidual;
}

INSTANTIATE_TEST_SUITE_P(GearIntegrator, GearLedger, ::testing::Values(Precision::doublePrecision, Precision::singlePrecision),
                         [](const ::testing::TestParamInfo<Precision>& param) {
                             return param.param == Precision::singlePrecision ? std::string("Float") : std::string("Double");
                         });

/// The ledger's residual over the dissipated energy after a damped collision (e = 0.5).
double collisionLedgerError(Integrator integrator, double dtOverTau) {
    SceneParams scene = testing::twoDiskScene();
    scene.material.restitution = 0.5;
    scene.numerics.integrator = integrator;
    scene.numerics.timeStepOverTau = dtOverTau;
    scene.grains.explicitGrains = {ExplicitGrain{9.45, 5.0, 0.5, 1.0, 0.0, 0.0}, ExplicitGrain{10.55, 5.0, 0.5, -1.0, 0.0, 0.0}};
    World world(scene);
    world.prepareBed();
    measureCollision(world);
    const Observables& o = world.observables();
    return o.energyResidual / o.collisionalDissipation;
}

// The ledger closes for each integrator to its order on a damped collision: symplectic Euler's residual
// halves with dt (first order: its kick uses a(n), the ledger's trapezoid books P(n) and P(n+1)); velocity
// Verlet's stays at the bounded O(dt^2) mismatch of the elastic energy (below 1e-4); Gear's falls faster
// than dt^2.
TEST(Integrators, LedgerClosesToEachOrder) {
    const double euler[] = {collisionLedgerError(Integrator::symplecticEuler, 0.01),
                            collisionLedgerError(Integrator::symplecticEuler, 0.005),
                            collisionLedgerError(Integrator::symplecticEuler, 0.0025)};
    EXPECT_NEAR(euler[0] / euler[1] / 2, 1.0, 0.1) << euler[0] << " -> " << euler[1];
    EXPECT_NEAR(euler[1] / euler[2] / 2, 1.0, 0.1) << euler[1] << " -> " << euler[2];
    for (double dt : {0.01, 0.005, 0.0025})
        EXPECT_LT(std::fabs(collisionLedgerError(Integrator::velocityVerlet, dt)), 1e-4) << "dt/tau = " << dt;
    const double gear = std::fabs(collisionLedgerError(Integrator::gear, 0.005));
    const double gearHalf = std::fabs(collisionLedgerError(Integrator::gear, 0.0025));
    EXPECT_LT(gear, 1e-4);
    EXPECT_LT(gearHalf, gear / 4);
}

// Issue 14 item 18: the limit comes only from contacts the scene can have. One grain on a flat wall has
// no grain-grain pair; with mu = 0 the tangential damper does nothing; listed grains count only the
// radius pairs listed (0.4 with 0.6, not 0.4 with itself).
TEST(StabilityLimits, OnlyContactsTheSceneHas) {
    SceneParams wall = wallContactScene(0.0, 7.085);
    wall.material.friction = 0.3;
    EXPECT_EQ(World(wall).model().stability.stiffestPair.find("grain-grain"), std::string::npos) << World(wall).model().stability.stiffestPair;
    wall.material.friction = 0.0;
    EXPECT_EQ(World(wall).model().stability.stiffestPair, "grain-wall normal spring");

    SceneParams pair = twoDiskScene();
    pair.material.restitution = 0.8;
    pair.grains.explicitGrains = {ExplicitGrain{5.0, 5.0, 0.4, 1.0, 0.0, 0.0}, ExplicitGrain{8.0, 5.0, 0.6, -1.0, 0.0, 0.0}};
    World world(pair);
    const PairCollision listed = analyticPair(world, 0.4, 0.6);
    EXPECT_DOUBLE_EQ(world.model().stability.stableTimeStep, listed.stableTimeStep);
    EXPECT_EQ(world.model().stability.stiffestPair, "grain-grain normal spring");
}

// Issue 14 item 17: with gamma_t = 0 a collision gains energy below the linear limit (onset and release
// fall between steps). The model states the energy-bounded limit (a gain of more than 1 % of the
// energy, e > sqrt(1.01)); the engine's own collisions agree: at 0.9 of it no phase of first touch gains
// that much, at 1.15 of it one does. The same for an elastic pair (restitution 1), whose stepped
// restitution is 1 + O(dt^2) of either sign: its limit is finite and positive, not a search to dt = 0.
void expectEnergyBoundedLimitHolds(std::optional<double> restitution) {
    auto scene = [restitution](double gap, double dtOverTau) {
        SceneParams s = twoDiskScene();
        s.grains.polydispersity = 0.0;
        s.material.restitution = restitution;
        s.material.tangentialDamping = 0.0;
        s.numerics.timeStepOverTau = dtOverTau;
        s.grains.explicitGrains = {ExplicitGrain{9.5 - gap / 2, 5.0, 0.5, 1.0, 0.0, 0.0},
                                   ExplicitGrain{10.5 + gap / 2, 5.0, 0.5, -1.0, 0.0, 0.0}};
        return s;
    };
    const Model model = World(scene(0.05, 0.01)).model();
    const double bounded = model.stability.energyBoundedTimeStep / model.tau, linear = model.stability.stableTimeStep / model.tau;
    EXPECT_LT(bounded, 0.9 * linear) << "bounded " << bounded << ", linear " << linear;
    auto largestRestitution = [&](double dtOverTau) {
        double largest = 0;
        for (int k = 0; k < 16; ++k) {
            const double dt = dtOverTau * model.tau, gap = 2.0 * dt * (k + 0.5) / 16;  // closing speed 2
            World world(scene(gap, dtOverTau));
            world.prepareBed();
            largest = std::max(largest, measureCollision(world).restitution);
        }
        return largest;
    };
    const double gained = std::sqrt(1.01);
    EXPECT_LE(largestRestitution(0.9 * bounded), gained) << "bounded " << bounded;
    EXPECT_GT(largestRestitution(1.15 * bounded), gained) << "bounded " << bounded;
}

TEST(StabilityLimits, EnergyBoundedCollisionLimit) { expectEnergyBoundedLimitHolds(SceneParams{}.material.restitution); }

TEST(StabilityLimits, EnergyBoundedLimitOfAnElasticPair) { expectEnergyBoundedLimitHolds(1.0); }

// Bad combinations are refused with the reason.
TEST(Integrators, GearWithSpringModelIsRefused) {
    SceneParams scene = gearPlowScene();
    scene.material.tangentialModel = TangentialModel::spring;
    try {
        World world(scene);
        FAIL() << "accepted";
    } catch (const ParameterError& error) {
        EXPECT_NE(std::string(error.what()).find("numerics.integrator"), std::string::npos) << error.what();
        EXPECT_NE(std::string(error.what()).find("spring"), std::string::npos) << error.what();
    }
}

}  // namespace
}  // namespace furrow

