// The figure library (plot/): layout ticks and ranges, the CPU rasterizer's pixels, the PNG file, the
// CSV beside a figure. Pixels are checked where the data-to-pixel map of the layout puts them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "furrow/analysis/fit.h"
#include "furrow/plot/plot.h"
#include "furrow/plot/raster.h"

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#endif
#include <stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace furrow::plot {
namespace {

int red(Color c) { return static_cast<int>(c & 255u); }
int green(Color c) { return static_cast<int>((c >> 8) & 255u); }
int blue(Color c) { return static_cast<int>((c >> 16) & 255u); }

/// A pure-red-ish pixel (the colour drawn), against the white paper and the grey grid.
bool isRed(Color c) { return red(c) > 200 && green(c) < 90 && blue(c) < 90; }
bool isWhite(Color c) { return red(c) > 240 && green(c) > 240 && blue(c) > 240; }

TEST(Plot, NiceTicksAreOneTwoFiveTimesAPowerOfTen) {
    EXPECT_EQ(niceTicks(0, 10, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
    const auto tenths = niceTicks(0.03, 0.31, 3);
    ASSERT_EQ(tenths.size(), 3u);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(tenths[static_cast<std::size_t>(k)], 0.1 * (k + 1), 1e-15);
    EXPECT_TRUE(niceTicks(1, 1, 5).empty());
    EXPECT_EQ(tickLabel(0.25, 0.05), "0.25");
    EXPECT_EQ(tickLabel(40, 10), "40");
}

/// The line y = x over fixed ranges [0, 10] lands on the pixels the layout's map gives, and off it the
/// frame stays white.
TEST(Plot, AKnownLineLandsOnTheExpectedPixels) {
    Figure figure;
    figure.xRange = {{0.0, 10.0}};
    figure.yRange = {{0.0, 10.0}};
    Line line;
    line.slope = 1, line.intercept = 0, line.x0 = 0, line.x1 = 10, line.color = rgba(255, 0, 0), line.thickness = 3;
    figure.lines.push_back(line);
    Layout layout;
    const Image image = render(figure, 400, 300, paperTheme(), 1, &layout);
    ASSERT_TRUE(layout.valid);
    EXPECT_EQ(image.width, 400);
    EXPECT_EQ(image.height, 300);
    for (double x : {1.3, 2.5, 5.0, 7.5, 8.7}) {
        const int px = static_cast<int>(layout.toX(x)), py = static_cast<int>(layout.toY(x));
        EXPECT_TRUE(isRed(image.pixel(px, py))) << "on the line at x = " << x << " (" << px << ", " << py << ")";
        EXPECT_TRUE(isWhite(image.pixel(px, py + 12))) << "12 px below the line at x = " << x;
        EXPECT_TRUE(isWhite(image.pixel(px, py - 12))) << "12 px above the line at x = " << x;
    }
    // The map itself: the range's ends are the frame's edges.
    EXPECT_FLOAT_EQ(layout.toX(0), layout.frame.min.x);
    EXPECT_FLOAT_EQ(layout.toX(10), layout.frame.max.x);
    EXPECT_FLOAT_EQ(layout.toY(0), layout.frame.max.y);
    EXPECT_FLOAT_EQ(layout.toY(10), layout.frame.min.y);
    // Nothing red outside the frame (clipped), e.g. the corner above and right of it.
    EXPECT_FALSE(isRed(image.pixel(static_cast<int>(layout.frame.max.x) + 3, static_cast<int>(layout.frame.min.y) - 3)));
}

/// A marker with an error bar: the centre is the series colour, the bar reaches its ends, not further.
TEST(Plot, PointsAndErrorBarsLandWhereTheDataAre) {
    const std::vector<double> x = {4.5}, y = {5.5}, error = {2};  // off the grid lines (ticks at 0, 2, 4, ...)
    Figure figure;
    figure.xRange = {{0.0, 10.0}};
    figure.yRange = {{0.0, 10.0}};
    figure.legend = LegendPlace::none;
    Series s{"", x.data(), y.data(), 1, rgba(255, 0, 0), Series::Style::points, 4.f};
    s.yError = error.data();
    s.marker = Series::Marker::circle;
    figure.series.push_back(s);
    Layout layout;
    const Image image = render(figure, 400, 300, paperTheme(), 1, &layout);
    const int px = static_cast<int>(layout.toX(4.5)), py = static_cast<int>(layout.toY(5.5));
    EXPECT_TRUE(isRed(image.pixel(px, py)));
    EXPECT_TRUE(isRed(image.pixel(px, static_cast<int>(layout.toY(6.9)))));  // on the bar
    EXPECT_TRUE(isRed(image.pixel(px, static_cast<int>(layout.toY(4.1)))));  // on the bar below
    EXPECT_TRUE(isWhite(image.pixel(px, static_cast<int>(layout.toY(8.5)))));  // past its end (y + 2 = 7.5)
    EXPECT_TRUE(isWhite(image.pixel(px, static_cast<int>(layout.toY(2.5)))));  // past its lower end (3.5)
    EXPECT_TRUE(isWhite(image.pixel(px + 10, py)));
}

TEST(Plot, APngIsWrittenAndDecodesWithTheRightSizeAndPixels) {
    const std::vector<double> x = {0, 1, 2, 3}, y = {0, 1, 4, 9};
    Figure figure;
    figure.title = "squares";
    figure.xLabel = "x [d]";
    figure.yLabel = "y [d^2]";
    figure.series.push_back({"y = x^2", x.data(), y.data(), x.size(), rgba(255, 0, 0), Series::Style::line, 2.f});
    const Image image = render(figure, 640, 420);
    const auto dir = std::filesystem::temp_directory_path() / "furrow_plot_test";
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "squares.png").string();
    writePng(path, image);
    int w = 0, h = 0, channels = 0;
    unsigned char* data = stbi_load(path.c_str(), &w, &h, &channels, 4);
    ASSERT_NE(data, nullptr) << stbi_failure_reason();
    EXPECT_EQ(w, 640);
    EXPECT_EQ(h, 420);
    EXPECT_EQ(channels, 4);
    bool same = true;
    for (std::size_t i = 0; i < image.rgba.size(); ++i) same = same && data[i] == image.rgba[i];
    EXPECT_TRUE(same) << "the decoded pixels are the rendered ones";
    stbi_image_free(data);
    EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
    // A folder that does not exist: a PlotError naming the path.
    try {
        writePng((dir / "no_such_folder" / "x.png").string(), image);
        FAIL() << "expected a PlotError";
    } catch (const PlotError& error) {
        EXPECT_NE(std::string(error.what()).find("no_such_folder"), std::string::npos) << error.what();
    }
}

/// Log axes: labels 1e<k> at whole exponents only; text is drawn (dark pixels left of the frame).
TEST(Plot, LogAxesAreLabelledByPowersOfTen) {
    const std::vector<double> lx = {-1, 0, 1, 2}, ly = {3, 1, -1, -3};
    Figure figure;
    figure.logX = figure.logY = true;
    figure.series.push_back({"psd", lx.data(), ly.data(), lx.size(), rgba(0, 0, 255)});
    const Layout layout = layoutFigure(figure, {{0, 0}, {500, 400}}, bitmapTextMetrics(1), paperTheme());
    std::vector<std::string> labels;
    for (const auto& p : layout.primitives)
        if (p.kind == Primitive::Kind::text) labels.push_back(p.text);
    for (const char* want : {"1e-1", "1e0", "1e1", "1e2", "1e-3", "1e3"})
        EXPECT_NE(std::find(labels.begin(), labels.end(), want), labels.end()) << want;
    for (const auto& l : labels) EXPECT_EQ(l.find('.'), std::string::npos) << l;
}

/// The labels of a layout's ticks on one axis: text primitives below the frame (x) or left of it (y).
std::vector<std::pair<std::string, float>> axisLabels(const Layout& layout, bool xAxis) {
    std::vector<std::pair<std::string, float>> labels;
    for (const auto& p : layout.primitives) {
        if (p.kind != Primitive::Kind::text || p.points.empty() || p.text.empty()) continue;
        const Point at = p.points[0];
        if (xAxis && at.y > layout.frame.max.y && at.y < layout.frame.max.y + 12) labels.push_back({p.text, at.x});
        if (!xAxis && at.x < layout.frame.min.x && at.y > layout.frame.min.y - 8 && at.y < layout.frame.max.y)
            labels.push_back({p.text, at.y});
    }
    return labels;
}

// Issue 10: a log axis over less than a decade (docs/images/accuracy_collision.png had no y labels) is
// labelled at 1-2-5 times the powers, or finer, and each label's value lies where the axis puts it.
TEST(Plot, LogAxesUnderADecadeStillHaveLabelledTicks) {
    struct Case {
        double low, high;  // log10 of the data
    };
    for (const Case c : {Case{-2.6, -2.1}, Case{-2.5, -1.7}, Case{0.31, 0.45}, Case{-3.02, -3.0}}) {
        const std::vector<double> x = {0, 1}, y = {c.low, c.high};
        Figure figure;
        figure.logY = true;
        figure.series.push_back({"error", x.data(), y.data(), x.size(), rgba(0, 0, 255)});
        const auto metrics = bitmapTextMetrics(1);
        const Layout layout = layoutFigure(figure, {{0, 0}, {500, 400}}, metrics, paperTheme());
        ASSERT_TRUE(layout.valid);
        const auto labels = axisLabels(layout, false);
        ASSERT_GE(labels.size(), 2u) << "range 1e" << c.low << " .. 1e" << c.high;
        for (const auto& [text, top] : labels) {
            const double value = std::strtod(text.c_str(), nullptr);
            ASSERT_GT(value, 0) << text;
            // The label is centred on its tick: the tick's pixel is the value's.
            EXPECT_NEAR(top + metrics.lineHeight / 2, layout.toY(std::log10(value)), 1.5) << text;
            EXPECT_GE(std::log10(value), layout.yLow - 1e-9) << text;
            EXPECT_LE(std::log10(value), layout.yHigh + 1e-9) << text;
        }
    }
}

/// A fit's line carries its slope and R² into the legend and the CSV; the legend avoids the data.
TEST(Plot, FittedLinesCarryTheirStatisticsAndTheCsvHoldsTheData) {
    const std::vector<double> x = {1, 2, 3, 4, 5}, y = {2.1, 3.9, 6.0, 8.1, 9.9};
    const LineFit fit = fitLine(x, y);
    ASSERT_TRUE(fit.valid);
    const Line line = fittedLine("v = 4", fit, rgba(0, 0, 255));
    EXPECT_NE(line.label.find("slope 1.98"), std::string::npos) << line.label;
    EXPECT_NE(line.label.find("R2 = 0.99"), std::string::npos) << line.label;
    EXPECT_DOUBLE_EQ(line.x0, 1);
    EXPECT_DOUBLE_EQ(line.x1, 5);
    Figure figure;
    figure.series.push_back({"v = 4", x.data(), y.data(), x.size(), rgba(0, 0, 255), Series::Style::points, 3.f});
    figure.lines.push_back(line);
    const std::string csv = figureCsv(figure);
    std::istringstream in(csv);
    std::string row;
    std::getline(in, row);
    EXPECT_EQ(row.rfind("kind,label,x,y,x_error,y_error,slope", 0), 0u);
    int points = 0, lines = 0;
    while (std::getline(in, row)) {
        points += row.rfind("point,", 0) == 0;
        lines += row.rfind("line,", 0) == 0;
    }
    EXPECT_EQ(points, 5);
    EXPECT_EQ(lines, 1);
    // The data rise from bottom left to top right: the automatic legend goes to the top left.
    const Layout layout = layoutFigure(figure, {{0, 0}, {600, 400}}, bitmapTextMetrics(1), paperTheme());
    float legendX = -1;
    for (const auto& p : layout.primitives)
        if (p.kind == Primitive::Kind::text && p.text == line.label) legendX = p.points[0].x;
    ASSERT_GE(legendX, 0);
    EXPECT_LT(legendX, (layout.frame.min.x + layout.frame.max.x) / 2);
}

}  // namespace
}  // namespace furrow::plot
