// furrow analysis — local rheology of coarse-grained cells (see rheology.h).
#include "furrow/analysis/rheology.h"

#include <cmath>

#include <Eigen/Dense>

namespace furrow {

StressInvariants stressInvariants(double xx, double xy, double yx, double yy) {
    StressInvariants out;
    Eigen::Matrix2d sigma;
    sigma << xx, xy, yx, yy;
    if (!sigma.allFinite()) return out;
    const Eigen::Matrix2d symmetric = 0.5 * (sigma + sigma.transpose());
    // P = tr(sigma) / 2 (2D), the deviator s = sigma - P 1 and |tau| = sqrt(s:s / 2).
    out.pressure = 0.5 * symmetric.trace();
    const Eigen::Matrix2d deviator = symmetric - out.pressure * Eigen::Matrix2d::Identity();
    out.shearStress = std::sqrt(0.5 * deviator.cwiseProduct(deviator).sum());
    // The major principal axis (largest compression): eigenvector of the largest eigenvalue.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(symmetric);
    const Eigen::Vector2d major = solver.eigenvectors().col(1);  // eigenvalues in increasing order
    double angle = std::atan2(major(1), major(0));
    if (angle <= -M_PI / 2) angle += M_PI;
    if (angle > M_PI / 2) angle -= M_PI;
    out.principalAngle = angle;
    out.valid = out.pressure > 0 && std::isfinite(out.pressure);
    out.friction = out.valid ? out.shearStress / out.pressure : 0.0;
    return out;
}

double inertialNumber(double shearRate, double pressure, double grainDiameter, double grainDensity) {
    if (!(pressure > 0) || !(grainDensity > 0)) return 0.0;
    return std::fabs(shearRate) * grainDiameter / std::sqrt(pressure / grainDensity);
}

MuOfIFit fitMuOfI(std::span<const double> inertial, std::span<const double> friction) {
    MuOfIFit fit;
    fit.line = fitLine(inertial, friction);
    return fit;
}

}  // namespace furrow
