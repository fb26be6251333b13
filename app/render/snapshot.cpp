// furrow — building a RenderSnapshot from a World (no GL here).
#include "snapshot.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace furrow::render {

namespace {

struct Named {
    const char* name;
    int value;
};
constexpr Named kColorings[] = {{"none", static_cast<int>(GrainColoring::uniform)},
                                {"speed", static_cast<int>(GrainColoring::speedLab)},
                                {"speed-plow", static_cast<int>(GrainColoring::speedPlow)},
                                {"spin", static_cast<int>(GrainColoring::spin)},
                                {"force", static_cast<int>(GrainColoring::contactForce)},
                                {"contacts", static_cast<int>(GrainColoring::contactCount)},
                                {"size", static_cast<int>(GrainColoring::size)},
                                {"awake", static_cast<int>(GrainColoring::awake)}};

template <size_t N>
std::string names(const Named (&table)[N]) {
    std::string out;
    for (const auto& n : table) out += (out.empty() ? "" : ", ") + std::string(n.name);
    return out;
}

/// The q-quantile of finite values (q in [0, 1]); fallback if there are none.
double quantile(std::vector<float> values, double q, double fallback) {
    values.erase(std::remove_if(values.begin(), values.end(), [](float v) { return !std::isfinite(v); }), values.end());
    if (values.empty()) return fallback;
    const auto k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    return values[k];
}

/// Fills a scale's range: given bounds win; otherwise robust quantiles of the values.
void fitRange(ColorScale& scale, const std::vector<float>& values, std::optional<double> low, std::optional<double> high,
              double lowQuantile, double highQuantile) {
    double hi = high ? *high : quantile(values, highQuantile, 1.0);
    double lo = low ? *low : quantile(values, lowQuantile, 0.0);
    if (scale.log) {
        if (!(hi > 0)) hi = 1;
        if (!low) {
            // The smallest positive value worth showing: three decades under the top, or the quantile.
            std::vector<float> positive;
            for (float v : values)
                if (v > 0) positive.push_back(v);
            lo = std::max(quantile(positive, lowQuantile, hi * 1e-3), hi * 1e-3);
        }
        if (!(lo > 0) || lo >= hi) lo = hi * 1e-3;
    }
    if (!(hi > lo)) {  // all values equal: centre them on a range of +-10 %
        const double half = lo != 0 ? 0.1 * std::fabs(lo) : 0.5;
        hi = lo + half;
        lo = scale.log ? lo / 1.2 : lo - half;
    }
    scale.low = static_cast<float>(lo);
    scale.high = static_cast<float>(hi);
}

/// Bilinear interpolation of a cell-centred array at frame point (x, y); false outside the grid.
bool sample(const CoarseGrainFields& f, const std::vector<double>& a, double x, double y, double& out) {
    const auto& s = f.settings;
    const double gx = (x - s.originX) / s.cellSize - 0.5, gy = (y - s.originY) / s.cellSize - 0.5;
    if (!(gx >= 0 && gy >= 0 && gx <= s.nx - 1 && gy <= s.ny - 1)) return false;
    const int i = std::min(static_cast<int>(gx), s.nx - 2), j = std::min(static_cast<int>(gy), s.ny - 2);
    const double fx = gx - i, fy = gy - j;
    out = (1 - fx) * (1 - fy) * a[f.index(i, j)] + fx * (1 - fy) * a[f.index(i + 1, j)] + (1 - fx) * fy * a[f.index(i, j + 1)] +
          fx * fy * a[f.index(i + 1, j + 1)];
    return true;
}

}  // namespace

bool parseGrainColoring(const std::string& name, GrainColoring& coloring) {
    for (const auto& n : kColorings)
        if (name == n.name) {
            coloring = static_cast<GrainColoring>(n.value);
            return true;
        }
    return false;
}

bool parseField(const std::string& name, const FieldInfo*& field) {
    if (name == "none") {
        field = nullptr;
        return true;
    }
    field = findFieldOption(name);
    return field != nullptr;
}

std::string grainColoringNames() { return names(kColorings); }

