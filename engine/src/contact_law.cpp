// furrow — analytic pair collision and the eta-from-restitution inversion.
#include "furrow/contact_law.h"

#include "pair_law.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace furrow {

double normalStiffness(double k, double reducedRadius) {
    MaterialParams material;
    material.stiffness = k;
    return pairStiffness(contactLawConstants<double>(material, 0.0, 0.0, false), 1.0 / reducedRadius);
}

double normalDamping(double eta, double reducedRadius) {
    return pairDamping(contactLawConstants<double>(MaterialParams{}, eta, 0.0, false), 1.0 / reducedRadius);
}

double collisionTime(double k) { return std::numbers::pi * std::sqrt(1.0 / (2.0 * k)); }

namespace {

// Overdamped or critically damped pairs have no closed form worth keeping: integrate the relative
// motion m x'' = -(k x + c x') (x = overlap, unit approach speed) with small RK4 steps until F_n = 0.
PairCollision integrateCollision(double kn, double cn, double mEff, PairCollision result) {
    const double h = 1e-5 / result.naturalFrequency;
    double x = 0.0, u = 1.0, t = 0.0;
    auto accel = [&](double xx, double uu) { return -(kn * xx + cn * uu) / mEff; };
    while (kn * x + cn * u > 0.0 || t == 0.0) {
        const double k1x = u, k1u = accel(x, u);
        const double k2x = u + 0.5 * h * k1u, k2u = accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
        const double k3x = u + 0.5 * h * k2u, k3u = accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
        const double k4x = u + h * k3u, k4u = accel(x + h * k3x, u + h * k3u);
        x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
        u += h / 6.0 * (k1u + 2 * k2u + 2 * k3u + k4u);
        t += h;
        if (t > 1e3 / result.naturalFrequency) break;
    }
    result.forceDuration = t;
    result.restitution = -u;
    result.contactDuration = t + (u < 0 ? x / -u : 0.0);
    return result;
}

}  // namespace

PairCollision analyzeCollision(double kn, double cn, double mEff) {
    PairCollision result;
    const double omega0 = std::sqrt(kn / mEff);
    const double zeta = cn / (2.0 * std::sqrt(kn * mEff));
    result.naturalFrequency = omega0;
    result.dampingRatio = zeta;
    result.stableTimeStep = 2.0 * (std::sqrt(1.0 + zeta * zeta) - zeta) / omega0;
    result.unclippedRestitution = zeta < 1.0 ? std::exp(-std::numbers::pi * zeta / std::sqrt(1.0 - zeta * zeta)) : 0.0;
    if (zeta >= 1.0) return integrateCollision(kn, cn, mEff, result);

    // Underdamped: delta(t) = (v0 / omega_d) exp(-beta t) sin(omega_d t). The clipped force
    // k delta + c delta' first vanishes where tan(omega_d t) = -2 beta omega_d / (omega_0^2 - 2 beta^2);
    // after that the pair flies apart at constant speed (Schwager & Pöschel 2007).
    const double beta = zeta * omega0;
    const double omegaD = omega0 * std::sqrt(1.0 - zeta * zeta);
    const double phase = std::numbers::pi - std::atan2(2.0 * beta * omegaD, omega0 * omega0 - 2.0 * beta * beta);
    const double tStar = phase / omegaD;
    const double decay = std::exp(-beta * tStar);
    const double overlap = decay * std::sin(phase) / omegaD;                                // per unit v0
    const double overlapRate = decay * (std::cos(phase) - beta / omegaD * std::sin(phase));  // per unit v0
    result.forceDuration = tStar;
    result.restitution = -overlapRate;
    result.contactDuration = tStar + overlap / -overlapRate;
    return result;
}

