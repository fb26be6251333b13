// furrow analysis — the shear band under a plowed mound (see shear_band.h).
#include "furrow/analysis/shear_band.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace furrow {

namespace {

/// y where c, read from row `from` downwards, first falls through `level` (linear between centres);
/// NaN if it never does.
double fallThrough(const BandGrid& grid, const std::vector<double>& c, int from, double level) {
    for (int j = from; j > 0; --j) {
        const double above = c[static_cast<size_t>(j)], below = c[static_cast<size_t>(j - 1)];
        if (above >= level && below < level) {
            const double s = (above - level) / (above - below);
            return grid.y(j) - s * grid.cellSize;
        }
    }
    return std::nan("");
}

}  // namespace

ShearBand shearBand(const BandGrid& grid, std::span<const double> velocityX, std::span<const double> packing,
                    double plowSpeed, double minPacking) {
    const size_t cells = static_cast<size_t>(grid.nx) * static_cast<size_t>(grid.ny);
    if (grid.nx <= 0 || grid.ny <= 0 || !(grid.cellSize > 0))
        throw std::invalid_argument("shearBand: the grid needs nx, ny >= 1 and a positive cell size");
    if (velocityX.size() != cells || packing.size() != cells)
        throw std::invalid_argument("shearBand: the velocity and packing arrays must have nx * ny entries");
    if (!std::isfinite(plowSpeed) || plowSpeed == 0.0) throw std::invalid_argument("shearBand: the plow speed must be finite and not 0");

    ShearBand band;
    std::vector<double> carried(static_cast<size_t>(grid.ny));
    std::vector<double> widths, xs, centres;
    for (int i = 0; i < grid.nx; ++i) {
        ShearBandColumn column;
        column.x = grid.x(i);
        // The surface: the top cell that holds material; below it, a column is one profile (a cell of
        // air inside the bed would break it, so the profile stops at the first one).
        int top = -1;
        for (int j = grid.ny - 1; j >= 0; --j)
            if (packing[static_cast<size_t>(j) * static_cast<size_t>(grid.nx) + static_cast<size_t>(i)] >= minPacking) {
                top = j;
                break;
            }
        if (top < 1) {
            band.columns.push_back(column);
            continue;
        }
        int bottom = top;
        while (bottom > 0 && packing[static_cast<size_t>(bottom - 1) * static_cast<size_t>(grid.nx) + static_cast<size_t>(i)] >= minPacking)
            --bottom;
        for (int j = 0; j < grid.ny; ++j) {
            const double vx = velocityX[static_cast<size_t>(j) * static_cast<size_t>(grid.nx) + static_cast<size_t>(i)];
            carried[static_cast<size_t>(j)] = j < bottom ? std::nan("") : (vx + plowSpeed) / plowSpeed;
        }
        column.surface = grid.y(top);
        column.carriedTop = carried[static_cast<size_t>(top)];
        if (column.carriedTop >= 0.5 && std::isfinite(column.carriedTop)) {
            column.upper = fallThrough(grid, carried, top, 0.9);
            column.centre = fallThrough(grid, carried, top, 0.5);
            column.lower = fallThrough(grid, carried, top, 0.1);
            // A top that is carried but below 0.9 has no upper crossing: the band starts at the surface.
            if (std::isnan(column.upper) && column.carriedTop < 0.9) column.upper = column.surface;
            column.valid = std::isfinite(column.upper) && std::isfinite(column.centre) && std::isfinite(column.lower);
            if (column.valid) {
                column.width = column.upper - column.lower;
                widths.push_back(column.width);
                xs.push_back(column.x);
                centres.push_back(column.centre);
            }
        }
        band.columns.push_back(column);
    }
    band.validColumns = static_cast<int>(widths.size());
    if (band.valid()) {
        const double n = static_cast<double>(widths.size());
        double sum = 0, squares = 0;
        for (double w : widths) sum += w;
        band.meanWidth = sum / n;
        for (double w : widths) squares += (w - band.meanWidth) * (w - band.meanWidth);
        band.widthSpread = widths.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
        band.widthError = band.widthSpread / std::sqrt(n);
        band.minWidth = *std::min_element(widths.begin(), widths.end());
        band.maxWidth = *std::max_element(widths.begin(), widths.end());
        band.xLow = xs.front();
        band.xHigh = xs.back();
        band.centreLine = fitLine(xs, centres);
    }
    return band;
}

double kernelWidthFloor(double gaussianWidth) { return 2.0 * 0.9061938024368232 * std::sqrt(2.0) * gaussianWidth; }

}  // namespace furrow
