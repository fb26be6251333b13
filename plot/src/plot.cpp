// furrow plot — the layout of a figure (see plot.h): ranges, ticks, labels, data, legend.
#include "furrow/plot/plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace furrow::plot {

Color palette(std::size_t k) {
    // Okabe-Ito-like colours, readable on white and on the app's dark frame.
    static constexpr std::array<Color, 8> colors = {rgba(0, 114, 178), rgba(230, 159, 0), rgba(0, 158, 115), rgba(204, 121, 167),
                                                    rgba(86, 180, 233), rgba(213, 94, 0), rgba(120, 120, 120), rgba(190, 170, 40)};
    return colors[k % colors.size()];
}

Theme paperTheme() {
    Theme theme;
    theme.background = rgba(255, 255, 255);
    theme.frame = rgba(255, 255, 255);
    return theme;
}

std::vector<double> niceTicks(double low, double high, int target) {
    std::vector<double> ticks;
    if (!(high > low) || !std::isfinite(low) || !std::isfinite(high) || target < 1) return ticks;
    const double raw = (high - low) / target;
    const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
    const double fraction = raw / magnitude;
    const double step = (fraction < 1.5 ? 1 : fraction < 3.5 ? 2 : fraction < 7.5 ? 5 : 10) * magnitude;
    // Whole multiples of the step (no accumulated rounding from repeated additions).
    for (double k = std::ceil(low / step - 1e-9); k * step <= high + 1e-9 * step; k += 1) ticks.push_back(k == 0 ? 0.0 : k * step);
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

Line fittedLine(const std::string& name, const LineFit& fit, Color color) {
    char text[200];
    if (fit.throughOrigin)
        std::snprintf(text, sizeof text, "%s: slope %.3g +- %.2g, R2 = %.3f", name.c_str(), fit.slope, fit.slopeError, fit.rSquared);
    else
        std::snprintf(text, sizeof text, "%s: slope %.3g +- %.2g, icpt %.3g, R2 = %.3f", name.c_str(), fit.slope, fit.slopeError,
                      fit.intercept, fit.rSquared);
    Line line;
    line.label = text;
    line.slope = fit.slope, line.intercept = fit.intercept;
    line.x0 = fit.throughOrigin ? std::min(0.0, fit.xLow) : fit.xLow, line.x1 = fit.xHigh;
    line.color = color;
    line.slopeError = fit.slopeError, line.interceptError = fit.throughOrigin ? 0.0 : fit.interceptError;
    line.rSquared = fit.rSquared, line.points = fit.points;
    return line;
}

namespace {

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

/// A log axis' tick at log10 value t, labelled m e<k> (2e-3, 1e0, 2.5e1): the powers' style for the others.
std::string logTickLabel(double t) {
    const double exponent = std::floor(t + 1e-9);
    const double mantissa = std::pow(10.0, t - exponent);
    char text[40];
    std::snprintf(text, sizeof text, "%.3ge%g", mantissa, exponent);
    return text;
}

/// Ticks of a log axis over log10 values [low, high]: the powers of ten when two or more fall inside (a
/// 1-2-5 subset of them when there are many); else 1, 2 and 5 times the powers, else every integer
/// multiple; and for a range too short for any of these (within one multiple), 1-2-5 ticks of the values
/// themselves. At least two ticks whenever the range is not empty.
std::vector<double> logTicks(double low, double high, int target) {
    std::vector<double> ticks;
    if (!(high > low) || !std::isfinite(low) || !std::isfinite(high)) return ticks;
    for (double t : niceTicks(std::ceil(low - 1e-9), std::floor(high + 1e-9), target))
        if (t == std::round(t)) ticks.push_back(t);
    if (ticks.size() >= 2) return ticks;
    for (const std::vector<int>& multiples : {std::vector<int>{1, 2, 5}, std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9}}) {
        ticks.clear();
        for (double decade = std::floor(low); decade <= high; decade += 1)
            for (int m : multiples) {
                const double t = decade + std::log10(static_cast<double>(m));
                if (t >= low - 1e-9 && t <= high + 1e-9) ticks.push_back(t);
            }
        if (ticks.size() >= 2) return ticks;
    }
    ticks.clear();
    for (double v : niceTicks(std::pow(10.0, low), std::pow(10.0, high), target))
        if (v > 0) ticks.push_back(std::log10(v));
    return ticks;
}

Primitive make(Primitive::Kind kind, std::vector<Point> points, Color color, float thickness = 1.f) {
    Primitive p;
    p.kind = kind;
    p.points = std::move(points);
    p.color = color;
    p.thickness = thickness;
    return p;
}

/// The marker's outline as a convex polygon around (x, y) with half-size s.
std::vector<Point> markerPolygon(Series::Marker marker, float x, float y, float s) {
    switch (marker) {
        case Series::Marker::circle: {
            std::vector<Point> points;
            for (int k = 0; k < 16; ++k) {
                const float a = static_cast<float>(k) * 6.2831853f / 16.f;
                points.push_back({x + s * std::cos(a), y + s * std::sin(a)});
            }
            return points;
        }
        case Series::Marker::diamond: return {{x, y - 1.3f * s}, {x + 1.3f * s, y}, {x, y + 1.3f * s}, {x - 1.3f * s, y}};
        case Series::Marker::triangle: return {{x, y - 1.3f * s}, {x + 1.2f * s, y + s}, {x - 1.2f * s, y + s}};
        default: return {{x - s, y - s}, {x + s, y - s}, {x + s, y + s}, {x - s, y + s}};
    }
}

std::string csvText(const std::string& text) {
    if (text.find_first_of(",\"\n") == std::string::npos) return text;
    std::string out = "\"";
    for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
    return out + "\"";
}

std::string number(double value) {
    if (!std::isfinite(value)) return "";
    char text[40];
    std::snprintf(text, sizeof text, "%.10g", value);
    return text;
}

}  // namespace