Camera defaultCamera(const World& world, double aspect) {
    const State& s = world.state();
    const double length = world.model().scene.domain.length;
    Camera camera;
    const double bottom = -1.5;  // the floor grains are centred on y = 0
    if (s.plowDiskCount > 0) {
        // Hold the frame that fits the blade at its working depth, so the camera does not move while
        // the plow is lowered; the tip sits left of centre, the mound ahead of it stays in view.
        // Disk x is wrapped into [0, L) but tipX is not: measure the top disk from the tip.
        double topY = -1e300, topX = s.plow.tipX;
        for (int b = s.firstPlowDisk(); b < s.bodyCount(); ++b)
            if (s.y[static_cast<size_t>(b)] > topY) {
                topY = s.y[static_cast<size_t>(b)];
                double ahead = s.x[static_cast<size_t>(b)] - s.plow.tipX;
                ahead -= length * std::nearbyint(ahead / length);
                topX = s.plow.tipX + ahead;
            }
        const double rise = topY - s.plow.tipY;
        double top = std::max(s.plow.targetTipY + rise + 2.0, s.bedSurfaceHeight + 4.0);
        top += 0.1 * (top - bottom);  // room for the overlay panels above the blade
        const double height = top - bottom;
        camera.width = height * aspect;
        camera.centerY = 0.5 * (top + bottom);
        const double direction = s.plow.velocityX >= 0 ? 1.0 : -1.0;
        camera.centerX = 0.5 * (s.plow.tipX + topX) + direction * 0.12 * camera.width;
        return camera;
    }
    if (!world.model().scene.grains.explicitGrains.empty() && s.grainCount > 0) {
        // Listed grains (the teaching demos): frame the grains themselves, with a margin, and the floor
        // under them, so a sliding disk or a bouncing pair stays in view. x across the period from grain 0.
        double left = 1e300, right = -1e300, low = 1e300, high = -1e300;
        for (int b = 0; b < s.grainCount; ++b) {
            const auto k = static_cast<size_t>(b);
            double dx = s.x[k] - s.x[0];
            dx -= length * std::nearbyint(dx / length);
            left = std::min(left, s.x[0] + dx - s.radius[k]);
            right = std::max(right, s.x[0] + dx + s.radius[k]);
            low = std::min(low, s.y[k] - s.radius[k]);
            high = std::max(high, s.y[k] + s.radius[k]);
        }
        const bool floor = world.model().scene.domain.floor != FloorKind::none;
        if (floor) low = std::min(low, bottom);  // a strip of the floor (grains or flat wall) in view
        const double margin = 2.0, minimumHeight = 4.0;
        const double height = std::max({high - low + (floor ? margin : 2 * margin), (right - left + 2 * margin) / aspect, minimumHeight});
        camera.width = height * aspect;
        camera.centerX = 0.5 * (left + right);
        camera.centerY = floor ? low + 0.5 * height : 0.5 * (low + high);
        return camera;
    }
    // No plow: the whole period, from the floor to above the highest grain.
    double top = 1.0;
    for (int b = 0; b < s.grainCount; ++b)
        top = std::max(top, s.y[static_cast<size_t>(b)] + s.radius[static_cast<size_t>(b)]);
    top += 2.0;
    camera.width = std::max(length, (top - bottom) * aspect);
    camera.centerX = 0.5 * length;
    camera.centerY = bottom + 0.5 * camera.width / aspect;
    return camera;
}

CoarseGrainSettings fieldGridFor(const World& world, const Camera& camera, double aspect, double cellSize, double width) {
    const State& s = world.state();
    const double length = world.model().scene.domain.length;
    CoarseGrainSettings grid;
    grid.frame = CoarseGrainFrame::plow;
    grid.cellSize = cellSize;
    grid.width = width;
    const double viewWidth = std::min(camera.width, length);
    grid.nx = std::max(2, static_cast<int>(std::floor(viewWidth / cellSize)));
    const double height = camera.width / aspect;
    const double bottom = std::max(camera.centerY - 0.5 * height, -1.0);
    grid.ny = std::max(2, static_cast<int>(std::ceil((camera.centerY + 0.5 * height - bottom) / cellSize)));
    grid.originX = camera.centerX - 0.5 * grid.nx * cellSize - s.plow.tipX;  // plow frame: x - tip x
    grid.originY = bottom;
    return grid;
}

