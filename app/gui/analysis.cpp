// furrow — the app's plots' analysis (see analysis.h).
#include "analysis.h"

#include <algorithm>
#include <cmath>

#include "furrow/analysis/steady.h"

namespace furrow::gui {

HistoryAnalysis analyzeHistory(const HistoryView& h, double gravity, int errorBlocks, int minSamples) {
    const std::size_t n = std::min({h.time.size(), h.lift.size(), h.drag.size(), h.mass.size(), h.atDepth.size(), h.setting.size()});
    HistoryAnalysis result;
    result.steady.assign(n, 0);
    std::size_t begin = 0;
    while (begin < n) {
        std::size_t end = begin;
        while (end < n && h.setting[end] == h.setting[begin]) ++end;
        const auto index = static_cast<std::size_t>(h.setting[begin]);
        const auto part = [&](std::span<const double> v) { return v.subspan(begin, end - begin); };
        std::vector<double> atDepth(end - begin);
        for (std::size_t i = begin; i < end; ++i) atDepth[i - begin] = h.atDepth[i] ? 1.0 : 0.0;
        SteadyInput input;
        input.time = part(h.time);
        input.atDepth = atDepth;
        input.watched = {part(h.lift), part(h.drag), part(h.mass)};
        input.lapTime = index < h.settingLapTime.size() ? h.settingLapTime[index] : 0.0;
        const SteadyWindow window = findSteadyWindow(input);
        if (window.valid() && window.depthStart < atDepth.size()) {
            for (std::size_t i = window.begin; i < window.end; ++i) result.steady[begin + i] = 1;
            const std::size_t count = window.end - window.begin;
            if (count >= static_cast<std::size_t>(std::max(2, minSamples))) {
                auto rows = [&](std::span<const double> v) {
                    const auto s = part(v).subspan(window.begin, count);
                    return std::vector<double>(s.begin(), s.end());
                };
                const auto mass = rows(h.mass), lift = rows(h.lift), drag = rows(h.drag);
                SteadyPoint p;
                p.setting = h.setting[begin];
                p.angle = index < h.settingAngle.size() ? h.settingAngle[index] : std::nan("");
                p.samples = static_cast<int>(count);
                p.mass = blockAverage(mass, errorBlocks);
                p.lift = blockAverage(lift, errorBlocks);
                p.drag = blockAverage(drag, errorBlocks);
                p.friction = frictionRatioOfMeans(lift, drag, mass, gravity, errorBlocks);
                result.points.push_back(p);
            }
        }
        begin = end;
    }
    return result;
}

std::vector<AngleGroup> groupByAngle(std::span<const SteadyPoint> points) {
    std::vector<AngleGroup> groups;
    for (std::size_t k = 0; k < points.size(); ++k) {
        const double angle = points[k].angle;
        auto same = std::find_if(groups.begin(), groups.end(), [&](const AngleGroup& g) {
            return std::isnan(angle) ? std::isnan(g.angle) : std::fabs(g.angle - angle) < 0.5;
        });
        if (same == groups.end()) {
            groups.push_back({angle, {}, {}, {}});
            same = groups.end() - 1;
        }
        same->points.push_back(k);
    }
    for (auto& g : groups) {
        std::vector<double> mass, lift, drag;
        for (std::size_t k : g.points) mass.push_back(points[k].mass.mean), lift.push_back(points[k].lift.mean), drag.push_back(points[k].drag.mean);
        g.lift = fitLine(mass, lift, {}, false, 2);
        g.drag = fitLine(mass, drag, {}, false, 2);
    }
    return groups;
}

}  // namespace furrow::gui
