// furrow — the plot widget (see plot.h): the shared layout (furrow/plot/plot.h) drawn with ImDrawList.
#include "plot.h"

#include <algorithm>

namespace furrow::gui {

plot::Figure toFigure(const PlotOptions& options, std::span<const PlotSeries> series, std::span<const PlotLine> lines) {
    plot::Figure figure;
    figure.title = options.title, figure.xLabel = options.xLabel, figure.yLabel = options.yLabel;
    figure.logX = options.logX, figure.logY = options.logY, figure.includeZeroY = options.includeZeroY;
    figure.series.assign(series.begin(), series.end());
    figure.lines.assign(lines.begin(), lines.end());
    figure.legend = plot::LegendPlace::topRight;  // where the app's users expect it, frame after frame
    return figure;
}

plot::Theme imguiTheme() {
    plot::Theme theme;
    theme.background = 0;
    theme.frame = ImGui::GetColorU32(ImGuiCol_FrameBg);
    theme.grid = IM_COL32(255, 255, 255, 28);
    theme.axis = IM_COL32(200, 200, 200, 160);
    theme.text = ImGui::GetColorU32(ImGuiCol_Text);
    theme.legendBox = IM_COL32(20, 22, 28, 200);
    return theme;
}

void plot(const char* id, ImVec2 size, const plot::Figure& figure, std::vector<FillRect>* backgrounds) {
    ImGui::PushID(id);
    ImDrawList* draw = ImGui::GetWindowDrawList();
    const ImVec2 origin = ImGui::GetCursorScreenPos();
    const ImVec2 extent(std::max(size.x, 50.f), std::max(size.y, 50.f));
    ImGui::InvisibleButton("plot", extent);
    plot::TextMetrics metrics;
    metrics.lineHeight = ImGui::GetTextLineHeight();
    metrics.width = [](const std::string& text) { return ImGui::CalcTextSize(text.c_str()).x; };
    metrics.canRotate = false;
    const plot::Layout layout =
        plot::layoutFigure(figure, {{origin.x, origin.y}, {origin.x + size.x, origin.y + size.y}}, metrics, imguiTheme());
    auto vec = [](plot::Point p) { return ImVec2(p.x, p.y); };
    using Kind = plot::Primitive::Kind;
    int clips = 0;
    std::vector<ImVec2> points;
    for (const auto& p : layout.primitives) {
        switch (p.kind) {
            case Kind::line: draw->AddLine(vec(p.points[0]), vec(p.points[1]), p.color, p.thickness); break;
            case Kind::polyline:
                points.clear();
                for (const auto& q : p.points) points.push_back(vec(q));
                draw->AddPolyline(points.data(), static_cast<int>(points.size()), p.color, 0, p.thickness);
                break;
            case Kind::rect: draw->AddRect(vec(p.points[0]), vec(p.points[1]), p.color); break;
            case Kind::fillRect:
                if (p.background && backgrounds)
                    backgrounds->push_back({vec(p.points[0]), vec(p.points[1]), ImGui::ColorConvertU32ToFloat4(p.color)});
                else
                    draw->AddRectFilled(vec(p.points[0]), vec(p.points[1]), p.color);
                break;
            case Kind::fillConvex:
                points.clear();
                for (const auto& q : p.points) points.push_back(vec(q));
                draw->AddConvexPolyFilled(points.data(), static_cast<int>(points.size()), p.color);
                break;
            case Kind::text: draw->AddText(vec(p.points[0]), p.color, p.text.c_str()); break;
            case Kind::clip:
                draw->PushClipRect(vec(p.points[0]), vec(p.points[1]), true);
                ++clips;
                break;
            case Kind::unclip:
                if (clips > 0) draw->PopClipRect(), --clips;
                break;
        }
    }
    while (clips-- > 0) draw->PopClipRect();
    ImGui::PopID();
}

void plot(const char* id, ImVec2 size, const PlotOptions& options, std::span<const PlotSeries> series,
          std::span<const PlotLine> lines) {
    plot(id, size, toFigure(options, series, lines), options.backgrounds);
}

}  // namespace furrow::gui
