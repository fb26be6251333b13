// furrow — a small line/scatter plot widget drawn with ImDrawList (ImPlot is not packaged for Debian):
// a framed area with axes, 1-2-5 ticks, tick labels, axis labels, a title and a legend.
//
//   furrow::gui::PlotSeries lift{"lift F_L", time.data(), lift.data(), time.size(), IM_COL32(255, 170, 60, 255)};
//   furrow::gui::plot("##forces", {400, 250}, {"Forces", "t [sqrt(d/g)]", "F [m g]"}, {&lift, 1});
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <imgui.h>

namespace furrow::gui {

/// One data series; x and y hold count values (NaNs are skipped).
struct PlotSeries {
    std::string label;
    const double* x = nullptr;
    const double* y = nullptr;
    std::size_t count = 0;
    ImU32 color = IM_COL32(255, 255, 255, 255);
    enum class Style { line, points } style = Style::line;
    float size = 1.5f;  ///< line thickness or point half-size (pixels)
    const double* xError = nullptr;  ///< points: half-widths of horizontal error bars (count values), or none
    const double* yError = nullptr;  ///< points: half-heights of vertical error bars (count values), or none
};

/// A straight line y = slope x + intercept drawn over [x0, x1] (a fit), with its legend entry.
struct PlotLine {
    std::string label;
    double slope = 0, intercept = 0, x0 = 0, x1 = 1;
    ImU32 color = IM_COL32(255, 255, 255, 255);
};

/// A rectangle of the window to fill before ImGui draws (screen coordinates); color's alpha is to be
/// blended over the window's background, as ImGui would have drawn it.
struct FillRect {
    ImVec2 min, max;
    ImVec4 color;
};

struct PlotOptions {
    std::string title, xLabel, yLabel;
    bool logX = false, logY = false;  ///< the data are log10 values: ticks are labelled 10^k
    bool includeZeroY = false;        ///< the y range reaches 0
    /// If set, the frame's background is added here instead of drawn (the app clears these rectangles
    /// with GL before ImGui draws: on a software rasterizer a clear is far cheaper than a blended fill).
    std::vector<FillRect>* backgrounds = nullptr;
};

/// Draws the plot in the current window at the cursor and advances the cursor by size.
void plot(const char* id, ImVec2 size, const PlotOptions& options, std::span<const PlotSeries> series,
          std::span<const PlotLine> lines = {});

/// Tick positions at 1, 2 or 5 times a power of ten inside [low, high], about target of them.
std::vector<double> niceTicks(double low, double high, int target);
/// A short label for a tick value (step = tick spacing, for the number of decimals).
std::string tickLabel(double value, double step);

}  // namespace furrow::gui
