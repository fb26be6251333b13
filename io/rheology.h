// furrow — the local rheology of a run's coarse-grained fields (issue 9, beyond the paper): per cell the
// pressure, the shear stress, mu = |tau| / P and the inertial number I (furrow/analysis/rheology.h),
// written as rheology.csv beside fields.csv, and the "flowing" cells a mu(I) figure pools.
//
//   writeRheologyCsv(fields, polydispersity, "run/rheology.csv");
//   RheologyCells cells = flowingCells("run/fields.csv", RheologyThresholds{}, polydispersity);
#pragma once

#include <string>
#include <vector>

#include "furrow/analysis/shear_band.h"
#include "furrow/coarse_grain.h"

namespace furrow {

/// Which cells flow: dense enough to be a granular solid-liquid (not the dilute surface), sheared, and
/// under a pressure above about one grain layer's weight (so that mu is not noise over a vanishing P).
struct RheologyThresholds {
    double minPacking = 0.6;     ///< phi (dimensionless)
    double minShearRate = 0.1;   ///< (unit: sqrt(g/d))
    double minPressure = 1.0;    ///< (unit: m̄ g / d)
    /// "flowing cells: phi >= 0.6, shear rate >= 0.1 sqrt(g/d), P >= 1 m g/d"
    std::string describe() const;
};

/// The flowing cells' values (parallel arrays).
struct RheologyCells {
    std::vector<double> x, y, inertialNumber, friction, pressure;
};

/// Reads a fields.csv (columns phi, shear_rate, sigma_xx, sigma_xy, sigma_yy) and returns its flowing
/// cells; the grain density rho_p is that of the bed's polydispersity (furrow::materialDensity), d = 1.
/// Empty if the file is missing or lacks a column.
RheologyCells flowingCells(const std::string& fieldsCsv, const RheologyThresholds& thresholds, double polydispersity);

/// rheology.csv: x, y, phi, shear_rate, pressure, shear_stress, local_friction, inertial_number,
/// principal_angle, flowing (1 if the cell passes the thresholds), one row per cell (x fastest).
/// Throws FieldFileError if the file cannot be written.
void writeRheologyCsv(const CoarseGrainFields& fields, double polydispersity, const RheologyThresholds& thresholds,
                      const std::string& path);

/// The shear band under the mound (furrow/analysis/shear_band.h) of fields in the plow frame, for a
/// blade moving at plowSpeed; an empty band (no columns) for fields in the lab frame.
ShearBand fieldsShearBand(const CoarseGrainFields& fields, double plowSpeed);

/// shear_band.csv: x, surface, carried_top, upper, centre, lower, width, valid (one row per column; the
/// crossings of the carried fraction c = 0.9, 0.5, 0.1, empty where a column has none). Throws
/// FieldFileError if the file cannot be written.
void writeShearBandCsv(const ShearBand& band, const std::string& path);

}  // namespace furrow
