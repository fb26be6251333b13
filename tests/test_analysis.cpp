// The app's plot analysis (app/gui/analysis.h): the steady window per setting visited, by the rule of
// summary.json, the steady points' block averages, and one line per angle of attack (Figs. 6 and 7).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "analysis.h"

namespace furrow::gui {
namespace {

struct History {
    std::vector<double> time, lift, drag, mass;
    std::vector<std::uint8_t> atDepth;
    std::vector<std::int32_t> setting;
    std::vector<double> angle, lap;
    void add(int s, bool held, double m, double l, double d) {
        time.push_back(0.1 * static_cast<double>(time.size()));
        setting.push_back(s), atDepth.push_back(held ? 1 : 0), mass.push_back(m), lift.push_back(l), drag.push_back(d);
    }
    HistoryView view() const { return {time, lift, drag, mass, atDepth, setting, angle, lap}; }
};

/// Three settings: the first never reaches depth; the second reaches it, spends a lap (5 time units,
/// 50 samples) with a growing mound, then holds a steady level; the third has too few samples.
/// One point, the steady level's block mean, from after the lap only, and only its samples marked steady.
TEST(Analysis, SteadyPointsWaitALapAfterDepthAsSummaryJsonDoes) {
    History h;
    h.angle = {45, 45, 45};
    h.lap = {5, 5, 5};
    for (int i = 0; i < 30; ++i) h.add(0, false, 5, 1, 1);
    for (int i = 0; i < 50; ++i) h.add(1, true, 2.0 * i, 40, 60);                 // the lap: M grows, dropped
    for (int i = 0; i < 100; ++i) h.add(1, true, 100 + (i % 2 ? 1 : -1), 40, 60);  // steady: M = 100 +- 1
    for (int i = 0; i < 10; ++i) h.add(2, true, 7, 7, 7);                           // < 20 samples
    const auto analysis = analyzeHistory(h.view(), 1.0, 10);
    ASSERT_EQ(analysis.points.size(), 1u);
    const auto& p = analysis.points[0];
    EXPECT_EQ(p.setting, 1);
    EXPECT_EQ(p.samples, 100);
    EXPECT_NEAR(p.mass.mean, 100.0, 1e-12);
    EXPECT_NEAR(p.mass.error, 0.0, 1e-12);  // alternating +-1 cancels in every block of 10
    EXPECT_NEAR(p.lift.mean, 40.0, 1e-12);
    EXPECT_NEAR(p.drag.mean, 60.0, 1e-12);
    EXPECT_NEAR(p.friction.value, 60.0 / 140.0, 1e-12);  // ratio of means F_D / (F_L + M g)
    EXPECT_EQ(p.angle, 45);
    for (std::size_t i = 0; i < h.time.size(); ++i) EXPECT_EQ(analysis.steady[i], (i >= 80 && i < 180) ? 1 : 0) << i;
}

/// Two angles, each with settings on its own line F = a M + b: one fit per angle gives back its a and b
/// (one line through all of them would mix the two).
TEST(Analysis, OneLinePerAngleOfAttack) {
    History h;
    const double slope[] = {0.4, 1.1}, intercept[] = {10, -5};
    for (int s = 0; s < 6; ++s) {
        const int group = s % 2;
        h.angle.push_back(group ? 60.0 : 30.0);
        h.lap.push_back(0.0);
        for (int i = 0; i < 40; ++i) {
            const double m = 50.0 * (s + 1) + ((i % 2) ? 3 : -3);  // noise that averages out
            h.add(s, true, m, slope[group] * m + intercept[group], 0.7 * m);
        }
    }
    const auto analysis = analyzeHistory(h.view(), 1.0, 10);
    ASSERT_EQ(analysis.points.size(), 6u);
    const auto groups = groupByAngle(analysis.points);
    ASSERT_EQ(groups.size(), 2u);
    for (const auto& g : groups) {
        const int k = g.angle > 45 ? 1 : 0;
        EXPECT_EQ(g.points.size(), 3u);
        ASSERT_TRUE(g.lift.valid);
        EXPECT_NEAR(g.lift.slope, slope[k], 1e-9);
        EXPECT_NEAR(g.lift.intercept, intercept[k], 1e-7);
        EXPECT_NEAR(g.drag.slope, 0.7, 1e-9);
    }
}

}  // namespace
}  // namespace furrow::gui
