// furrow — what the app's plots derive from the sample history: least-squares lines over the
// steady-state samples (lift and drag against plowed mass, the paper's Fig. 4; drag against lift + M g,
// whose slope through the origin is the effective friction mu_eff = F_D / (F_L + M g)).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace furrow::gui {

/// y = slope x + intercept by least squares.
struct LineFit {
    double slope = 0, intercept = 0;
    double xLow = 0, xHigh = 0;  ///< range of the fitted x
    int points = 0;
    bool valid = false;          ///< at least 3 points and a non-degenerate x spread
};

/// Fits the points i with use[i] != 0 (all if use is empty). throughOrigin forces intercept = 0.
/// Valid from minPoints points on (2 draws the line through two steady points).
LineFit fitLine(std::span<const double> x, std::span<const double> y, std::span<const std::uint8_t> use,
                bool throughOrigin = false, int minPoints = 3);

/// The steady state of one setting visited: time averages over its samples at depth, after the
/// first `transient` fraction of them (the mound adjusting to the new setting).
struct SteadyPoint {
    int setting = 0;                 ///< index into the history's settings
    int samples = 0;                 ///< samples averaged
    double mass = 0, lift = 0, drag = 0;                ///< means: M (unit: m̄), F_L, F_D (unit: m̄ g)
    double massError = 0, liftError = 0, dragError = 0; ///< standard deviations of the samples
};

/// One point per setting with at least minSamples steady samples, in the order visited.
std::vector<SteadyPoint> steadyPoints(std::span<const std::int32_t> setting, std::span<const std::uint8_t> atDepth,
                                      std::span<const double> mass, std::span<const double> lift,
                                      std::span<const double> drag, double transient = 0.5, int minSamples = 20);

/// Steady-state samples: the plow at its depth, the first `transient` fraction of those dropped.
std::vector<std::uint8_t> steadyMask(std::span<const std::uint8_t> atDepth, double transient = 0.2);

}  // namespace furrow::gui
