// furrow plot — one description of a 2D data plot and one layout of it (ranges, 1-2-5 ticks, tick
// labels, axis labels, title, legend, error bars, fitted lines, log10 axes), drawn by two back ends:
// the app's ImGui widget (app/gui/plot.h, ImDrawList) and a CPU rasterizer that writes PNG files
// headless, without GL (furrow/plot/raster.h). No ImGui, GL or window code in this library.
//
// Usage (headless):
//
//   #include "furrow/plot/plot.h"
//   #include "furrow/plot/raster.h"
//   std::vector<double> mass = {...}, drag = {...}, dragError = {...};
//   furrow::plot::Figure figure;
//   figure.title = "Fig. 6: drag against plowed mass";
//   figure.xLabel = "plowed mass M [m]";
//   figure.yLabel = "F_D [m g]";
//   furrow::plot::Series points{"v = 4", mass.data(), drag.data(), mass.size(), furrow::plot::palette(0),
//                               furrow::plot::Series::Style::points, 4.f};
//   points.yError = dragError.data();
//   figure.series.push_back(points);
//   const furrow::LineFit fit = furrow::fitLine(mass, drag);               // furrow/analysis/fit.h
//   figure.lines.push_back(furrow::plot::fittedLine("v = 4", fit, furrow::plot::palette(0)));  // "slope, R2" in the legend
//   furrow::plot::writePng("fig6.png", furrow::plot::render(figure, 1280, 860));  // throws PlotError
//   // the same data as CSV beside it: furrow::plot::figureCsv(figure)
//
// In the app: furrow::gui::plot("##id", size, figure) (app/gui/plot.h) lays out the same Figure with
// ImGui's font and draws it into the window. Series hold pointers (the caller keeps the data alive
// while the figure is drawn), so the app builds a Figure every frame without copying its history.
//
// Log axes: give log10 of the data and set logX / logY; ticks are labelled 1e<k>, with minor ticks
// at 2..9 times each power of ten; a range with fewer than two powers inside is labelled at 1, 2 and 5
// times the powers (2e-3), or finer, so every log axis has at least two labelled ticks. Colours are RGBA packed as Dear ImGui's IM_COL32 (red in the low byte).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "furrow/analysis/fit.h"

