// furrow analysis — least-squares lines (see fit.h).
#include "furrow/analysis/fit.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

namespace furrow {

LineFit fitLine(std::span<const double> x, std::span<const double> y, std::span<const std::uint8_t> use,
                bool throughOrigin, int minPoints) {
    LineFit fit;
    fit.throughOrigin = throughOrigin;
    const std::size_t n = std::min(x.size(), y.size());
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < n; ++i) {
        if (!use.empty() && (i >= use.size() || !use[i])) continue;
        if (!std::isfinite(x[i]) || !std::isfinite(y[i])) continue;
        rows.push_back(i);
    }
    fit.points = static_cast<int>(rows.size());
    if (fit.points < std::max(2, minPoints)) return fit;
    const int p = throughOrigin ? 1 : 2;
    const auto m = static_cast<Eigen::Index>(rows.size());
    Eigen::MatrixXd design(m, p);
    Eigen::VectorXd target(m);
    fit.xLow = 1e300, fit.xHigh = -1e300;
    double scale = 0;
    for (Eigen::Index r = 0; r < m; ++r) {
        const double xi = x[rows[static_cast<std::size_t>(r)]];
        design(r, 0) = xi;
        if (!throughOrigin) design(r, 1) = 1.0;
        target(r) = y[rows[static_cast<std::size_t>(r)]];
        fit.xLow = std::min(fit.xLow, xi), fit.xHigh = std::max(fit.xHigh, xi);
        scale = std::max(scale, std::fabs(xi));
    }
    // A degenerate x spread (all x equal, or all zero through the origin) has no line.
    if (throughOrigin ? !(scale > 0) : !(fit.xHigh - fit.xLow > 1e-12 * std::max(1.0, scale))) return fit;
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(design);
    if (qr.rank() < p) return fit;
    const Eigen::VectorXd beta = qr.solve(target);
    fit.slope = beta(0);
    fit.intercept = throughOrigin ? 0.0 : beta(1);
    const Eigen::VectorXd residual = target - design * beta;
    const double rss = residual.squaredNorm();
    const double meanY = target.mean();
    const double tss = (target.array() - meanY).square().sum();
    fit.rSquared = tss > 0 ? 1 - rss / tss : (rss == 0 ? 1.0 : 0.0);
    if (m > p) {
        // Covariance of the coefficients: s² (XᵀX)⁻¹ with s² = RSS / (n - p).
        const double s2 = rss / static_cast<double>(m - p);
        const Eigen::MatrixXd covariance = s2 * (design.transpose() * design).inverse();
        fit.slopeError = std::sqrt(std::max(0.0, covariance(0, 0)));
        if (!throughOrigin) fit.interceptError = std::sqrt(std::max(0.0, covariance(1, 1)));
    }
    fit.valid = std::isfinite(fit.slope) && std::isfinite(fit.intercept);
    return fit;
}

}  // namespace furrow
