// furrow — what the app's plots derive from the sample history, with the analysis library that
// summary.json uses (analysis/include/furrow/analysis/): each setting visited gets the same steady
// window as a run (plow at depth, one lap of the bed, MSER-5 on lift, drag and M), its steady means
// with block errors, and the steady points are grouped by angle of attack for the F-vs-M lines (the
// paper's Fig. 7: one line per angle; Fig. 6 for speeds at one angle).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "furrow/analysis/fit.h"
#include "furrow/analysis/friction.h"
#include "furrow/analysis/statistics.h"

namespace furrow::gui {

/// The history as the analysis sees it (spans into SampleHistory).
struct HistoryView {
    std::span<const double> time, lift, drag, mass;
    std::span<const std::uint8_t> atDepth;
    std::span<const std::int32_t> setting;
    std::span<const double> settingAngle, settingLapTime;  ///< per setting (index as in setting)
};

/// The steady state of one setting visited: block averages over its steady window.
struct SteadyPoint {
    int setting = 0;      ///< index into the history's settings
    double angle = 0;     ///< angle of attack (unit: degrees; NaN if not known)
    int samples = 0;      ///< samples in the window
    BlockAverage mass, lift, drag;  ///< M (unit: m̄), F_L, F_D (unit: m̄ g), mean and block error
    EffectiveFriction friction;     ///< ratio of means over the window, with its block error (as summary.json)
};

/// The steady analysis of a history.
struct HistoryAnalysis {
    std::vector<SteadyPoint> points;   ///< settings with at least minSamples steady samples, in the order visited
    std::vector<std::uint8_t> steady;  ///< per sample: 1 inside its setting's steady window
};

/// Steady windows per setting (findSteadyWindow with the setting's lap time), block averages with
/// errorBlocks blocks, gravity g for mu_eff.
HistoryAnalysis analyzeHistory(const HistoryView& history, double gravity, int errorBlocks = 10, int minSamples = 20);

/// The steady points grouped by angle of attack (angles equal to 0.5 degree), with a line per group.
struct AngleGroup {
    double angle = 0;               ///< (unit: degrees)
    std::vector<std::size_t> points;///< indices into the points
    LineFit lift, drag;             ///< F_L and F_D against M over the group (valid from 2 points)
};
std::vector<AngleGroup> groupByAngle(std::span<const SteadyPoint> points);

}  // namespace furrow::gui
