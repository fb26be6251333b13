// furrow — least-squares fits for the app's plots (see analysis.h).
#include "analysis.h"

#include <algorithm>
#include <cmath>

namespace furrow::gui {

LineFit fitLine(std::span<const double> x, std::span<const double> y, std::span<const std::uint8_t> use,
                bool throughOrigin, int minPoints) {
    LineFit fit;
    const std::size_t n = std::min(x.size(), y.size());
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int count = 0;
    fit.xLow = 1e300, fit.xHigh = -1e300;
    for (std::size_t i = 0; i < n; ++i) {
        if (!use.empty() && (i >= use.size() || !use[i])) continue;
        if (!std::isfinite(x[i]) || !std::isfinite(y[i])) continue;
        sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
        fit.xLow = std::min(fit.xLow, x[i]), fit.xHigh = std::max(fit.xHigh, x[i]);
        ++count;
    }
    fit.points = count;
    if (count < std::max(2, minPoints)) return fit;
    if (throughOrigin) {
        if (sxx <= 0) return fit;
        fit.slope = sxy / sxx;
        fit.intercept = 0;
    } else {
        const double denominator = count * sxx - sx * sx;
        if (!(denominator > 1e-12 * count * sxx)) return fit;
        fit.slope = (count * sxy - sx * sy) / denominator;
        fit.intercept = (sy - fit.slope * sx) / count;
    }
    fit.valid = std::isfinite(fit.slope) && std::isfinite(fit.intercept);
    return fit;
}

std::vector<std::uint8_t> steadyMask(std::span<const std::uint8_t> atDepth, double transient) {
    std::vector<std::uint8_t> mask(atDepth.size(), 0);
    const auto first = std::find(atDepth.begin(), atDepth.end(), std::uint8_t{1});
    if (first == atDepth.end()) return mask;
    const auto start = static_cast<std::size_t>(first - atDepth.begin());
    const auto skip = static_cast<std::size_t>(transient * static_cast<double>(atDepth.size() - start));
    for (std::size_t i = start + skip; i < atDepth.size(); ++i) mask[i] = atDepth[i];
    return mask;
}

std::vector<SteadyPoint> steadyPoints(std::span<const std::int32_t> setting, std::span<const std::uint8_t> atDepth,
                                      std::span<const double> mass, std::span<const double> lift,
                                      std::span<const double> drag, double transient, int minSamples) {
    const std::size_t n = std::min({setting.size(), atDepth.size(), mass.size(), lift.size(), drag.size()});
    std::vector<SteadyPoint> points;
    std::size_t begin = 0;
    while (begin < n) {
        std::size_t end = begin;
        while (end < n && setting[end] == setting[begin]) ++end;
        // This setting's samples at depth; the first `transient` of them dropped.
        std::vector<std::size_t> held;
        for (std::size_t i = begin; i < end; ++i)
            if (atDepth[i] && std::isfinite(mass[i]) && std::isfinite(lift[i]) && std::isfinite(drag[i])) held.push_back(i);
        const auto skip = static_cast<std::size_t>(transient * static_cast<double>(held.size()));
        const std::size_t count = held.size() - skip;
        if (count >= static_cast<std::size_t>(std::max(1, minSamples))) {
            SteadyPoint p;
            p.setting = setting[begin];
            p.samples = static_cast<int>(count);
            auto meanAndSpread = [&](std::span<const double> v, double& mean, double& spread) {
                double sum = 0, squares = 0;
                for (std::size_t k = skip; k < held.size(); ++k) sum += v[held[k]];
                mean = sum / static_cast<double>(count);
                for (std::size_t k = skip; k < held.size(); ++k) squares += (v[held[k]] - mean) * (v[held[k]] - mean);
                spread = std::sqrt(squares / static_cast<double>(count));
            };
            meanAndSpread(mass, p.mass, p.massError);
            meanAndSpread(lift, p.lift, p.liftError);
            meanAndSpread(drag, p.drag, p.dragError);
            points.push_back(p);
        }
        begin = end;
    }
    return points;
}

}  // namespace furrow::gui
