// furrow — the plot widget (see plot.h).
#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace furrow::gui {

std::vector<double> niceTicks(double low, double high, int target) {
    std::vector<double> ticks;
    if (!(high > low) || !std::isfinite(low) || !std::isfinite(high) || target < 1) return ticks;
    const double raw = (high - low) / target;
    const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
    const double fraction = raw / magnitude;
    const double step = (fraction < 1.5 ? 1 : fraction < 3.5 ? 2 : fraction < 7.5 ? 5 : 10) * magnitude;
    for (double t = std::ceil(low / step) * step; t <= high + 1e-9 * step; t += step)
        ticks.push_back(std::fabs(t) < 1e-12 * step ? 0.0 : t);
    return ticks;
}

std::string tickLabel(double value, double step) {
    char text[32];
    const double a = std::fabs(value);
    if (a != 0 && (a >= 1e5 || a < 1e-3)) {
        std::snprintf(text, sizeof text, "%.0e", value);
    } else {
        const int decimals = step >= 1 ? 0 : std::min(6, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
        std::snprintf(text, sizeof text, "%.*f", decimals, value);
    }
    return text;
}

namespace {
constexpr std::size_t kMaxPoints = 1500;

struct Range {
    double low = std::numeric_limits<double>::infinity(), high = -std::numeric_limits<double>::infinity();
    void add(double v) {
        if (!std::isfinite(v)) return;
        low = std::min(low, v);
        high = std::max(high, v);
    }
    /// A usable range: non-empty, padded by 5 %.
    void finish(bool includeZero) {
        if (includeZero) add(0.0);
        if (!(low <= high)) low = 0, high = 1;
        if (high - low < 1e-12 * std::max(1.0, std::fabs(high))) low -= 0.5, high += 0.5;
        const double pad = 0.05 * (high - low);
        low -= pad, high += pad;
    }
};

std::string powerLabel(double exponent) {
    char text[32];
    std::snprintf(text, sizeof text, "1e%g", exponent);
    return text;
}
}  // namespace

void plot(const char* id, ImVec2 size, const PlotOptions& options, std::span<const PlotSeries> series,
          std::span<const PlotLine> lines) {
    ImGui::PushID(id);
    ImDrawList* draw = ImGui::GetWindowDrawList();
    const ImVec2 origin = ImGui::GetCursorScreenPos();
    ImGui::InvisibleButton("plot", ImVec2(std::max(size.x, 50.f), std::max(size.y, 50.f)));
    const float fontHeight = ImGui::GetTextLineHeight();
    const ImU32 frame = ImGui::GetColorU32(ImGuiCol_FrameBg), text = ImGui::GetColorU32(ImGuiCol_Text);
    const ImU32 grid = IM_COL32(255, 255, 255, 28), axis = IM_COL32(200, 200, 200, 160);

    // Data range.
    Range xr, yr;
    for (const auto& s : series)
        for (std::size_t i = 0; i < s.count; ++i)
            if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
                xr.add(s.x[i]), yr.add(s.y[i]);
                if (s.xError) xr.add(s.x[i] - s.xError[i]), xr.add(s.x[i] + s.xError[i]);
                if (s.yError) yr.add(s.y[i] - s.yError[i]), yr.add(s.y[i] + s.yError[i]);
            }
    for (const auto& l : lines) yr.add(l.slope * l.x0 + l.intercept), yr.add(l.slope * l.x1 + l.intercept);
    xr.finish(false);
    yr.finish(options.includeZeroY);

    // Layout: title on top, y label and tick labels on the left, x ticks and label below.
    const float left = origin.x + fontHeight * 1.4f + ImGui::CalcTextSize("-0.000").x;
    const float top = origin.y + fontHeight * 1.5f;
    const float right = origin.x + size.x - 8.f;
    const float bottom = origin.y + size.y - fontHeight * 2.6f;
    if (right - left < 20 || bottom - top < 20) {
        ImGui::PopID();
        return;
    }
    if (options.backgrounds) {
        options.backgrounds->push_back({ImVec2(left, top), ImVec2(right, bottom), ImGui::ColorConvertU32ToFloat4(frame)});
    } else {
        draw->AddRectFilled(ImVec2(left, top), ImVec2(right, bottom), frame);
    }
    auto toX = [&](double x) { return left + static_cast<float>((x - xr.low) / (xr.high - xr.low)) * (right - left); };
    auto toY = [&](double y) { return bottom - static_cast<float>((y - yr.low) / (yr.high - yr.low)) * (bottom - top); };

    // Ticks, grid and labels.
    const auto xTicks = options.logX ? niceTicks(std::ceil(xr.low), std::floor(xr.high), 6) : niceTicks(xr.low, xr.high, 6);
    const auto yTicks = options.logY ? niceTicks(std::ceil(yr.low), std::floor(yr.high), 5) : niceTicks(yr.low, yr.high, 5);
    const double xStep = xTicks.size() > 1 ? xTicks[1] - xTicks[0] : 1, yStep = yTicks.size() > 1 ? yTicks[1] - yTicks[0] : 1;
    for (double t : xTicks) {
        if (options.logX && t != std::round(t)) continue;
        const float px = toX(t);
        draw->AddLine(ImVec2(px, top), ImVec2(px, bottom), grid);
        draw->AddLine(ImVec2(px, bottom), ImVec2(px, bottom + 4), axis);
        const std::string label = options.logX ? powerLabel(t) : tickLabel(t, xStep);
        const float w = ImGui::CalcTextSize(label.c_str()).x;
        draw->AddText(ImVec2(px - w / 2, bottom + 5), text, label.c_str());
    }
    for (double t : yTicks) {
        if (options.logY && t != std::round(t)) continue;
        const float py = toY(t);
        draw->AddLine(ImVec2(left, py), ImVec2(right, py), grid);
        draw->AddLine(ImVec2(left - 4, py), ImVec2(left, py), axis);
        const std::string label = options.logY ? powerLabel(t) : tickLabel(t, yStep);
        const ImVec2 ts = ImGui::CalcTextSize(label.c_str());
        draw->AddText(ImVec2(left - 6 - ts.x, py - ts.y / 2), text, label.c_str());
    }
    draw->AddRect(ImVec2(left, top), ImVec2(right, bottom), axis);
    const ImVec2 titleSize = ImGui::CalcTextSize(options.title.c_str());
    draw->AddText(ImVec2((left + right - titleSize.x) / 2, origin.y + 2), text, options.title.c_str());
    const ImVec2 xLabelSize = ImGui::CalcTextSize(options.xLabel.c_str());
    draw->AddText(ImVec2((left + right - xLabelSize.x) / 2, bottom + fontHeight + 8), text, options.xLabel.c_str());
    // The y label, written vertically one character per line would be unreadable: put it above the axis.
    draw->AddText(ImVec2(origin.x + 2, origin.y + 2), text, options.yLabel.c_str());

    // Data, clipped to the frame.
    draw->PushClipRect(ImVec2(left, top), ImVec2(right, bottom), true);
    std::vector<ImVec2> points;
    for (const auto& s : series) {
        if (s.style == PlotSeries::Style::points) {
            // At most ~kMaxPoints markers, evenly thinned: software GL pays for every one.
            const std::size_t every = std::max<std::size_t>(1, (s.count + kMaxPoints - 1) / kMaxPoints);
            for (std::size_t i = 0; i < s.count; i += every)
                if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
                    const ImVec2 p(toX(s.x[i]), toY(s.y[i]));
                    if (s.yError && std::isfinite(s.yError[i]))
                        draw->AddLine(ImVec2(p.x, toY(s.y[i] - s.yError[i])), ImVec2(p.x, toY(s.y[i] + s.yError[i])), s.color);
                    if (s.xError && std::isfinite(s.xError[i]))
                        draw->AddLine(ImVec2(toX(s.x[i] - s.xError[i]), p.y), ImVec2(toX(s.x[i] + s.xError[i]), p.y), s.color);
                    draw->AddRectFilled(ImVec2(p.x - s.size, p.y - s.size), ImVec2(p.x + s.size, p.y + s.size), s.color);
                }
            continue;
        }
        // Lines: break at NaNs; thin to about one vertex per pixel column.
        const float thin = std::max(1.f, static_cast<float>(s.count) / (2.f * (right - left)));
        points.clear();
        float next = 0;
        for (std::size_t i = 0; i < s.count; ++i) {
            if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
                if (points.size() > 1) draw->AddPolyline(points.data(), static_cast<int>(points.size()), s.color, 0, s.size);
                points.clear();
                continue;
            }
            if (static_cast<float>(i) + 0.5f < next && i + 1 != s.count) continue;
            next = static_cast<float>(i) + thin;
            points.emplace_back(toX(s.x[i]), toY(s.y[i]));
        }
        if (points.size() > 1) draw->AddPolyline(points.data(), static_cast<int>(points.size()), s.color, 0, s.size);
    }
    for (const auto& l : lines)
        draw->AddLine(ImVec2(toX(l.x0), toY(l.slope * l.x0 + l.intercept)), ImVec2(toX(l.x1), toY(l.slope * l.x1 + l.intercept)),
                      l.color, 2.f);
    draw->PopClipRect();

    // Legend, top right inside the frame.
    float ly = top + 4;
    float widest = 0;
    for (const auto& s : series) widest = std::max(widest, ImGui::CalcTextSize(s.label.c_str()).x);
    for (const auto& l : lines) widest = std::max(widest, ImGui::CalcTextSize(l.label.c_str()).x);
    const float lx = right - widest - 28;
    const std::size_t entries = series.size() + lines.size();
    if (entries > 0)
        draw->AddRectFilled(ImVec2(lx - 4, ly - 2), ImVec2(right - 2, ly + entries * fontHeight + 4), IM_COL32(20, 22, 28, 200));
    auto legend = [&](const std::string& label, ImU32 color) {
        draw->AddLine(ImVec2(lx, ly + fontHeight / 2), ImVec2(lx + 16, ly + fontHeight / 2), color, 3.f);
        draw->AddText(ImVec2(lx + 22, ly), text, label.c_str());
        ly += fontHeight;
    };
    for (const auto& s : series) legend(s.label, s.color);
    for (const auto& l : lines) legend(l.label, l.color);
    ImGui::PopID();
}

}  // namespace furrow::gui