std::vector<Polyline> traceStreamlines(const CoarseGrainFields& f, double seedX, double yLow, double yHigh, int seeds,
                                       double emptyPackingFraction) {
    std::vector<Polyline> lines;
    if (f.samples == 0 || seeds <= 0) return lines;
    const auto& s = f.settings;
    const double ds = 0.25 * s.cellSize;  // arc-length step
    const double maxLength = 3.0 * (s.nx + s.ny) * s.cellSize;
    // The flow is "stopped" below a small fraction of the fastest speed on the grid.
    double fastest = 0;
    for (size_t k = 0; k < f.velocityX.size(); ++k) fastest = std::max(fastest, std::hypot(f.velocityX[k], f.velocityY[k]));
    const double slowest = 0.02 * fastest;
    auto direction = [&](double x, double y, double& dx, double& dy) {
        double vx, vy, phi;
        if (!sample(f, f.velocityX, x, y, vx) || !sample(f, f.velocityY, x, y, vy) || !sample(f, f.packingFraction, x, y, phi))
            return false;
        const double speed = std::hypot(vx, vy);
        if (phi < emptyPackingFraction || speed < slowest || speed == 0) return false;
        dx = vx / speed;
        dy = vy / speed;
        return true;
    };
    for (int k = 0; k < seeds; ++k) {
        double x = seedX, y = yLow + (yHigh - yLow) * (k + 0.5) / seeds;
        Polyline line;
        line.x.push_back(static_cast<float>(x));
        line.y.push_back(static_cast<float>(y));
        for (double travelled = 0; travelled < maxLength; travelled += ds) {
            double dx, dy, mx, my;
            if (!direction(x, y, dx, dy)) break;
            if (!direction(x + 0.5 * ds * dx, y + 0.5 * ds * dy, mx, my)) break;  // RK2 (midpoint)
            x += ds * mx;
            y += ds * my;
            line.x.push_back(static_cast<float>(x));
            line.y.push_back(static_cast<float>(y));
        }
        if (line.x.size() > 4) lines.push_back(std::move(line));
    }
    return lines;
}

