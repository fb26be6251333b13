// furrow analysis — the steady-state window of a plow run: the one rule that summary.json, the fields
// averaged over "steady", the app's plots and sweeps share.
//
// Rule (auto): from the last row at which the plow reached its depth (the at_depth flag the engine
// reports, held to the end), wait one lap of the bed (L / v: the plow has then met its own furrow and
// the mound has had a bed length to fill), then drop the longest MSER-5 transient of the watched series
// (lift, drag and the plowed masses: the mass settles last). A given start or end overrides the rule.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace furrow {

/// What the rule looks at: per row, the time, the at-depth flag (0/1) and the series that must be stationary.
struct SteadyInput {
    std::span<const double> time;     ///< (unit: sqrt(d / g)), increasing
    std::span<const double> atDepth;  ///< 1 where the plow holds its depth; empty: no plow (every row counts)
    std::vector<std::span<const double>> watched;  ///< lift, drag, plowed masses (each as long as time)
    double lapTime = 0;               ///< L / |v|, waited after depth (unit: sqrt(d / g))
    std::optional<double> givenStart, givenEnd;  ///< the scene's steady_state_start / _end (unit: sqrt(d / g))
};

/// Rows [begin, end) of the series.
struct SteadyWindow {
    std::size_t depthStart = 0;  ///< first row of the final run of rows at depth (rows() if the plow is not at depth at the end)
    std::size_t lapEnd = 0;      ///< first row one lap after depthStart
    std::size_t begin = 0, end = 0;
    std::string method;          ///< how begin was chosen, in words
    bool valid() const { return end >= begin + 2; }
};

/// The steady-state window by the rule above.
SteadyWindow findSteadyWindow(const SteadyInput& input);

/// The method string of the automatic rule (for summary.json and the app).
const char* steadyRuleDescription();

/// Whether a series drifts over a window: the slope of a line fitted to its block means, times the
/// window's duration, against twice the slope's error.
struct Drift {
    double change = 0;       ///< fitted change over the window (slope × duration) (unit: the series')
    double changeError = 0;  ///< its standard error
    bool significant = false;///< |change| > 2 changeError and |change| > 1 % of |mean|
};
Drift driftOver(std::span<const double> time, std::span<const double> values, int blocks);

}  // namespace furrow
