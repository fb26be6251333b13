// furrow — the app's plot widget: the ImGui back end of the shared figure library (plot/include/furrow/plot/plot.h,
// whose layout also feeds the headless PNG rasterizer), drawn with ImDrawList (ImPlot is not packaged for Debian).
//
//   furrow::gui::PlotSeries lift{"lift F_L", time.data(), lift.data(), time.size(), IM_COL32(255, 170, 60, 255)};
//   furrow::gui::plot("##forces", {400, 250}, {"Forces", "t [sqrt(d/g)]", "F [m g]"}, {&lift, 1});
//   // the same plot as a PNG file (headless, no GL):
//   furrow::plot::writePng("forces.png", furrow::plot::render(furrow::gui::toFigure(options, series, lines), 1280, 860));
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <imgui.h>

#include "furrow/plot/plot.h"

namespace furrow::gui {

/// One data series (furrow::plot::Series: label, x, y, count, color, style, size, xError, yError, marker).
using PlotSeries = plot::Series;
/// A straight line y = slope x + intercept over [x0, x1] (furrow::plot::Line).
using PlotLine = plot::Line;
using plot::niceTicks;
using plot::tickLabel;

/// A rectangle of the window to fill before ImGui draws (screen coordinates); color's alpha is to be
/// blended over the window's background, as ImGui would have drawn it.
struct FillRect {
    ImVec2 min, max;
    ImVec4 color;
};

struct PlotOptions {
    std::string title, xLabel, yLabel;
    bool logX = false, logY = false;  ///< the data are log10 values: ticks are labelled 1e<k>
    bool includeZeroY = false;        ///< the y range reaches 0
    /// If set, the frame's background is added here instead of drawn (the app clears these rectangles
    /// with GL before ImGui draws: on a software rasterizer a clear is far cheaper than a blended fill).
    std::vector<FillRect>* backgrounds = nullptr;
};

/// The figure these options, series and lines describe (for the PNG back end, furrow/plot/raster.h).
plot::Figure toFigure(const PlotOptions& options, std::span<const PlotSeries> series, std::span<const PlotLine> lines = {});

/// Draws the plot in the current window at the cursor and advances the cursor by size.
void plot(const char* id, ImVec2 size, const PlotOptions& options, std::span<const PlotSeries> series,
          std::span<const PlotLine> lines = {});
/// Draws a figure in the current window at the cursor (frame background into backgrounds if given).
void plot(const char* id, ImVec2 size, const plot::Figure& figure, std::vector<FillRect>* backgrounds = nullptr);

/// The app's colours for the plot furniture (from the ImGui style: frame, text).
plot::Theme imguiTheme();

}  // namespace furrow::gui
