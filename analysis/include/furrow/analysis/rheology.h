// furrow analysis — the local rheology of a coarse-grained cell (beyond the paper, issue 9): from the
// 2x2 stress tensor sigma (compression positive) the pressure P = tr(sigma) / 2, the shear stress
// |tau| = sqrt(s:s / 2) of the deviator s = sigma - P 1 (half the difference of the principal stresses),
// the local friction mu = |tau| / P, and the inertial number I = shearRate d / sqrt(P / rho_p) (GDR MiDi
// 2004; da Cruz et al. 2005); and the fit mu = mu_s + b I over a set of cells (the linear form of the
// mu(I) law at small I). Eigen does the tensor algebra (symmetric part, eigenvalues).
#pragma once

#include <span>
#include <string>

#include "furrow/analysis/fit.h"

namespace furrow {

/// The invariants of one cell's stress.
struct StressInvariants {
    double pressure = 0;         ///< P = (sigma_1 + sigma_2) / 2 (unit: the stress's, m̄ g / d)
    double shearStress = 0;      ///< |tau| = (sigma_1 - sigma_2) / 2 >= 0 (unit: the stress's)
    double friction = 0;         ///< mu = |tau| / P (dimensionless; 0 if P <= 0)
    double principalAngle = 0;   ///< angle of the major principal axis from x (unit: radians, in (-pi/2, pi/2])
    bool valid = false;          ///< P > 0 and finite
};
/// Of sigma = [[xx, xy], [yx, yy]]; an asymmetric sigma is first symmetrized (its antisymmetric part is a
/// couple stress, not a shear stress).
StressInvariants stressInvariants(double xx, double xy, double yx, double yy);

/// I = shearRate d / sqrt(P / rho_p) (dimensionless; 0 if P <= 0). shearRate in sqrt(g/d), d in d,
/// pressure in m̄ g / d (2D stress), grainDensity rho_p in m̄ / d^2.
double inertialNumber(double shearRate, double pressure, double grainDiameter, double grainDensity);

/// mu = mu_s + b I by least squares (fitLine): muS is the intercept, b the slope, with their errors.
struct MuOfIFit {
    LineFit line;  ///< slope b, intercept mu_s, their errors, R², points
    double muS() const { return line.intercept; }
    double b() const { return line.slope; }
};
MuOfIFit fitMuOfI(std::span<const double> inertialNumber, std::span<const double> friction);

}  // namespace furrow
