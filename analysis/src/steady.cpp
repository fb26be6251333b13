// furrow analysis — the steady-state window (see steady.h).
#include "furrow/analysis/steady.h"

#include <algorithm>
#include <cmath>

#include "furrow/analysis/fit.h"
#include "furrow/analysis/statistics.h"

namespace furrow {

const char* steadyRuleDescription() {
    return "auto (plow at depth, one lap of the bed L / v, then MSER-5 on lift, drag and the plowed masses)";
}

SteadyWindow findSteadyWindow(const SteadyInput& input) {
    const auto& time = input.time;
    const std::size_t n = time.size();
    SteadyWindow w;
    if (!input.atDepth.empty()) {
        w.depthStart = n;
        while (w.depthStart > 0 && input.atDepth[w.depthStart - 1] != 0) --w.depthStart;
    }
    w.lapEnd = w.depthStart;
    if (w.depthStart < n && input.lapTime > 0) {
        const double from = time[w.depthStart] + input.lapTime - 1e-9;
        w.lapEnd = static_cast<std::size_t>(std::lower_bound(time.begin() + static_cast<std::ptrdiff_t>(w.depthStart), time.end(), from) -
                                            time.begin());
    }
    w.end = n;
    if (input.givenEnd)
        w.end = static_cast<std::size_t>(std::upper_bound(time.begin(), time.end(), *input.givenEnd) - time.begin());
    if (input.givenStart) {
        w.begin = static_cast<std::size_t>(std::lower_bound(time.begin(), time.end(), *input.givenStart) - time.begin());
        w.method = "given";
    } else {
        std::size_t transient = 0;
        const std::size_t from = std::min(w.lapEnd, w.end);
        for (const auto& series : input.watched) {
            const std::vector<double> tail(series.begin() + static_cast<std::ptrdiff_t>(from),
                                           series.begin() + static_cast<std::ptrdiff_t>(std::min(w.end, series.size())));
            transient = std::max(transient, mserTruncation(tail));
        }
        w.begin = from + transient;
        w.method = steadyRuleDescription();
    }
    w.begin = std::min(w.begin, w.end);
    return w;
}

Drift driftOver(std::span<const double> time, std::span<const double> values, int blocks) {
    Drift drift;
    const std::size_t n = std::min(time.size(), values.size());
    blocks = std::min<int>(blocks, static_cast<int>(n));
    if (blocks < 3) return drift;
    const std::size_t size = n / static_cast<std::size_t>(blocks);
    std::vector<double> t(static_cast<std::size_t>(blocks), 0.0), v(static_cast<std::size_t>(blocks), 0.0);
    double mean = 0;
    for (int b = 0; b < blocks; ++b) {
        for (std::size_t i = 0; i < size; ++i) {
            t[static_cast<std::size_t>(b)] += time[b * size + i];
            v[static_cast<std::size_t>(b)] += values[b * size + i];
        }
        t[static_cast<std::size_t>(b)] /= static_cast<double>(size);
        v[static_cast<std::size_t>(b)] /= static_cast<double>(size);
        mean += v[static_cast<std::size_t>(b)] / blocks;
    }
    const LineFit fit = fitLine(t, v);
    if (!fit.valid) return drift;
    const double duration = time[n - 1] - time[0];
    drift.change = fit.slope * duration;
    drift.changeError = fit.slopeError * duration;
    drift.significant = std::fabs(drift.change) > 2 * drift.changeError && std::fabs(drift.change) > 0.01 * std::fabs(mean);
    return drift;
}

}  // namespace furrow