namespace {
Layout layoutWith(const Figure& figure, Rect area, const TextMetrics& metrics, const Theme& theme, bool legendAbove);
}  // namespace

Layout layoutFigure(const Figure& figure, Rect area, const TextMetrics& metrics, const Theme& theme) {
    // An automatic legend goes in the frame's emptiest corner; if every corner would hide data, above the frame.
    Layout inside = layoutWith(figure, area, metrics, theme, false);
    if (figure.legend != LegendPlace::automatic || inside.legendCovers == 0) return inside;
    Layout above = layoutWith(figure, area, metrics, theme, true);
    return above.valid ? above : inside;
}

namespace {
Layout layoutWith(const Figure& figure, Rect area, const TextMetrics& metrics, const Theme& theme, bool legendAbove) {
    using Kind = Primitive::Kind;
    Layout layout;
    auto& out = layout.primitives;
    const float fontHeight = metrics.lineHeight;
    auto width = [&](const std::string& text) { return metrics.width ? metrics.width(text) : 0.f; };
    if (theme.background >> 24) out.push_back(make(Kind::fillRect, {area.min, area.max}, theme.background));

    // Data range: the points with their error bars, and the lines' ends.
    Range xr, yr;
    for (const auto& s : figure.series)
        for (std::size_t i = 0; i < s.count; ++i)
            if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
                xr.add(s.x[i]), yr.add(s.y[i]);
                if (s.xError && std::isfinite(s.xError[i])) xr.add(s.x[i] - s.xError[i]), xr.add(s.x[i] + s.xError[i]);
                if (s.yError && std::isfinite(s.yError[i])) yr.add(s.y[i] - s.yError[i]), yr.add(s.y[i] + s.yError[i]);
            }
    for (const auto& l : figure.lines) {
        xr.add(l.x0), xr.add(l.x1);
        yr.add(l.slope * l.x0 + l.intercept), yr.add(l.slope * l.x1 + l.intercept);
    }
    xr.finish(figure.includeZeroX);
    yr.finish(figure.includeZeroY);
    if (figure.xRange && figure.xRange->second > figure.xRange->first) xr.low = figure.xRange->first, xr.high = figure.xRange->second;
    if (figure.yRange && figure.yRange->second > figure.yRange->first) yr.low = figure.yRange->first, yr.high = figure.yRange->second;
    layout.xLow = xr.low, layout.xHigh = xr.high, layout.yLow = yr.low, layout.yHigh = yr.high;

    // Ticks first: the left margin fits the widest y tick label.
    const auto xTicks = figure.logX ? logTicks(xr.low, xr.high, 6) : niceTicks(xr.low, xr.high, 6);
    const auto yTicks = figure.logY ? logTicks(yr.low, yr.high, 5) : niceTicks(yr.low, yr.high, 5);
    const double xStep = xTicks.size() > 1 ? xTicks[1] - xTicks[0] : 1, yStep = yTicks.size() > 1 ? yTicks[1] - yTicks[0] : 1;
    auto logLabel = [](double t) { return t == std::round(t) ? powerLabel(t) : logTickLabel(t); };
    auto xLabelOf = [&](double t) { return figure.logX ? logLabel(t) : tickLabel(t, xStep); };
    auto yLabelOf = [&](double t) { return figure.logY ? logLabel(t) : tickLabel(t, yStep); };
    float widestY = width("-0.000");
    for (double t : yTicks) widestY = std::max(widestY, width(yLabelOf(t)));

