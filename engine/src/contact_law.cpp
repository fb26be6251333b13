// furrow — analytic pair collision and the eta-from-restitution inversion.
#include "furrow/contact_law.h"

#include "pair_law.h"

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
    return materialDensity(polydispersity) * std::numbers::pi * radius * radius;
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
