// furrow — surface.csv and the ripples of summary.json (see surface.h).
#include "surface.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "furrow/plot/plot.h"
#include "furrow/plot/raster.h"
#include "json_text.h"

namespace furrow {

int surfaceColumns(const SceneParams& scene) {
    const double wanted = scene.domain.length / scene.measurement.profileBinWidth;
    int columns = 8;
    while (columns < wanted) columns *= 2;
    return columns;
}

int lapOf(const State& state, const SceneParams& scene) {
    if (state.plowDiskCount == 0 || scene.plow.speed == 0) return 0;
    const double travelled = (state.plow.tipX - scene.plow.startX) * (scene.plow.speed > 0 ? 1.0 : -1.0);
    // A hair of slack: the tip's x is a sum of v dt steps, so a whole lap may land a rounding short.
    return static_cast<int>(std::floor(travelled / scene.domain.length + 1e-9));
}

LapProfile measureLap(const State& state, const SceneParams& scene, int lap, int columns) {
    LapProfile profile;
    profile.lap = lap;
    profile.time = state.time;
    const double length = scene.domain.length, width = length / columns;
    profile.height.assign(static_cast<size_t>(columns), -1e300);
    for (int i = 0; i < state.grainCount; ++i) {
        double x = state.x[i];
        x -= length * std::floor(x / length);
        const int c = std::min(columns - 1, static_cast<int>(x / width));
        profile.height[static_cast<size_t>(c)] = std::max(profile.height[static_cast<size_t>(c)], state.y[i] + state.radius[i]);
    }
    // An empty column (a hole to the floor) is at the floor: 0.
    for (double& h : profile.height)
        if (h < -1e299) h = 0.0;
    profile.road.assign(static_cast<size_t>(columns), 1);
    if (state.plowDiskCount > 0) {
        const double alpha = scene.plow.angleOfAttack * std::numbers::pi / 180.0;
        const double reach = scene.plow.bladeLength * std::cos(alpha);  // the upper edge ahead of the tip (< 0: behind)
        const double sign = scene.plow.speed >= 0 ? 1.0 : -1.0;
        // The free blade's small heap sits under its front face; a fixed margin covers it (the fixed plow's
        // mound reaches further: its road is then only the bed far from the blade).
        const double behind = 3.0 + std::max(0.0, -reach * sign), ahead = std::max(0.0, reach * sign) + 5.0;
        for (int c = 0; c < columns; ++c) {
            double offset = (c + 0.5) * width - state.plow.tipX;  // column centre from the tip, along the motion
            offset -= length * std::nearbyint(offset / length);
            offset *= sign;
            if (offset > -behind && offset < ahead) profile.road[static_cast<size_t>(c)] = 0;
        }
    }
    return profile;
}

std::string surfaceCsv(const SurfaceRecord& record) {
    std::string text = "lap,time,x,h,road\n";
    char line[128];
    for (const auto& lap : record.laps)
        for (int c = 0; c < record.columns; ++c) {
            std::snprintf(line, sizeof line, "%d,%.17g,%.17g,%.17g,%d\n", lap.lap, lap.time, record.columnX(c),
                          lap.height[static_cast<size_t>(c)], lap.road[static_cast<size_t>(c)]);
            text += line;
        }
    return text;
}

SurfaceRecord readSurfaceCsv(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot read " + path.string());
    std::string line;
    std::getline(in, line);
    if (line != "lap,time,x,h,road") throw std::runtime_error(path.string() + ": line 1 is not the header lap,time,x,h,road");
    SurfaceRecord record;
    double lastX = 0;
    int lineNumber = 1;
    while (std::getline(in, line)) {
        ++lineNumber;
        if (line.empty()) continue;
        int lap = 0, road = 0;
        double time = 0, x = 0, h = 0;
        if (std::sscanf(line.c_str(), "%d,%lf,%lf,%lf,%d", &lap, &time, &x, &h, &road) != 5)
            throw std::runtime_error(path.string() + ": line " + std::to_string(lineNumber) + " is not lap,time,x,h,road");
        if (record.laps.empty() || record.laps.back().lap != lap) record.laps.push_back({lap, time, {}, {}});
        record.laps.back().height.push_back(h);
        record.laps.back().road.push_back(static_cast<std::uint8_t>(road != 0));
        lastX = x;
    }
    if (record.laps.empty()) return record;
    record.columns = static_cast<int>(record.laps.front().height.size());
    for (const auto& lap : record.laps)
        if (static_cast<int>(lap.height.size()) != record.columns)
            throw std::runtime_error(path.string() + ": lap " + std::to_string(lap.lap) + " has " + std::to_string(lap.height.size()) +
                                     " columns, lap " + std::to_string(record.laps.front().lap) + " has " + std::to_string(record.columns));
    // The last column's centre is at (N - ½) L / N.
    record.length = lastX * record.columns / (record.columns - 0.5);
    return record;
}

SurfaceRipples analyzeSurface(const SurfaceRecord& record, double lapTime, double smoothing, double direction) {
    SurfaceRipples out;
    out.smoothing = smoothing;
    out.lapTime = lapTime;
    std::vector<double> amplitudes;
    std::vector<std::vector<double>> smoothed;
    for (size_t i = 0; i < record.laps.size(); ++i) {
        const auto& lap = record.laps[i];
        smoothed.push_back(smoothProfile(lap.height, record.length, smoothing, lap.road));
        out.lap.push_back(lap.lap);
        out.time.push_back(lap.time);
        out.measures.push_back(measureRipples(smoothed[i], record.length, lap.road));
        amplitudes.push_back(out.measures.back().amplitude);
        RippleDrift drift;
        if (i > 0) {
            drift = rippleDrift(smoothed[i - 1], smoothed[i], record.length, record.laps[i - 1].road, lap.road);
            drift.shift *= direction < 0 ? -1.0 : 1.0;
        }
        out.drifts.push_back(drift);
    }
    // From lap 1: the first pass takes the bed from its preparation to the blade's own roughness, a jump that
    // is there below the onset as above it; the laps after it amplify that pattern or smooth it out.
    out.growth = rippleGrowth(out.lap, amplitudes, lapTime, 1);
    // The drift per lap: the stacked correlation of the consecutive laps from lap 1 -> 2 on, its error by
    // the jackknife over those pairs (each left out in turn).
    std::vector<ProfilePair> pairs;
    for (size_t i = 1; i < record.laps.size(); ++i)
        if (out.drifts[i].valid && record.laps[i - 1].lap >= 1 && record.laps[i].lap == record.laps[i - 1].lap + 1)
            pairs.push_back({smoothed[i - 1], smoothed[i], record.laps[i - 1].road, record.laps[i].road});
    out.driftPairs = static_cast<int>(pairs.size());
    const double sign = direction < 0 ? -1.0 : 1.0;
    const RippleDrift stacked = stackedDrift(pairs, record.length);
    if (stacked.valid) {
        out.driftPerLap = sign * stacked.shift;
        out.driftCorrelation = stacked.correlation;
        if (pairs.size() >= 3) {
            const double n = static_cast<double>(pairs.size());
            double squares = 0;
            for (size_t leave = 0; leave < pairs.size(); ++leave) {
                std::vector<ProfilePair> others;
                for (size_t j = 0; j < pairs.size(); ++j)
                    if (j != leave) others.push_back(pairs[j]);
                double shift = stackedDrift(others, record.length).shift - stacked.shift;
                shift -= record.length * std::round(shift / record.length);  // the same branch of the period
                squares += shift * shift;
            }
            out.driftPerLapError = std::sqrt((n - 1) / n * squares);
        }
    } else {
        out.driftPairs = 0;
    }
    return out;
}

std::string ripplesJson(const SurfaceRipples& r) {
    std::ostringstream json;
    auto list = [&](const char* name, auto value) {
        json << "    " << jsonString(name) << ": [";
        for (size_t i = 0; i < r.measures.size(); ++i) json << (i ? ", " : "") << jsonNumber(value(i));
        json << "],\n";
    };
    const double nan = std::nan("");
    json << "{\n";
    json << "    \"laps\": " << r.measures.size() << ",\n";
    json << "    \"smoothing\": " << jsonNumber(r.smoothing) << ",\n";
    list("lap", [&](size_t i) { return r.lap[i]; });
    list("time", [&](size_t i) { return r.time[i]; });
    list("amplitude", [&](size_t i) { return r.measures[i].amplitude; });
    list("wavelength", [&](size_t i) { return r.measures[i].dominantWavelength; });
    list("mode_amplitude", [&](size_t i) { return r.measures[i].modeAmplitude; });
    list("drift", [&](size_t i) { return r.drifts[i].valid ? r.drifts[i].shift : nan; });
    list("drift_correlation", [&](size_t i) { return r.drifts[i].valid ? r.drifts[i].correlation : nan; });
    const auto& g = r.growth;
    const size_t last = r.measures.size();
    json << "    \"initial_amplitude\": " << jsonNumber(last >= 2 ? r.measures[1].amplitude : 0.0) << ",\n";
    json << "    \"final_amplitude\": " << jsonNumber(last ? r.measures[last - 1].amplitude : 0.0) << ",\n";
    json << "    \"final_wavelength\": " << jsonNumber(last ? r.measures[last - 1].dominantWavelength : 0.0) << ",\n";
    json << "    \"growth_rate_per_lap\": " << jsonNumber(g.ratePerLap) << ",\n";
    json << "    \"growth_rate_per_lap_error\": " << jsonNumber(g.rateError) << ",\n";
    json << "    \"growth_rate\": " << jsonNumber(g.ratePerTime) << ",\n";
    json << "    \"growth_r_squared\": " << jsonNumber(g.rSquared) << ",\n";
    json << "    \"growth_laps\": " << g.laps << ",\n";
    json << "    \"growth_valid\": " << (g.valid ? "true" : "false") << ",\n";
    const bool drift = r.driftPairs > 0;
    json << "    \"drift_per_lap\": " << jsonNumber(drift ? r.driftPerLap : nan) << ",\n";
    json << "    \"drift_per_lap_error\": " << jsonNumber(r.driftPairs >= 3 ? r.driftPerLapError : nan) << ",\n";
    json << "    \"drift_speed\": " << jsonNumber(drift && r.lapTime > 0 ? r.driftPerLap / r.lapTime : nan) << ",\n";
    json << "    \"drift_speed_error\": " << jsonNumber(r.driftPairs >= 3 && r.lapTime > 0 ? r.driftPerLapError / r.lapTime : nan) << ",\n";
    json << "    \"drift_correlation_mean\": " << jsonNumber(drift ? r.driftCorrelation : nan) << ",\n";
    json << "    \"drift_pairs\": " << r.driftPairs << ",\n";
    json << "    \"method\": \"profiles: column tops smoothed by a Gaussian of the stated width (0: none) over the road; amplitude: rms "
            "of h - mean over the road columns (the blade's window left out); wavelength: L / k of the strongest Fourier mode of "
            "the lap's profile; growth: least-squares slope of ln amplitude against lap over the recorded laps from lap 1 (lap 0, "
            "the prepared bed, is listed but not fitted: the first pass rewrites it); drift: per pair of consecutive laps the shift along the plow's motion maximising the normalised "
            "cross-correlation of their profiles over the columns road in both (off the column grid, on the profiles' Fourier "
            "modes); drift_per_lap maximises the mean correlation of the pairs from lap 1 -> 2 on (stacked), its error the "
            "jackknife over those pairs; drift speed = drift per lap / lap time (a shift is known modulo the wavelength: the "
            "match nearest to the best)\"\n";
    json << "  }";
    return json.str();
}

void writeSurfacePicture(const SurfaceRecord& record, const std::string& path, int width, int height) {
    if (record.laps.empty() || record.columns == 0) throw plot::PlotError(path + ": no laps recorded (surface.csv is empty)");
    // The colour range: the largest deviation from its lap's road mean.
    std::vector<double> means;
    double range = 0;
    for (const auto& lap : record.laps) {
        const RippleMeasure m = measureRipples(lap.height, record.length, lap.road);
        means.push_back(m.mean);
        for (int c = 0; c < record.columns; ++c)
            if (lap.road[static_cast<size_t>(c)]) range = std::max(range, std::fabs(lap.height[static_cast<size_t>(c)] - m.mean));
    }
    if (!(range > 0)) range = 1.0;
    const double firstLap = record.laps.front().lap, lastLap = record.laps.back().lap;
    // Axes from the plot library; the corners as an invisible series give the layout its data range.
    const double cornerX[2] = {0.0, record.length}, cornerY[2] = {firstLap - 0.5, lastLap + 0.5};
    plot::Figure figure;
    figure.title = "washboard: bed surface h - mean, once per lap";
    figure.xLabel = "x [d]";
    figure.yLabel = "lap";
    figure.xRange = {0.0, record.length};
    figure.yRange = {firstLap - 0.5, lastLap + 0.5};
    figure.series.push_back(plot::Series{"", cornerX, cornerY, 2, plot::rgba(0, 0, 0, 0), plot::Series::Style::points, 0.f});
    char note[160];
    std::snprintf(note, sizeof note, "colour: h - mean, blue -%.2f d to red +%.2f d; grey: blade window", range, range);
    figure.notes.push_back(note);
    figure.legend = plot::LegendPlace::none;
    const int textScale = width < 900 ? 1 : 2;
    plot::Layout layout = plot::layoutFigure(figure, {{0, 0}, {static_cast<float>(width), static_cast<float>(height)}},
                                             plot::bitmapTextMetrics(textScale), plot::paperTheme());
    if (!layout.valid) throw plot::PlotError(path + ": the picture is too small");
    // Cells after the frame's fill, under the grid and axes.
    std::vector<plot::Primitive> cells;
    auto colour = [](double t) {  // t in [-1, 1]: blue, white, red
        t = std::clamp(t, -1.0, 1.0);
        const double low[3] = {59, 76, 192}, mid[3] = {240, 240, 240}, high[3] = {180, 4, 38};
        const double* end = t < 0 ? low : high;
        const double u = std::fabs(t);
        return plot::rgba(static_cast<unsigned>(mid[0] + u * (end[0] - mid[0])), static_cast<unsigned>(mid[1] + u * (end[1] - mid[1])),
                          static_cast<unsigned>(mid[2] + u * (end[2] - mid[2])));
    };
    for (size_t l = 0; l < record.laps.size(); ++l) {
        const auto& lap = record.laps[l];
        const float top = layout.toY(lap.lap + 0.5), bottom = layout.toY(lap.lap - 0.5);
        for (int c = 0; c < record.columns; ++c) {
            plot::Primitive cell;
            cell.kind = plot::Primitive::Kind::fillRect;
            const float left = layout.toX(c * record.length / record.columns), right = layout.toX((c + 1) * record.length / record.columns);
            cell.points = {{left, top}, {right + 0.5f, bottom + 0.5f}};
            cell.color = lap.road[static_cast<size_t>(c)] ? colour((lap.height[static_cast<size_t>(c)] - means[l]) / range)
                                                           : plot::rgba(150, 150, 150);
            cells.push_back(cell);
        }
    }
    auto frame = std::find_if(layout.primitives.begin(), layout.primitives.end(), [](const plot::Primitive& p) { return p.background; });
    const auto at = frame == layout.primitives.end() ? layout.primitives.begin() : frame + 1;
    layout.primitives.insert(at, cells.begin(), cells.end());
    plot::Image image;
    image.width = width;
    image.height = height;
    image.rgba.assign(static_cast<size_t>(width) * height * 4, 255);
    plot::rasterize(layout.primitives, image, textScale);
    plot::writePng(path, image);
}

}  // namespace furrow