double etaForRestitution(double k, double restitution) {
    if (restitution >= 1.0) return 0.0;
    // Two mean disks: r = R/2 so k_n = k, c_n = eta, m_eff = 1/2. e decreases monotonically with eta.
    const double kn = normalStiffness(k, kMeanRadius / 2.0);
    double lo = 0.0, hi = 4.0 * std::sqrt(kn * 0.5);  // zeta = 2: e is tiny there
    for (int iteration = 0; iteration < 200; ++iteration) {
        const double mid = 0.5 * (lo + hi);
        const double e = analyzeCollision(kn, normalDamping(mid, kMeanRadius / 2.0), 0.5).restitution;
        (e > restitution ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
}

double resolvedEta(const MaterialParams& material) {
    if (material.eta) return *material.eta;
    return etaForRestitution(material.stiffness, material.restitution.value_or(0.8));
}

double materialDensity(double polydispersity) {
    // Diameters uniform in [1-p, 1+p]: <D^2> = 1 + p^2/3; mean mass rho pi <D^2> / 4 = 1.
    const double meanSquareDiameter = 1.0 + polydispersity * polydispersity / 3.0;
    return 4.0 / (std::numbers::pi * meanSquareDiameter);
}

double grainMass(double radius, double polydispersity) {
    return diskMass(materialDensity(polydispersity), radius);
}

double grainDensity(const GrainParams& grains) {
    if (grains.explicitGrains.empty()) return materialDensity(grains.polydispersity);
    double area = 0;
    for (const auto& g : grains.explicitGrains) area += std::numbers::pi * g.radius * g.radius;
    return static_cast<double>(grains.explicitGrains.size()) / area;
}

double rollingSpeed(double initialSpeed, double initialSpin, double radius) {
    return (initialSpeed - kDiskInertiaFactor * radius * initialSpin) / (1.0 + kDiskInertiaFactor);
}

}  // namespace furrow

namespace furrow {

namespace {

/// One step of an integrator on m x'' = -k x - c x' as a matrix on its values, in units of the step:
/// A = k dt^2 / m, B = c dt / m. Velocity Verlet and symplectic Euler on (x, v dt) with the damper at the
/// velocity each uses (the half step; v(n)); Gear on its five scaled values (x, v dt, a dt^2/2, ...).
using StepMatrix = std::array<std::array<double, 5>, 5>;

StepMatrix stepMatrix(Integrator integrator, double A, double B, bool predictedDamper = false) {
    StepMatrix m{};
    for (int column = 0; column < 5; ++column) {
        std::array<double, 5> r{};
        r[column] = 1;
        if (predictedDamper) {
            // Velocity Verlet with the damper at v(n+1) predicted as v(n+1/2) + dt/2 a(n) (the spring
            // model's tangential law, pair_law.h), on (x(n-1), u(n-1/2), a(n-1) dt^2): the drift, the
            // acceleration from x(n) and the predicted velocity, the kick.
            const double x = r[0] + r[1];
            const double acceleration = -A * x - B * r[1] - (B / 2) * r[2];
            r = {x, r[1] + acceleration, acceleration, 0, 0};
        } else if (integrator == Integrator::gear) {
            constexpr double c[5] = {19.0 / 120.0, 3.0 / 4.0, 1.0, 1.0 / 2.0, 1.0 / 12.0};
            const std::array<double, 5> p = {r[0] + r[1] + r[2] + r[3] + r[4], r[1] + 2 * r[2] + 3 * r[3] + 4 * r[4],
                                             r[2] + 3 * r[3] + 6 * r[4], r[3] + 4 * r[4], r[4]};
            const double delta = -(A / 2) * p[0] - (B / 2) * p[1] - p[2];
            for (int k = 0; k < 5; ++k) r[k] = p[k] + c[k] * delta;
        } else {
            // u = v dt. Symplectic Euler: u(n+1) = u(n) + a(x(n), v(n)) dt^2, x(n+1) = x(n) + u(n+1).
            // Velocity Verlet with the damper at v(n+1/2) is the same map on (x(n), u(n-1/2)) (its two
            // half kicks around x(n) add to a(x(n), v(n-1/2)) dt): the two share their limit.
            const double u = r[1] - A * r[0] - B * r[1];
            r = {r[0] + u, u, 0, 0, 0};
        }
        for (int k = 0; k < 5; ++k) m[k][column] = r[k];
    }
    return m;
}

StepMatrix multiply(const StepMatrix& a, const StepMatrix& b) {
    StepMatrix out{};
    for (int i = 0; i < 5; ++i)
        for (int k = 0; k < 5; ++k)
            for (int j = 0; j < 5; ++j) out[i][j] += a[i][k] * b[k][j];
    return out;
}

/// log of the spectral radius of M, from the growth of M^(2^K) by repeated squaring: M^(2^s) =
/// exp(logScale) M_s with M_s renormalised before each squaring.
double logSpectralRadius(StepMatrix m) {
    auto largest = [](const StepMatrix& a) {
        double norm = 0;
        for (const auto& row : a)
            for (double v : row) norm = std::max(norm, std::fabs(v));
        return norm;
    };
    constexpr int squarings = 40;
    double logScale = 0;
    for (int s = 0; s < squarings; ++s) {
        const double norm = largest(m);
        if (!(norm > 0)) return -1e30;  // nilpotent: every mode dies
        for (auto& row : m)
            for (double& v : row) v /= norm;
        logScale = 2 * (logScale + std::log(norm));
        m = multiply(m, m);
    }
    const double norm = largest(m);
    if (!(norm > 0)) return -1e30;
    return (logScale + std::log(norm)) / std::ldexp(1.0, squarings);
}

bool grows(Integrator integrator, double k, double c, double mass, double dt, bool predictedDamper = false) {
    return logSpectralRadius(stepMatrix(integrator, k * dt * dt / mass, c * dt / mass, predictedDamper)) > 1e-9;
}

double scanStableTimeStep(Integrator integrator, double k, double c, double mass, bool predictedDamper);

}  // namespace

const char* integratorName(Integrator integrator) {
    switch (integrator) {
        case Integrator::velocityVerlet: return "velocity_verlet";
        case Integrator::symplecticEuler: return "symplectic_euler";
        case Integrator::gear: return "gear";
    }
    return "unknown";
}

namespace {

double scanStableTimeStep(Integrator integrator, double k, double c, double mass, bool predictedDamper) {
    // The time scale of the problem: 1/omega_0 for a spring, m / c for a pure damper.
    const double scale = k > 0 ? std::sqrt(mass / k) : c > 0 ? mass / c : 0;
    if (!(scale > 0)) return 1e30;  // nothing stiff: no limit
    // Scan up in steps of 1 % of the scale, then bisect the first interval where the step grows.
    double low = 0, high = 0;
    for (double h = 0.01; h < 20; h += 0.01) {
        if (grows(integrator, k, c, mass, h * scale, predictedDamper)) {
            high = h * scale;
            break;
        }
        low = h * scale;
    }
    if (high == 0) return 20 * scale;
    for (int i = 0; i < 50; ++i) {
        const double mid = 0.5 * (low + high);
        (grows(integrator, k, c, mass, mid, predictedDamper) ? high : low) = mid;
    }
    return low;
}

}  // namespace

double linearStableTimeStep(Integrator integrator, double k, double c, double mass) {
    return scanStableTimeStep(integrator, k, c, mass, false);
}

double springModelTangentialStableTimeStep(Integrator integrator, double kt, double gamma, double mass) {
    if (integrator == Integrator::velocityVerlet) {
        // The damper at the predicted v(n+1): the spring with the damper, and the damper alone (a
        // sliding contact's spring is cut back, so the damper alone is a case too).
        return std::min(scanStableTimeStep(integrator, kt, gamma, mass, true),
                        scanStableTimeStep(integrator, 0, gamma, mass, true));
    }
    const double spring = integrator == Integrator::gear ? linearStableTimeStep(integrator, kt, gamma, mass)
                                                         : analyzeCollision(kt, gamma, mass).stableTimeStep;
    return std::min(spring, gamma > 0 ? linearStableTimeStep(integrator, 0, gamma, mass) : 1e30);
}

}  // namespace furrow

namespace furrow {

namespace {

/// One head-on collision of the law on the relative coordinate (overlap delta, approach speed 1) with
/// the integrator's step, first touch a fraction `phase` of a step after t = 0: the restitution.
double steppedRestitution(Integrator integrator, double kn, double cn, double mass, double dt, double phase) {
    auto acceleration = [&](double overlap, double rate) {
        return overlap > 0 ? -std::max(0.0, kn * overlap + cn * rate) / mass : 0.0;
    };
    double overlap = -phase * dt, rate = 1.0, a = 0.0;
    double r[5] = {overlap, rate * dt, 0, 0, 0};  // Gear's scaled values
    constexpr double c[5] = {19.0 / 120.0, 3.0 / 4.0, 1.0, 1.0 / 2.0, 1.0 / 12.0};
    // A collision lasts about pi / omega_0; a step that has not let go after ten times that has failed.
    const int steps = 20 + static_cast<int>(10 * std::numbers::pi * std::sqrt(mass / kn) / dt);
    for (int n = 0; n < steps; ++n) {
        if (integrator == Integrator::velocityVerlet) {
            const double half = rate + 0.5 * dt * a;
            overlap += dt * half;
            a = acceleration(overlap, half);
            rate = half + 0.5 * dt * a;
        } else if (integrator == Integrator::symplecticEuler) {
            rate += dt * a;
            overlap += dt * rate;
            a = acceleration(overlap, rate);
        } else {
            const double p[5] = {r[0] + r[1] + r[2] + r[3] + r[4], r[1] + 2 * r[2] + 3 * r[3] + 4 * r[4],
                                 r[2] + 3 * r[3] + 6 * r[4], r[3] + 4 * r[4], r[4]};
            const double delta = acceleration(p[0], p[1] / dt) * dt * dt / 2 - p[2];
            for (int k = 0; k < 5; ++k) r[k] = p[k] + c[k] * delta;
            overlap = r[0];
            rate = r[1] / dt;
        }
        if (overlap < 0 && rate < 0 && n > 0) return -rate;
    }
    return 1e30;  // never separated: count as unbounded
}

}  // namespace

double collisionEnergyBoundedTimeStep(Integrator integrator, double kn, double cn, double mass) {
    if (!(kn > 0)) return 1e30;
    const double scale = std::sqrt(mass / kn);
    // Past 1.2 times the linear limit the step itself grows: that limit governs, no need to look further.
    const double linear = integrator == Integrator::gear ? linearStableTimeStep(integrator, kn, cn, mass)
                                                         : analyzeCollision(kn, cn, mass).stableTimeStep;
    const double ceiling = 1.2 * linear / scale;
    constexpr int phases = 16;
    // A collision gains energy when it gives back more than 1 % above the kinetic energy it was brought
    // (e^2 > 1.01). Not e > 1: an elastic pair's stepped restitution is 1 + O(dt^2) of either sign with
    // the phase, so "no gain at all" would hold for no step and the search would never end.
    constexpr double gainedRestitution = 1.004987562112089;  // sqrt(1.01)
    auto gains = [&](double dt) {
        for (int k = 0; k < phases; ++k)
            if (steppedRestitution(integrator, kn, cn, mass, dt, (k + 0.5) / phases) > gainedRestitution) return true;
        return false;
    };
    // Up in steps of 2 % of 1/omega_0 to the first step that gains energy, then bisect (no further down
    // than 0.1 % of 1/omega_0: a stepped collision costs 1/h steps).
    double low = 0, high = 0;
    for (double h = 0.02; h < ceiling; h += 0.02) {
        if (gains(h * scale)) {
            high = h * scale;
            break;
        }
        low = h * scale;
    }
    if (high == 0) return ceiling * scale;
    if (low == 0) low = 0.001 * scale;
    for (int i = 0; i < 20; ++i) {
        const double mid = 0.5 * (low + high);
        (gains(mid) ? high : low) = mid;
    }
    return low;
}

}  // namespace furrow