    // The legend's entries and size (it may take a band above the frame).
    struct Entry {
        std::string label;
        Color color;
        const Series* series;  // null for a line
        const Line* line;
    };
    std::vector<Entry> entries;
    for (const auto& s : figure.series)
        if (!s.label.empty()) entries.push_back({s.label, s.color, &s, nullptr});
    for (const auto& l : figure.lines)
        if (!l.label.empty()) entries.push_back({l.label, l.color, nullptr, &l});
    const std::size_t rows = entries.size() + figure.notes.size();
    float widest = 0;
    for (const auto& e : entries) widest = std::max(widest, width(e.label) + 24.f);
    for (const auto& n : figure.notes) widest = std::max(widest, width(n));
    const float boxWidth = widest + 10.f, boxHeight = static_cast<float>(rows) * fontHeight * 1.15f + 6.f;

    // Layout: title on top; y label along the axis (rotating back ends) or above it; ticks and x label below.
    const float pad = std::max(4.f, 0.4f * fontHeight);
    const bool rotateY = metrics.canRotate && !figure.yLabel.empty();
    const float left = area.min.x + pad + widestY + 6.f + (rotateY ? fontHeight + pad : 0.f);
    const float titleBottom = area.min.y + fontHeight * (figure.title.empty() && rotateY ? 0.8f : 1.5f) + (rotateY ? 0.f : fontHeight * 0.6f);
    const float top = titleBottom + (legendAbove && rows > 0 ? boxHeight + pad : 0.f);
    const float right = area.max.x - std::max(8.f, pad);
    const float bottom = area.max.y - fontHeight * 2.6f - pad;
    if (right - left < 20 || bottom - top < 20) return layout;
    layout.valid = true;
    layout.frame = {{left, top}, {right, bottom}};
    Primitive frame = make(Kind::fillRect, {{left, top}, {right, bottom}}, theme.frame);
    frame.background = true;
    out.push_back(frame);

    for (double t : xTicks) {
        const float px = layout.toX(t);
        out.push_back(make(Kind::line, {{px, top}, {px, bottom}}, theme.grid));
        out.push_back(make(Kind::line, {{px, bottom}, {px, bottom + 4}}, theme.axis));
        Primitive label = make(Kind::text, {{px - width(xLabelOf(t)) / 2, bottom + 5}}, theme.text);
        label.text = xLabelOf(t);
        out.push_back(label);
    }
    for (double t : yTicks) {
        const float py = layout.toY(t);
        out.push_back(make(Kind::line, {{left, py}, {right, py}}, theme.grid));
        out.push_back(make(Kind::line, {{left - 4, py}, {left, py}}, theme.axis));
        Primitive label = make(Kind::text, {{left - 6 - width(yLabelOf(t)), py - fontHeight / 2}}, theme.text);
        label.text = yLabelOf(t);
        out.push_back(label);
    }
    // Minor ticks of log axes: 2..9 times each power of ten.
    auto minorLog = [&](double low, double high, bool xAxis) {
        if (high - low > 8) return;
        for (double decade = std::floor(low); decade <= high; decade += 1)
            for (int m = 2; m <= 9; ++m) {
                const double v = decade + std::log10(static_cast<double>(m));
                if (v < low || v > high) continue;
                if (xAxis) out.push_back(make(Kind::line, {{layout.toX(v), bottom}, {layout.toX(v), bottom + 2.5f}}, theme.axis));
                else out.push_back(make(Kind::line, {{left - 2.5f, layout.toY(v)}, {left, layout.toY(v)}}, theme.axis));
            }
    };
    if (figure.logX) minorLog(xr.low, xr.high, true);
    if (figure.logY) minorLog(yr.low, yr.high, false);
    out.push_back(make(Kind::rect, {{left, top}, {right, bottom}}, theme.axis));

    auto text = [&](float x, float y, const std::string& s, bool rotated = false) {
        Primitive p = make(Kind::text, {{x, y}}, theme.text);
        p.text = s;
        p.rotated = rotated;
        out.push_back(p);
    };
    text((left + right - width(figure.title)) / 2, area.min.y + 2, figure.title);
    text((left + right - width(figure.xLabel)) / 2, bottom + fontHeight + 8, figure.xLabel);
    if (rotateY) text(area.min.x + pad, (top + bottom + width(figure.yLabel)) / 2, figure.yLabel, true);
    // Without rotated text the y label goes above the axis (one character per line would be unreadable).
    else text(area.min.x + 2, area.min.y + 2 + (figure.title.empty() ? 0.f : fontHeight), figure.yLabel);

