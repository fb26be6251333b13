// furrow tests — the app's plot analysis (app/gui/analysis.h): least-squares lines, and the steady
// points per setting visited (lift and drag against plowed mass, the paper's Fig. 4).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "analysis.h"

namespace furrow::gui {
namespace {

TEST(Analysis, FitLineRecoversAnExactLineAndNeedsItsPoints) {
    const std::vector<double> x{1, 2, 3, 4}, y{2.5, 4.5, 6.5, 8.5};  // y = 2 x + 0.5
    const auto fit = fitLine(x, y, {});
    ASSERT_TRUE(fit.valid);
    EXPECT_NEAR(fit.slope, 2.0, 1e-12);
    EXPECT_NEAR(fit.intercept, 0.5, 1e-12);
    EXPECT_EQ(fit.xLow, 1.0);
    EXPECT_EQ(fit.xHigh, 4.0);
    const std::vector<std::uint8_t> two{1, 1, 0, 0};
    EXPECT_FALSE(fitLine(x, y, two).valid);                 // 3 points by default
    EXPECT_TRUE(fitLine(x, y, two, false, 2).valid);        // 2 when asked
    const std::vector<double> same{3, 3, 3};
    EXPECT_FALSE(fitLine(same, same, {}).valid);             // no x spread
    // Through the origin: slope = sum xy / sum xx.
    const auto origin = fitLine(x, y, {}, true);
    EXPECT_NEAR(origin.slope, (2.5 + 9 + 19.5 + 34) / 30.0, 1e-12);
}

/// Three settings: the first never reaches depth, the second has a transient then a steady level, the
/// third too few samples. One point, the steady level's mean and spread, from the second half only.
TEST(Analysis, SteadyPointsAverageTheSecondHalfOfEachSettingAtDepth) {
    std::vector<std::int32_t> setting;
    std::vector<std::uint8_t> atDepth;
    std::vector<double> mass, lift, drag;
    auto add = [&](int s, bool held, double m, double l, double d) {
        setting.push_back(s), atDepth.push_back(held ? 1 : 0), mass.push_back(m), lift.push_back(l), drag.push_back(d);
    };
    for (int i = 0; i < 30; ++i) add(0, false, 5, 1, 1);
    for (int i = 0; i < 50; ++i) add(1, true, 1000, 1000, 1000);              // transient, dropped
    for (int i = 0; i < 50; ++i) add(1, true, 100 + (i % 2 ? 1 : -1), 40, 60);  // steady: M = 100 +- 1
    for (int i = 0; i < 10; ++i) add(2, true, 7, 7, 7);                         // 5 kept < 20
    const auto points = steadyPoints(setting, atDepth, mass, lift, drag);
    ASSERT_EQ(points.size(), 1u);
    EXPECT_EQ(points[0].setting, 1);
    EXPECT_EQ(points[0].samples, 50);
    EXPECT_NEAR(points[0].mass, 100.0, 1e-12);
    EXPECT_NEAR(points[0].massError, 1.0, 1e-12);
    EXPECT_NEAR(points[0].lift, 40.0, 1e-12);
    EXPECT_NEAR(points[0].drag, 60.0, 1e-12);
    EXPECT_EQ(points[0].dragError, 0.0);
}

/// Steady points on F = a M + b for several settings give back a and b.
TEST(Analysis, LineThroughSteadyPointsGivesTheSlope) {
    std::vector<std::int32_t> setting;
    std::vector<std::uint8_t> atDepth;
    std::vector<double> mass, lift, drag;
    for (int s = 0; s < 4; ++s)
        for (int i = 0; i < 40; ++i) {
            const double m = 50.0 * (s + 1) + ((i % 2) ? 3 : -3);  // noise that averages out
            setting.push_back(s), atDepth.push_back(1), mass.push_back(m);
            lift.push_back(0.4 * m + 10), drag.push_back(0.7 * m);
        }
    const auto points = steadyPoints(setting, atDepth, mass, lift, drag);
    ASSERT_EQ(points.size(), 4u);
    std::vector<double> m, l;
    for (const auto& p : points) m.push_back(p.mass), l.push_back(p.lift);
    const auto fit = fitLine(m, l, {}, false, 2);
    ASSERT_TRUE(fit.valid);
    EXPECT_NEAR(fit.slope, 0.4, 1e-9);
    EXPECT_NEAR(fit.intercept, 10.0, 1e-7);
}

}  // namespace
}  // namespace furrow::gui
