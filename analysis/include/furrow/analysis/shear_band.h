// furrow analysis — the shear band under a plowed mound (the paper's Fig. 8: a band from the blade's tip
// to the toe of the slip face separates the mound, carried with the blade, from the bed at rest).
// From time-averaged velocities in the plow frame on a grid, per column of cells, the carried fraction
//   c(y) = (V_x(y) + v) / v          (1: moves with the blade; 0: at rest in the lab)
// read from the surface down: the band's centre is where c crosses 1/2, its width the distance between
// the crossings of 0.9 and 0.1 (linear interpolation between cell centres). A column counts when its
// top is carried (c >= 1/2 at the surface) and the profile reaches c <= 0.1 below.
//
// The width is measured through the coarse-graining kernel: a step in c smoothed by a Gaussian of
// standard deviation w reads as 2.563 w wide (kernelWidthFloor), so a band is sharp when its width
// comes near that floor.
//
//   furrow::ShearBand band = furrow::shearBand(grid, velocityX, packing, plowSpeed);
//   if (band.valid()) std::printf("%g +- %g d\n", band.meanWidth, band.widthError);
#pragma once

#include <limits>
#include <span>
#include <vector>

#include "furrow/analysis/fit.h"

namespace furrow {

/// A regular grid of cell centres: x(i) = originX + (i + ½) cellSize, y(j) likewise; arrays indexed
/// j * nx + i (as CoarseGrainFields).
struct BandGrid {
    double originX = 0, originY = 0, cellSize = 0.5;
    int nx = 0, ny = 0;
    double x(int i) const { return originX + (i + 0.5) * cellSize; }
    double y(int j) const { return originY + (j + 0.5) * cellSize; }
};

/// One column's profile of the carried fraction (NaN where a column has no such value).
struct ShearBandColumn {
    static constexpr double none = std::numeric_limits<double>::quiet_NaN();
    double x = 0;               ///< column centre in the plow frame (unit: d)
    double surface = none;      ///< y of the top cell with material (packing fraction >= the threshold) (unit: d)
    double carriedTop = none;   ///< c at the surface cell
    double upper = none;        ///< y where c falls through 0.9 (unit: d)
    double centre = none;       ///< y where c falls through 0.5 (unit: d)
    double lower = none;        ///< y where c falls through 0.1 (unit: d)
    double width = none;        ///< upper - lower (unit: d)
    bool valid = false;      ///< carried at the top and all three crossings found
};

/// The band over every column.
struct ShearBand {
    std::vector<ShearBandColumn> columns;  ///< every column of the grid, valid or not
    int validColumns = 0;
    double meanWidth = 0;      ///< mean of the valid columns' widths (unit: d)
    double widthSpread = 0;    ///< their standard deviation (unit: d)
    double widthError = 0;     ///< standard error of the mean (columns are not independent: a lower bound)
    double minWidth = 0, maxWidth = 0;
    double xLow = 0, xHigh = 0;  ///< range of the valid columns (unit: d)
    LineFit centreLine;        ///< centre y against x over the valid columns: the band's slope
    bool valid() const { return validColumns > 0; }
};

/// packing: a cell holds material when its packing fraction is at least minPacking (0.3 by default: a
/// loose flowing layer still counts, the air above the surface does not). plowSpeed is the blade's signed
/// horizontal speed v != 0 (unit: sqrt(g d)); c = (V_x + v) / v holds for either direction.
ShearBand shearBand(const BandGrid& grid, std::span<const double> velocityX, std::span<const double> packing,
                    double plowSpeed, double minPacking = 0.3);

/// The 10-90 % width of a sharp step seen through a Gaussian kernel of standard deviation w:
/// 2 * 0.9062 * sqrt(2) w = 2.563 w (0.9062 = erf^-1(0.8)).
double kernelWidthFloor(double gaussianWidth);

}  // namespace furrow