namespace furrow::plot {

/// RGBA, red in the low byte (the packing of IM_COL32).
using Color = std::uint32_t;
constexpr Color rgba(unsigned r, unsigned g, unsigned b, unsigned a = 255) {
    return static_cast<Color>((r & 255u) | (g & 255u) << 8 | (b & 255u) << 16 | (a & 255u) << 24);
}
/// A colour of a qualitative palette for series k (cycles after 8; distinct on light and dark backgrounds).
Color palette(std::size_t k);

/// Error thrown when a figure cannot be written (with the path and the reason).
class PlotError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// One data series; x and y hold count values (non-finite points are skipped). Not owning.
struct Series {
    std::string label;  ///< legend entry; empty: none
    const double* x = nullptr;
    const double* y = nullptr;
    std::size_t count = 0;
    Color color = rgba(255, 255, 255);
    enum class Style { line, points } style = Style::line;
    float size = 1.5f;  ///< line thickness or marker half-size (pixels)
    const double* xError = nullptr;  ///< points: half-widths of horizontal error bars (count values), or none
    const double* yError = nullptr;  ///< points: half-heights of vertical error bars (count values), or none
    enum class Marker { square, circle, diamond, triangle } marker = Marker::square;  ///< points: the marker's shape
};

/// A straight line y = slope x + intercept drawn over [x0, x1] (a fit), with its legend entry.
struct Line {
    std::string label;
    double slope = 0, intercept = 0, x0 = 0, x1 = 1;
    Color color = rgba(255, 255, 255);
    float thickness = 2.f;  ///< (pixels)
    bool dashed = false;
    double slopeError = -1, interceptError = -1, rSquared = -2;  ///< a fit's statistics (negative: not a fit), for the CSV
    int points = 0;         ///< points fitted (0: not a fit)
    /// If set, the legend draws this marker on the line's sample (one entry for a series and its fit:
    /// give the series an empty label and the line the series' marker).
    std::optional<Series::Marker> legendMarker = std::nullopt;
    float legendMarkerSize = 5.f;  ///< (pixels)
};

/// The fitted line over the fit's x range, labelled "NAME: slope S +- E, R2 = R" (with the intercept
/// unless the fit goes through the origin), carrying the fit's statistics. Check fit.valid first.
Line fittedLine(const std::string& name, const LineFit& fit, Color color);

enum class LegendPlace { automatic, topLeft, topRight, bottomLeft, bottomRight, none };

/// What to draw: the series, the lines and the axes' words.
struct Figure {
    std::string title, xLabel, yLabel;  ///< axis labels with their units, e.g. "F_D [m g]"
    std::vector<Series> series;
    std::vector<Line> lines;
    std::vector<std::string> notes;     ///< extra lines of text under the legend (e.g. "mu_eff = 0.41 +- 0.03")
    bool logX = false, logY = false;    ///< the data are log10 values: ticks are labelled 1e<k> (or m e<k>)
    bool includeZeroX = false, includeZeroY = false;  ///< the range reaches 0
    std::optional<std::pair<double, double>> xRange, yRange;  ///< fixed ranges instead of the data's (padded) ones
    LegendPlace legend = LegendPlace::automatic;  ///< automatic: the emptiest corner, or above the frame if every corner hides data
};

/// Tick positions at 1, 2 or 5 times a power of ten inside [low, high], about target of them.
std::vector<double> niceTicks(double low, double high, int target);
/// A short label for a tick value (step = tick spacing, for the number of decimals).
std::string tickLabel(double value, double step);

// ---- the layout: pixels and draw primitives, for either back end -------------------------------

struct Point {
    float x = 0, y = 0;
};
struct Rect {
    Point min, max;
};

/// One thing to draw, in pixels (y down). The back ends turn these into ImDrawList calls or pixels.
struct Primitive {
    enum class Kind {
        line,        ///< points[0] to points[1], thickness
        polyline,    ///< open polyline through points, thickness
        rect,        ///< outline of points[0]..points[1], thickness
        fillRect,    ///< filled points[0]..points[1]
        fillConvex,  ///< filled convex polygon through points (markers)
        text,        ///< text with its top-left corner at points[0] (rotated: reads bottom to top, top-left of the turned box)
        clip,        ///< clip the following primitives to points[0]..points[1]
        unclip       ///< end the clip
    } kind = Kind::line;
    std::vector<Point> points;
    Color color = 0;
    float thickness = 1.f;
    std::string text;
    bool rotated = false;     ///< text: turned 90 degrees counter-clockwise
    bool background = false;  ///< fillRect: the plot frame's fill (the app may clear it with GL instead)
};

/// How big text is for the back end that will draw it.
struct TextMetrics {
    float lineHeight = 10.f;                        ///< (pixels)
    std::function<float(const std::string&)> width; ///< width of a one-line text (pixels)
    bool canRotate = false;                         ///< the back end draws rotated text (the y label along the axis)
};

/// Colours of the plot's furniture.
struct Theme {
    Color background = 0;  ///< the whole area (alpha 0: not drawn)
    Color frame = rgba(255, 255, 255);
    Color grid = rgba(0, 0, 0, 30);
    Color axis = rgba(60, 60, 60);
    Color text = rgba(20, 20, 20);
    Color legendBox = rgba(255, 255, 255, 220);
};
/// Black on white, for PNG files.
Theme paperTheme();

/// A figure laid out in an area: the frame, the data-to-pixel map and the primitives in drawing order.
struct Layout {
    Rect frame;                       ///< the data area (pixels)
    double xLow = 0, xHigh = 1, yLow = 0, yHigh = 1;  ///< the data range the frame shows
    std::vector<Primitive> primitives;
    bool valid = false;               ///< false if the area is too small for a frame
    std::size_t legendCovers = 0;     ///< data marks under an automatic legend inside the frame (0: none hidden)
    float toX(double x) const { return frame.min.x + static_cast<float>((x - xLow) / (xHigh - xLow)) * (frame.max.x - frame.min.x); }
    float toY(double y) const { return frame.max.y - static_cast<float>((y - yLow) / (yHigh - yLow)) * (frame.max.y - frame.min.y); }
};

/// Lays out the figure in area with the back end's text metrics and the theme's colours.
Layout layoutFigure(const Figure& figure, Rect area, const TextMetrics& metrics, const Theme& theme);

/// The figure's data as CSV, long format, header
///   kind,label,x,y,x_error,y_error,slope,slope_error,intercept,intercept_error,r_squared,fit_points,x0,x1
/// one row per finite point of a series (kind "point", or "curve" for a line series; log axes as log10
/// values, as drawn) and one per line (kind "line"; fit statistics empty if not a fit).
std::string figureCsv(const Figure& figure);

}  // namespace furrow::plot