RenderSnapshot makeSnapshot(const World& world, const SnapshotSettings& settings, const Camera& camera,
                            const CoarseGrainFields* fields) {
    const State& s = world.state();
    const SceneParams& scene = world.model().scene;
    RenderSnapshot snap;
    snap.domainLength = scene.domain.length;
    snap.time = s.time;
    snap.step = s.step;
    snap.caption = settings.caption;
    snap.camera = camera;
    snap.flatWall = scene.domain.floor == FloorKind::flatWall;

    const auto grains = static_cast<size_t>(s.grainCount);
    snap.grainX.resize(grains);
    snap.grainY.resize(grains);
    snap.grainRadius.resize(grains);
    for (size_t i = 0; i < grains; ++i) {
        snap.grainX[i] = static_cast<float>(s.x[i]);
        snap.grainY[i] = static_cast<float>(s.y[i]);
        snap.grainRadius[i] = static_cast<float>(s.radius[i]);
    }
    for (int b = s.grainCount; b < s.firstPlowDisk(); ++b) {
        snap.floorX.push_back(static_cast<float>(s.x[static_cast<size_t>(b)]));
        snap.floorY.push_back(static_cast<float>(s.y[static_cast<size_t>(b)]));
        snap.floorRadius.push_back(static_cast<float>(s.radius[static_cast<size_t>(b)]));
    }
    snap.hasPlow = s.plowDiskCount > 0;
    for (int b = s.firstPlowDisk(); b < s.bodyCount(); ++b) {
        snap.plowX.push_back(static_cast<float>(s.x[static_cast<size_t>(b)]));
        snap.plowY.push_back(static_cast<float>(s.y[static_cast<size_t>(b)]));
        snap.plowRadius.push_back(static_cast<float>(s.radius[static_cast<size_t>(b)]));
    }
    snap.plowTipX = s.plow.tipX;
    snap.plowTipY = s.plow.tipY;

    // Grain colours: the quantity per grain, then a robust range (1 % to 99 %) unless one is given.
    const bool withField = settings.field && fields && fields->samples > 0;
    GrainColoring coloring = withField ? GrainColoring::uniform : settings.coloring;
    snap.grainsUniform = coloring == GrainColoring::uniform;
    if (!snap.grainsUniform) {
        auto& value = snap.grainValue;
        value.assign(grains, 0.f);
        auto& scale = snap.grainScale;
        scale.map = settings.grainMap.value_or(coloring == GrainColoring::spin ? ColorMap::coolwarm : ColorMap::viridis);
        std::optional<double> low = settings.grainLow, high = settings.grainHigh;
        double lowQ = 0.01, highQ = 0.99;
        switch (coloring) {
            case GrainColoring::speedLab:
            case GrainColoring::speedPlow: {
                const bool plowFrame = coloring == GrainColoring::speedPlow;
                const double ux = plowFrame ? s.plow.velocityX : 0.0, uy = plowFrame ? s.plow.velocityY : 0.0;
                for (size_t i = 0; i < grains; ++i) value[i] = static_cast<float>(std::hypot(s.vx[i] - ux, s.vy[i] - uy));
                scale.label = plowFrame ? "speed, plow frame [sqrt(g d)]" : "speed, lab frame [sqrt(g d)]";
                if (!low) low = 0.0;
                break;
            }
            case GrainColoring::spin: {
                for (size_t i = 0; i < grains; ++i) value[i] = static_cast<float>(s.spin[i]);
                scale.label = "spin [sqrt(g/d)], counter-clockwise > 0";
                if (!low && !high) {  // symmetric about zero, so white means no rotation
                    std::vector<float> magnitude(value.size());
                    for (size_t i = 0; i < grains; ++i) magnitude[i] = std::fabs(value[i]);
                    const double m = std::max(quantile(magnitude, 0.98, 1.0), 1e-6);
                    low = -m;
                    high = m;
                }
                break;
            }
            case GrainColoring::contactForce: {
                world.forEachContact([&](const ContactRecord& c) {
                    const auto magnitude = static_cast<float>(std::hypot(c.forceX, c.forceY));
                    value[static_cast<size_t>(c.bodyA)] += magnitude;
                    if (c.bodyB >= 0 && c.bodyB < s.grainCount) value[static_cast<size_t>(c.bodyB)] += magnitude;
                });
                scale.label = "contact force, sum of |F| [m g]";
                if (!low) low = 0.0;
                break;
            }
            case GrainColoring::contactCount: {
                std::vector<std::int32_t> counts;
                world.contactCounts(counts);
                for (size_t i = 0; i < grains && i < counts.size(); ++i) value[i] = static_cast<float>(counts[i]);
                scale.label = "contacts";
                if (!low) low = 0.0;
                if (!high) high = std::max(4.0, quantile(value, 1.0, 4.0));
                break;
            }
            case GrainColoring::size:
                for (size_t i = 0; i < grains; ++i) value[i] = static_cast<float>(2 * s.radius[i]);
                scale.label = "diameter [d]";
                lowQ = 0;
                highQ = 1;
                break;
            case GrainColoring::awake:
                // numerics.activity = "adaptive": asleep grains are not integrated (quiet_steps = -1).
                for (size_t i = 0; i < grains; ++i)
                    value[i] = i < s.quietSteps.size() && s.quietSteps[i] == kAsleep ? 0.f : 1.f;
                scale.label = "awake (1) or asleep (0)";
                low = 0.0;
                high = 1.0;
                break;
            case GrainColoring::uniform: break;
        }
        fitRange(scale, value, low, high, lowQ, highQ);
    }

    // The field: per-cell values in the lab frame, blank where there is (almost) no material.
    if (withField) {
        const auto& f = *fields;
        FieldImage image;
        image.nx = f.nx();
        image.ny = f.ny();
        image.cellSize = f.settings.cellSize;
        image.originX = f.settings.originX + (f.settings.frame == CoarseGrainFrame::plow ? s.plow.tipX : 0.0);
        image.originY = f.settings.originY;
        image.value.resize(f.packingFraction.size());
        auto& scale = image.scale;
        const FieldInfo& field = *settings.field;
        scale.log = settings.fieldLog.value_or(field.logScale);
        if (!parseColorMap(field.colorMap, scale.map)) scale.map = ColorMap::viridis;
        if (settings.fieldMap) scale.map = *settings.fieldMap;
        scale.label = field.caption();
        for (size_t k = 0; k < image.value.size(); ++k)
            image.value[k] = f.packingFraction[k] < settings.emptyPackingFraction ? std::numeric_limits<float>::quiet_NaN()
                                                                                  : static_cast<float>(field.value(f, k));
        fitRange(scale, image.value, settings.fieldLow, settings.fieldHigh, 0.02, scale.log ? 0.995 : 0.98);
        snap.field = std::move(image);
    }

    // Streamlines: seeded on a vertical line near the upstream (front) edge of the grid, through the bed.
    if (settings.streamlines && fields && fields->samples > 0 && snap.hasPlow) {
        const auto& g = fields->settings;
        const bool forward = s.plow.velocityX >= 0;
        const double seedX = forward ? g.originX + (g.nx - 1.5) * g.cellSize : g.originX + 1.5 * g.cellSize;
        const double surface = s.bedSurfaceHeight > 0 ? s.bedSurfaceHeight : world.measureSurfaceHeight();
        // From one blade height below the tip (the flow deeper down is a plain translation) to the surface.
        double rise = 0;
        for (int b = s.firstPlowDisk(); b < s.bodyCount(); ++b) rise = std::max(rise, s.y[static_cast<size_t>(b)] - s.plow.tipY);
        const double low = std::max({g.originY, 0.5, s.plow.tipY - std::max(rise, 2.0)});
        auto lines = traceStreamlines(*fields, seedX, low, surface - 0.5, settings.streamlineSeeds,
                                      settings.emptyPackingFraction);
        const double shift = g.frame == CoarseGrainFrame::plow ? s.plow.tipX : 0.0;
        for (auto& line : lines)
            for (auto& x : line.x) x = static_cast<float>(x + shift);
        snap.streamlines = std::move(lines);
    }
    return snap;
}

}  // namespace furrow::render
