// furrow analysis — effective friction estimators (see friction.h).
#include "furrow/analysis/friction.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "furrow/analysis/fit.h"
#include "furrow/analysis/statistics.h"

namespace furrow {

EffectiveFriction frictionRatioOfMeans(std::span<const double> lift, std::span<const double> drag,
                                       std::span<const double> mass, double gravity, int blocks) {
    const std::size_t n = std::min({lift.size(), drag.size(), mass.size()});
    std::vector<double> load(n), force(drag.begin(), drag.begin() + static_cast<std::ptrdiff_t>(n));
    for (std::size_t i = 0; i < n; ++i) load[i] = lift[i] + gravity * mass[i];
    const RatioOfMeans ratio = ratioOfMeans(force, load, blocks);
    EffectiveFriction mu;
    mu.value = ratio.value;
    mu.error = ratio.error;
    mu.points = ratio.blocks;
    mu.valid = ratio.valid;
    return mu;
}

EffectiveFriction frictionThroughOrigin(std::span<const double> load, std::span<const double> drag) {
    EffectiveFriction mu;
    const LineFit fit = fitLine(load, drag, {}, true, 1);
    mu.points = fit.points;
    if (!fit.valid) return mu;
    mu.value = fit.slope;
    mu.error = fit.slopeError;
    mu.valid = true;
    return mu;
}

}  // namespace furrow