    // Data, clipped to the frame.
    out.push_back(make(Kind::clip, {{left, top}, {right, bottom}}, 0));
    constexpr std::size_t kMaxPoints = 1500;
    for (const auto& s : figure.series) {
        if (s.style == Series::Style::points) {
            // At most ~kMaxPoints markers, evenly thinned: software GL pays for every one.
            const std::size_t every = std::max<std::size_t>(1, (s.count + kMaxPoints - 1) / kMaxPoints);
            for (std::size_t i = 0; i < s.count; i += every) {
                if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
                const Point p{layout.toX(s.x[i]), layout.toY(s.y[i])};
                const float cap = std::max(2.f, s.size);
                if (s.yError && std::isfinite(s.yError[i]) && s.yError[i] > 0) {
                    const float y0 = layout.toY(s.y[i] - s.yError[i]), y1 = layout.toY(s.y[i] + s.yError[i]);
                    out.push_back(make(Kind::line, {{p.x, y0}, {p.x, y1}}, s.color));
                    out.push_back(make(Kind::line, {{p.x - cap, y0}, {p.x + cap, y0}}, s.color));
                    out.push_back(make(Kind::line, {{p.x - cap, y1}, {p.x + cap, y1}}, s.color));
                }
                if (s.xError && std::isfinite(s.xError[i]) && s.xError[i] > 0) {
                    const float x0 = layout.toX(s.x[i] - s.xError[i]), x1 = layout.toX(s.x[i] + s.xError[i]);
                    out.push_back(make(Kind::line, {{x0, p.y}, {x1, p.y}}, s.color));
                    out.push_back(make(Kind::line, {{x0, p.y - cap}, {x0, p.y + cap}}, s.color));
                    out.push_back(make(Kind::line, {{x1, p.y - cap}, {x1, p.y + cap}}, s.color));
                }
                if (s.marker == Series::Marker::square) out.push_back(make(Kind::fillRect, {{p.x - s.size, p.y - s.size}, {p.x + s.size, p.y + s.size}}, s.color));
                else out.push_back(make(Kind::fillConvex, markerPolygon(s.marker, p.x, p.y, s.size), s.color));
            }
            continue;
        }
        // Lines: break at non-finite points; thin to about two vertices per pixel column.
        const float thin = std::max(1.f, static_cast<float>(s.count) / (2.f * (right - left)));
        std::vector<Point> points;
        float next = 0;
        auto flush = [&] {
            if (points.size() > 1) out.push_back(make(Kind::polyline, points, s.color, s.size));
            points.clear();
        };
        for (std::size_t i = 0; i < s.count; ++i) {
            if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
                flush();
                continue;
            }
            if (static_cast<float>(i) + 0.5f < next && i + 1 != s.count) continue;
            next = static_cast<float>(i) + thin;
            points.push_back({layout.toX(s.x[i]), layout.toY(s.y[i])});
        }
        flush();
    }
    for (const auto& l : figure.lines) {
        const Point a{layout.toX(l.x0), layout.toY(l.slope * l.x0 + l.intercept)};
        const Point b{layout.toX(l.x1), layout.toY(l.slope * l.x1 + l.intercept)};
        if (!l.dashed) {
            out.push_back(make(Kind::line, {a, b}, l.color, l.thickness));
            continue;
        }
        const float length = std::hypot(b.x - a.x, b.y - a.y), dash = 8.f;
        for (float t = 0; t < length; t += 2 * dash) {
            const float u0 = t / length, u1 = std::min(1.f, (t + dash) / length);
            out.push_back(make(Kind::line, {{a.x + u0 * (b.x - a.x), a.y + u0 * (b.y - a.y)}, {a.x + u1 * (b.x - a.x), a.y + u1 * (b.y - a.y)}},
                               l.color, l.thickness));
        }
    }
    out.push_back(make(Kind::unclip, {}, 0));

    // Legend (and notes) in a corner inside the frame: the one covering the fewest data points; or above it.
    if (rows == 0 || figure.legend == LegendPlace::none) return layout;
    auto corner = [&](LegendPlace place) {
        if (legendAbove) return Rect{{left, titleBottom}, {left + boxWidth, titleBottom + boxHeight}};
        const bool atLeft = place == LegendPlace::topLeft || place == LegendPlace::bottomLeft;
        const bool atTop = place == LegendPlace::topLeft || place == LegendPlace::topRight;
        const float x0 = atLeft ? left + 4 : right - 4 - boxWidth, y0 = atTop ? top + 4 : bottom - 4 - boxHeight;
        return Rect{{x0, y0}, {x0 + boxWidth, y0 + boxHeight}};
    };
    LegendPlace place = figure.legend;
    if (place == LegendPlace::automatic && !legendAbove) {
        std::size_t fewest = std::numeric_limits<std::size_t>::max();
        for (LegendPlace candidate : {LegendPlace::topRight, LegendPlace::topLeft, LegendPlace::bottomRight, LegendPlace::bottomLeft}) {
            const Rect box = corner(candidate);
            std::size_t covered = 0;
            auto inside = [&](float x, float y) { return x >= box.min.x && x <= box.max.x && y >= box.min.y && y <= box.max.y; };
            for (const auto& s : figure.series)
                for (std::size_t i = 0; i < s.count; ++i)
                    if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && inside(layout.toX(s.x[i]), layout.toY(s.y[i])))
                        covered += s.style == Series::Style::points ? 4 : 1;
            for (const auto& l : figure.lines)
                for (int k = 0; k <= 20; ++k) {
                    const double x = l.x0 + (l.x1 - l.x0) * k / 20.0;
                    if (inside(layout.toX(x), layout.toY(l.slope * x + l.intercept))) ++covered;
                }
            if (covered < fewest) fewest = covered, place = candidate;
        }
        layout.legendCovers = fewest;
    }
    const Rect box = corner(place);
    out.push_back(make(Kind::fillRect, {box.min, box.max}, theme.legendBox));
    out.push_back(make(Kind::rect, {box.min, box.max}, theme.grid));
    float ly = box.min.y + 4;
    const float lx = box.min.x + 5;
    for (const auto& e : entries) {
        const float cy = ly + fontHeight / 2;
        if (e.series && e.series->style == Series::Style::points) {
            const float s = std::min(e.series->size, fontHeight / 2.5f);
            if (e.series->marker == Series::Marker::square) out.push_back(make(Kind::fillRect, {{lx + 8 - s, cy - s}, {lx + 8 + s, cy + s}}, e.color));
            else out.push_back(make(Kind::fillConvex, markerPolygon(e.series->marker, lx + 8, cy, s), e.color));
        } else {
            const float thickness = e.line ? e.line->thickness : std::max(2.f, e.series->size);
            out.push_back(make(Kind::line, {{lx, cy}, {lx + 16, cy}}, e.color, thickness));
            if (e.line && e.line->legendMarker) {
                const float s = std::min(e.line->legendMarkerSize, fontHeight / 2.5f);
                if (*e.line->legendMarker == Series::Marker::square) out.push_back(make(Kind::fillRect, {{lx + 8 - s, cy - s}, {lx + 8 + s, cy + s}}, e.color));
                else out.push_back(make(Kind::fillConvex, markerPolygon(*e.line->legendMarker, lx + 8, cy, s), e.color));
            }
        }
        text(lx + 22, ly, e.label);
        ly += fontHeight * 1.15f;
    }
    for (const auto& n : figure.notes) {
        text(lx, ly, n);
        ly += fontHeight * 1.15f;
    }
    return layout;
}

}  // namespace

std::string figureCsv(const Figure& figure) {
    std::ostringstream csv;
    csv << "kind,label,x,y,x_error,y_error,slope,slope_error,intercept,intercept_error,r_squared,fit_points,x0,x1\n";
    for (const auto& s : figure.series)
        for (std::size_t i = 0; i < s.count; ++i) {
            if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
            csv << (s.style == Series::Style::points ? "point," : "curve,") << csvText(s.label) << "," << number(s.x[i]) << ","
                << number(s.y[i]) << "," << (s.xError ? number(s.xError[i]) : "") << "," << (s.yError ? number(s.yError[i]) : "")
                << ",,,,,,,,\n";
        }
    for (const auto& l : figure.lines) {
        const bool fit = l.points > 0;
        csv << "line," << csvText(l.label) << ",,,,," << number(l.slope) << "," << (fit ? number(l.slopeError) : "") << ","
            << number(l.intercept) << "," << (fit ? number(l.interceptError) : "") << "," << (fit ? number(l.rSquared) : "") << ","
            << (fit ? std::to_string(l.points) : "") << "," << number(l.x0) << "," << number(l.x1) << "\n";
    }
    return csv.str();
}

}  // namespace furrow::plot
