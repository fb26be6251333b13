// furrow analysis — the effective friction mu_eff = F_D / (F_L + M g) (paper, Sec. IV: one mu_eff for
// every angle, speed and depth), by two named estimators:
//   ratio of means     <F_D> / (<F_L> + g <M>) over one steady window, error from block means (summary.json);
//   through the origin the slope of F_D against F_L + M g fitted through (0, 0) over several points (the
//                      app's steady settings, a sweep's runs), error from the fit's residuals.
#pragma once

#include <span>

namespace furrow {

struct EffectiveFriction {
    double value = 0;
    double error = 0;   ///< standard error (unit: none)
    int points = 0;     ///< blocks (ratio of means) or points (through the origin)
    bool valid = false;
};

/// Ratio of means over the rows given, with the error of the ratio from blocks consecutive block means
/// (first-order propagation with the covariance of the block means of F_D and F_L + M g).
EffectiveFriction frictionRatioOfMeans(std::span<const double> lift, std::span<const double> drag,
                                       std::span<const double> mass, double gravity, int blocks);

/// Slope through the origin of drag against load = F_L + M g.
EffectiveFriction frictionThroughOrigin(std::span<const double> load, std::span<const double> drag);

}  // namespace furrow
