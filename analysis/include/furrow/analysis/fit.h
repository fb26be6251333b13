// furrow analysis — least-squares straight lines (Eigen), with the errors of their coefficients: the
// app's F-vs-M lines (the paper's Figs. 6 and 7), mu_eff through the origin, spectral slopes, drifts.
#pragma once

#include <cstdint>
#include <span>

namespace furrow {

/// y = slope x + intercept by least squares.
struct LineFit {
    double slope = 0, intercept = 0;
    double slopeError = 0;      ///< standard error of the slope from the residuals (0 for an exact fit or 2 points)
    double interceptError = 0;  ///< standard error of the intercept (0 through the origin)
    double rSquared = 0;        ///< 1 - RSS / sum (y - mean y)² (may be negative through the origin)
    double xLow = 0, xHigh = 0; ///< range of the fitted x
    int points = 0;
    bool throughOrigin = false;
    bool valid = false;         ///< enough points and a non-degenerate x spread
};

/// Fits the points i with use[i] != 0 (all if use is empty; non-finite points skipped). throughOrigin
/// forces intercept = 0. Valid from minPoints points on (2 draws the line through two points; errors
/// need one point more than coefficients). Solved by a QR decomposition of the design matrix.
LineFit fitLine(std::span<const double> x, std::span<const double> y, std::span<const std::uint8_t> use = {},
                bool throughOrigin = false, int minPoints = 3);

}  // namespace furrow
