// furrow — the figures of a sweep (see sweep_figures.h).
#include "sweep_figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "command.h"
#include "furrow/analysis/fit.h"
#include "furrow/analysis/friction.h"
#include "furrow/analysis/rheology.h"
#include "furrow/plot/plot.h"
#include "furrow/plot/raster.h"
#include "outputs.h"
#include "rheology.h"

namespace furrow {

namespace fs = std::filesystem;

namespace {

constexpr int kWidth = 1280, kHeight = 860;

/// How a swept key reads in a legend: its symbol, and its unit.
struct KeyWords {
    std::string symbol, unit;
};
KeyWords keyWords(const std::string& key) {
    if (key == "plow.angle") return {"alpha", "deg"};
    if (key == "plow.speed") return {"v", "sqrt(g d)"};
    if (key == "plow.tip_depth") return {"depth", "d"};
    if (key == "material.friction") return {"mu", ""};
    if (key == "material.restitution") return {"e", ""};
    if (key == "preparation.seed") return {"seed", ""};
    return {key, ""};
}

std::string legendValue(const std::string& key, const std::string& value) {
    const KeyWords w = keyWords(key);
    return w.symbol + " = " + value + (w.unit.empty() || w.unit == "deg" ? "" : " " + w.unit);
}

double numberOf(const SweepTableRow& row, const std::string& column) {
    const auto it = row.numbers.find(column);
    return it == row.numbers.end() ? std::nan("") : it->second;
}

int keyIndex(const SweepPlan& plan, const std::string& key) {
    const auto it = std::find(plan.keys.begin(), plan.keys.end(), key);
    return it == plan.keys.end() ? -1 : static_cast<int>(it - plan.keys.begin());
}

/// Series data kept alive while the figure is drawn (plot::Series points into these).
struct Columns {
    std::vector<double> x, xError, y, yError;
};

/// The finished points grouped by the value of one swept key (in the order the values first appear);
/// one group of all points if the key is not swept.
struct Group {
    std::string label;
    std::vector<const SweepTableRow*> rows;
};
std::vector<Group> groupBy(const SweepPlan& plan, const std::vector<SweepTableRow>& rows, const std::string& key) {
    std::vector<Group> groups;
    const int k = keyIndex(plan, key);
    for (const auto& row : rows) {
        if (!row.done) continue;
        const std::string label = k < 0 ? std::string() : legendValue(key, row.values[static_cast<std::size_t>(k)]);
        auto it = std::find_if(groups.begin(), groups.end(), [&](const Group& g) { return g.label == label; });
        if (it == groups.end()) groups.push_back({label, {}}), it = groups.end() - 1;
        it->rows.push_back(&row);
    }
    // Numeric keys in increasing order of their value.
    auto value = [&](const Group& g) { return k < 0 || g.rows.empty() ? 0.0 : std::strtod(g.rows[0]->values[static_cast<std::size_t>(k)].c_str(), nullptr); };
    std::stable_sort(groups.begin(), groups.end(), [&](const Group& a, const Group& b) { return value(a) < value(b); });
    return groups;
}

plot::Series::Marker markerFor(std::size_t k) {
    static constexpr plot::Series::Marker markers[] = {plot::Series::Marker::circle, plot::Series::Marker::square,
                                                       plot::Series::Marker::diamond, plot::Series::Marker::triangle};
    return markers[k % 4];
}

/// What the figures of this sweep vary, in words: "alpha = 15 ... 90", for the titles.
std::string sweptWords(const SweepPlan& plan) {
    std::string text;
    for (const auto& key : plan.keys) text += (text.empty() ? "" : ", ") + keyWords(key).symbol;
    return text.empty() ? "one point" : "swept: " + text;
}

class FigureWriter {
public:
    FigureWriter(const fs::path& dir) : dir_(dir) {}
    void write(const std::string& name, const plot::Figure& figure) {
        try {
            fs::create_directories(dir_);
            plot::writePng((dir_ / (name + ".png")).string(), plot::render(figure, kWidth, kHeight));
            writeFileAtomic((dir_ / (name + ".csv")).string(), plot::figureCsv(figure));
        } catch (const std::exception& error) {
            throw CommandError(exitcode::ioFailure, std::string("writing figure ") + name + ": " + error.what());
        }
        written.push_back(name);
    }
    std::vector<std::string> written;

private:
    fs::path dir_;
};

/// F (lift or drag) against M, a series and a fitted line per value of groupKey (Figs. 6 and 7).
void forceVsMass(FigureWriter& out, const SweepPlan& plan, const std::vector<SweepTableRow>& rows, const std::string& name,
                 const std::string& groupKey, const std::string& force, const std::string& title, const std::string& yLabel,
                 bool lineOverAll) {
    const auto groups = groupBy(plan, rows, groupKey);
    std::vector<Columns> data(groups.size());
    plot::Figure figure;
    figure.title = title;
    figure.xLabel = "plowed mass M [m] (area estimate)";
    figure.yLabel = yLabel;
    figure.includeZeroY = true;
    for (std::size_t g = 0; g < groups.size(); ++g) {
        auto& d = data[g];
        for (const auto* row : groups[g].rows) {
            d.x.push_back(numberOf(*row, "plowed_mass_area")), d.xError.push_back(numberOf(*row, "plowed_mass_area_error"));
            d.y.push_back(numberOf(*row, force)), d.yError.push_back(numberOf(*row, force + "_error"));
        }
    }
    for (std::size_t g = 0; g < groups.size(); ++g) {
        auto& d = data[g];
        // One legend entry per group: its marker on its fitted line (or the marker alone without a fit).
        const LineFit fit = fitLine(d.x, d.y);
        plot::Series s{fit.valid ? std::string() : groups[g].label, d.x.data(), d.y.data(), d.x.size(), plot::palette(g),
                       plot::Series::Style::points, 5.f};
        s.xError = d.xError.data(), s.yError = d.yError.data(), s.marker = markerFor(g);
        figure.series.push_back(s);
        if (fit.valid) {
            plot::Line line = plot::fittedLine(groups[g].label.empty() ? "fit" : groups[g].label, fit, plot::palette(g));
            line.legendMarker = s.marker;
            figure.lines.push_back(line);
        }
    }
    // Over all points (Fig. 6): one line, as the paper's "roughly independent of v" would have it.
    Columns all;
    for (const auto& d : data) all.x.insert(all.x.end(), d.x.begin(), d.x.end()), all.y.insert(all.y.end(), d.y.begin(), d.y.end());
    if (lineOverAll && groups.size() > 1) {
        const LineFit fit = fitLine(all.x, all.y);
        if (fit.valid) {
            plot::Line line = plot::fittedLine("all points", fit, plot::rgba(40, 40, 40));
            line.dashed = true;
            figure.lines.push_back(line);
        }
    }
    figure.notes.push_back("error bars: block errors of the steady means; " + sweptWords(plan));
    out.write(name, figure);
}

/// A steady mean against a swept key, a series per value of another key (Figs. 5 and 9).
void meanVsKey(FigureWriter& out, const SweepPlan& plan, const std::vector<SweepTableRow>& rows, const std::string& name,
               const std::string& xKey, const std::string& groupKey, const std::string& column, const std::string& title,
               const std::string& xLabel, const std::string& yLabel, bool includeZero, const std::string& errorNote = "") {
    const auto groups = groupBy(plan, rows, groupKey);
    const int k = keyIndex(plan, xKey);
    // Points that differ only in preparation.seed (replicates) are one x: their mean, with the standard error
    // of the mean over the seeds (one seed: the point's own error), and each seed as a small marker.
    std::vector<Columns> data(groups.size()), seeds(groups.size());
    bool replicated = false;
    plot::Figure figure;
    figure.title = title, figure.xLabel = xLabel, figure.yLabel = yLabel;
    figure.includeZeroY = includeZero;
    for (std::size_t g = 0; g < groups.size(); ++g) {
        auto& d = data[g];
        // In increasing x, so the connecting line reads left to right.
        std::vector<const SweepTableRow*> sorted = groups[g].rows;
        auto xOf = [&](const SweepTableRow* row) { return std::strtod(row->values[static_cast<std::size_t>(k)].c_str(), nullptr); };
        std::stable_sort(sorted.begin(), sorted.end(), [&](auto* a, auto* b) { return xOf(a) < xOf(b); });
        for (std::size_t i = 0; i < sorted.size();) {
            std::size_t j = i;
            std::vector<double> values;
            double ownError = std::nan("");
            for (; j < sorted.size() && xOf(sorted[j]) == xOf(sorted[i]); ++j) {
                const double y = numberOf(*sorted[j], column);
                if (!std::isfinite(y)) continue;
                values.push_back(y);
                ownError = numberOf(*sorted[j], column + "_error");
                seeds[g].x.push_back(xOf(sorted[j])), seeds[g].y.push_back(y);
            }
            if (!values.empty()) {
                d.x.push_back(xOf(sorted[i]));
                if (values.size() == 1) {
                    d.y.push_back(values[0]), d.yError.push_back(ownError);
                } else {
                    replicated = true;
                    double mean = 0, squares = 0;
                    for (double v : values) mean += v;
                    mean /= static_cast<double>(values.size());
                    for (double v : values) squares += (v - mean) * (v - mean);
                    const double n = static_cast<double>(values.size());
                    d.y.push_back(mean), d.yError.push_back(std::sqrt(squares / (n - 1) / n));
                }
            }
            i = j;
        }
    }
    for (std::size_t g = 0; g < groups.size(); ++g) {
        auto& d = data[g];
        const std::string label = groups[g].label.empty() ? std::string("all points") : groups[g].label;
        plot::Series s{label, d.x.data(), d.y.data(), d.x.size(), plot::palette(g), plot::Series::Style::points, 5.f};
        s.yError = d.yError.data(), s.marker = markerFor(g);
        figure.series.push_back(s);
        plot::Series joined{"", d.x.data(), d.y.data(), d.x.size(), plot::palette(g), plot::Series::Style::line, 1.f};
        figure.series.push_back(joined);
    }
    if (replicated)
        for (std::size_t g = 0; g < groups.size(); ++g) {
            plot::Series each{"", seeds[g].x.data(), seeds[g].y.data(), seeds[g].x.size(), plot::palette(g), plot::Series::Style::points, 2.f};
            each.marker = markerFor(g);
            figure.series.push_back(each);
        }
    std::string note = errorNote.empty() ? std::string("error bars: block errors of the steady means") : errorNote;
    // Replicates: a short note (the figure's width holds one line; the seeds' key is in the folder names).
    if (replicated) note = "mean over the seeds, error bars its standard error; small markers: each seed";
    figure.notes.push_back(replicated ? note : note + "; " + sweptWords(plan));
    out.write(name, figure);
}

/// F_D against F_L + M g over every point (Fig. 10): mu_eff through the origin (the analysis library's
/// estimator), a free line, and the per-point ratios of means with their scatter.
void dragVsLoad(FigureWriter& out, const SweepPlan& plan, const std::vector<SweepTableRow>& rows) {
    const std::string groupKey = keyIndex(plan, "plow.angle") >= 0 ? "plow.angle" : (plan.keys.empty() ? "" : plan.keys[0]);
    const auto groups = groupBy(plan, rows, groupKey);
    std::vector<Columns> data(groups.size());
    Columns all;
    std::vector<double> ratios;
    for (std::size_t g = 0; g < groups.size(); ++g)
        for (const auto* row : groups[g].rows) {
            const double gravity = row->gravity;
            const double load = numberOf(*row, "lift_force") + gravity * numberOf(*row, "plowed_mass_area");
            const double loadError = std::hypot(numberOf(*row, "lift_force_error"), gravity * numberOf(*row, "plowed_mass_area_error"));
            data[g].x.push_back(load), data[g].xError.push_back(loadError);
            data[g].y.push_back(numberOf(*row, "drag_force")), data[g].yError.push_back(numberOf(*row, "drag_force_error"));
            all.x.push_back(load), all.y.push_back(numberOf(*row, "drag_force"));
            const double ratio = numberOf(*row, "effective_friction_area");
            if (std::isfinite(ratio)) ratios.push_back(ratio);
        }
    if (all.x.size() < 2) return;
    plot::Figure figure;
    figure.title = "Fig. 10: drag against lift + M g (" + sweptWords(plan) + ")";
    figure.xLabel = "F_L + M g [m g] (M: area estimate)";
    figure.yLabel = "drag F_D [m g]";
    figure.includeZeroX = figure.includeZeroY = true;
    for (std::size_t g = 0; g < groups.size(); ++g) {
        auto& d = data[g];
        plot::Series s{groups[g].label.empty() ? std::string("points") : groups[g].label, d.x.data(), d.y.data(), d.x.size(),
                       plot::palette(g), plot::Series::Style::points, 5.f};
        s.xError = d.xError.data(), s.yError = d.yError.data(), s.marker = markerFor(g);
        figure.series.push_back(s);
    }
    const EffectiveFriction origin = frictionThroughOrigin(all.x, all.y);
    const LineFit throughOrigin = fitLine(all.x, all.y, {}, true);
    if (throughOrigin.valid) figure.lines.push_back(plot::fittedLine("through 0, mu_eff", throughOrigin, plot::rgba(30, 30, 30)));
    const LineFit free = fitLine(all.x, all.y);
    if (free.valid) {
        plot::Line line = plot::fittedLine("free line", free, plot::rgba(120, 120, 120));
        line.dashed = true;
        figure.lines.push_back(line);
    }
    char text[200];
    if (origin.valid && throughOrigin.valid && std::fabs(origin.value - throughOrigin.slope) > 1e-9 * std::fabs(origin.value)) {
        // The analysis library's named estimator and the plotted line are one fit; say so if they ever part.
        std::snprintf(text, sizeof text, "mu_eff through the origin (friction.h): %.3f +- %.3f", origin.value, origin.error);
        figure.notes.push_back(text);
    }
    if (!ratios.empty()) {
        double mean = 0, sq = 0;
        for (double r : ratios) mean += r;
        mean /= static_cast<double>(ratios.size());
        for (double r : ratios) sq += (r - mean) * (r - mean);
        const double sd = ratios.size() > 1 ? std::sqrt(sq / static_cast<double>(ratios.size() - 1)) : 0.0;
        std::snprintf(text, sizeof text, "per point <F_D>/(<F_L> + g<M>): mean %.3f, sd %.3f, range %.3f-%.3f", mean, sd,
                      *std::min_element(ratios.begin(), ratios.end()), *std::max_element(ratios.begin(), ratios.end()));
        figure.notes.push_back(text);
    }
    out.write("fig10_drag_vs_load", figure);
}

/// Reads a CSV with a header into columns by name (numbers only).
std::map<std::string, std::vector<double>> readCsvColumns(const fs::path& path) {
    std::map<std::string, std::vector<double>> columns;
    std::ifstream in(path);
    std::string line;
    if (!std::getline(in, line)) return columns;
    std::vector<std::string> names;
    std::stringstream header(line);
    for (std::string name; std::getline(header, name, ',');) names.push_back(name);
    while (std::getline(in, line)) {
        std::size_t start = 0;
        for (std::size_t k = 0; k < names.size(); ++k) {
            const std::size_t end = line.find(',', start);
            columns[names[k]].push_back(std::strtod(line.substr(start, end - start).c_str(), nullptr));
            if (end == std::string::npos) break;
            start = end + 1;
        }
    }
    return columns;
}

/// The first finished point's spectra (Fig. 4), log-log, with a 1/f reference line.
void spectra(FigureWriter& out, const std::vector<SweepTableRow>& rows, const fs::path& sweepDir) {
    const SweepTableRow* first = nullptr;
    for (const auto& row : rows)
        if (row.done && fs::exists(sweepDir / "points" / row.point / "spectra.csv")) {
            first = &row;
            break;
        }
    if (!first) return;
    auto columns = readCsvColumns(sweepDir / "points" / first->point / "spectra.csv");
    Columns lift, drag;
    const auto& f = columns["frequency"];
    for (std::size_t i = 0; i < f.size(); ++i) {
        if (!(f[i] > 0)) continue;
        if (i < columns["lift_power"].size() && columns["lift_power"][i] > 0)
            lift.x.push_back(std::log10(f[i])), lift.y.push_back(std::log10(columns["lift_power"][i]));
        if (i < columns["drag_power"].size() && columns["drag_power"][i] > 0)
            drag.x.push_back(std::log10(f[i])), drag.y.push_back(std::log10(columns["drag_power"][i]));
    }
    if (lift.x.size() < 3) return;
    plot::Figure figure;
    figure.title = "Fig. 4: power spectra of lift and drag, steady window of point " + first->point;
    figure.xLabel = "frequency f [sqrt(g/d)]";
    figure.yLabel = "power spectral density [(m g)^2 sqrt(d/g)]";
    figure.logX = figure.logY = true;
    figure.series.push_back({"lift F_L", lift.x.data(), lift.y.data(), lift.x.size(), plot::palette(0), plot::Series::Style::line, 1.5f});
    figure.series.push_back({"drag F_D", drag.x.data(), drag.y.data(), drag.x.size(), plot::palette(1), plot::Series::Style::line, 1.5f});
    // A 1/f reference through the lift spectrum's median point (a reference, not a fit).
    const std::size_t mid = lift.x.size() / 2;
    plot::Line reference;
    reference.label = "slope -1 (1/f), for reference";
    reference.slope = -1, reference.intercept = lift.y[mid] + lift.x[mid], reference.x0 = lift.x.front(), reference.x1 = lift.x.back();
    reference.color = plot::rgba(90, 90, 90), reference.dashed = true, reference.thickness = 1.5f;
    figure.lines.push_back(reference);
    char text[160];
    std::snprintf(text, sizeof text, "fitted slopes (summary.json, 10 log bins per decade): lift %.2f, drag %.2f",
                  numberOf(*first, "spectra_lift_slope"), numberOf(*first, "spectra_drag_slope"));
    figure.notes.push_back(text);
    out.write("fig4_spectra", figure);
}

/// Local mu against I over the flowing cells of every finished point's fields.csv (io/rheology.h).
void rheologyFigure(FigureWriter& out, const std::vector<SweepTableRow>& rows, const fs::path& sweepDir) {
    const RheologyThresholds thresholds;
    std::vector<std::vector<double>> inertial, friction;
    std::vector<std::string> labels;
    std::vector<double> allI, allMu;
    for (const auto& row : rows) {
        if (!row.done) continue;
        const fs::path fields = sweepDir / "points" / row.point / "fields.csv";
        if (!fs::exists(fields)) continue;
        const RheologyCells cells = flowingCells(fields.string(), thresholds, row.polydispersity);
        if (cells.inertialNumber.empty()) continue;
        inertial.push_back(cells.inertialNumber), friction.push_back(cells.friction), labels.push_back(row.point);
        allI.insert(allI.end(), cells.inertialNumber.begin(), cells.inertialNumber.end());
        allMu.insert(allMu.end(), cells.friction.begin(), cells.friction.end());
    }
    if (allI.size() < 3) return;
    plot::Figure figure;
    figure.title = "Local rheology in the plowed mound: mu = |tau| / P against I (flowing cells of every point)";
    figure.xLabel = "inertial number I = shear rate d / sqrt(P / rho_p)";
    figure.yLabel = "local friction mu = |tau| / P";
    figure.includeZeroX = figure.includeZeroY = true;
    for (std::size_t k = 0; k < inertial.size(); ++k) {
        plot::Series s{inertial.size() <= 8 ? labels[k] : std::string(), inertial[k].data(), friction[k].data(), inertial[k].size(),
                       plot::palette(k) & 0x99ffffffu, plot::Series::Style::points, 1.5f};
        s.marker = plot::Series::Marker::circle;
        figure.series.push_back(s);
    }
    const MuOfIFit fit = fitMuOfI(allI, allMu);
    if (fit.line.valid) {
        plot::Line line = plot::fittedLine("mu = mu_s + b I", fit.line, plot::rgba(20, 20, 20));
        line.thickness = 3;
        figure.lines.push_back(line);
        char text[200];
        std::snprintf(text, sizeof text, "mu_s = %.3f +- %.3f, b = %.3f +- %.3f over %d cells", fit.line.intercept, fit.line.interceptError,
                      fit.line.slope, fit.line.slopeError, fit.line.points);
        figure.notes.push_back(text);
    }
    figure.notes.push_back(thresholds.describe());
    out.write("rheology_mu_vs_inertial_number", figure);
}

}  // namespace

std::vector<std::string> writeSweepFigures(const SweepPlan& plan, const std::vector<SweepTableRow>& rows, const std::string& outDir) {
    FigureWriter out(fs::path(outDir) / "figures");
    std::size_t done = 0;
    for (const auto& row : rows) done += row.done ? 1 : 0;
    if (done == 0) return {};
    const bool speed = keyIndex(plan, "plow.speed") >= 0, angle = keyIndex(plan, "plow.angle") >= 0;
    const std::string depthKey = "plow.tip_depth";
    if (speed) {
        meanVsKey(out, plan, rows, "fig5_drag_vs_speed", "plow.speed", depthKey, "drag_force", "Fig. 5: drag against plow speed",
                  "plow speed v [sqrt(g d)]", "drag F_D [m g]", true);
        meanVsKey(out, plan, rows, "fig5_mass_vs_speed", "plow.speed", depthKey, "plowed_mass_area", "Fig. 5: plowed mass against plow speed",
                  "plow speed v [sqrt(g d)]", "plowed mass M [m] (area estimate)", true);
        forceVsMass(out, plan, rows, "fig6_lift_vs_mass", "plow.speed", "lift_force", "Fig. 6: lift against plowed mass, a line per speed",
                    "lift F_L [m g]", true);
        forceVsMass(out, plan, rows, "fig6_drag_vs_mass", "plow.speed", "drag_force", "Fig. 6: drag against plowed mass, a line per speed",
                    "drag F_D [m g]", true);
    }
    if (angle) {
        forceVsMass(out, plan, rows, "fig7_lift_vs_mass", "plow.angle", "lift_force", "Fig. 7: lift against plowed mass, a line per angle",
                    "lift F_L [m g]", false);
        forceVsMass(out, plan, rows, "fig7_drag_vs_mass", "plow.angle", "drag_force", "Fig. 7: drag against plowed mass, a line per angle",
                    "drag F_D [m g]", false);
    }
    if (keyIndex(plan, "material.friction") >= 0)
        meanVsKey(out, plan, rows, "fig9_frictional_fraction", "material.friction", "material.restitution", "frictional_fraction",
                  "Fig. 9: frictional part of the dissipation against grain friction", "grain friction mu",
                  "P_f / (P_c + P_f)", false);
    // The washboard's onset (plow.mode = "free"): the ripples' growth rate per lap against the speed, a
    // series per blade mass; above zero the ripples grow, below they decay.
    bool ripples = false;
    for (const auto& row : rows) ripples = ripples || (row.done && row.numbers.count("ripples_growth_rate_per_lap"));
    if (speed && ripples)
        meanVsKey(out, plan, rows, "washboard_growth_vs_speed", "plow.speed", "plow.blade_mass", "ripples_growth_rate_per_lap",
                  "washboard onset: ripple growth rate against plow speed", "plow speed v [sqrt(g d)]",
                  "growth rate of the ripple amplitude [1 / lap]", true,
                  "error bars: standard errors of the fitted slope of ln amplitude against lap");
    // The oscillating plow's lift response against the forcing frequency: gain and phase (summary.json's oscillation).
    bool oscillation = false;
    for (const auto& row : rows) oscillation = oscillation || (row.done && row.numbers.count("oscillation_gain"));
    if (keyIndex(plan, "plow.frequency") >= 0 && oscillation) {
        meanVsKey(out, plan, rows, "oscillation_lift_gain", "plow.frequency", "plow.amplitude", "oscillation_gain",
                  "oscillating plow: lift response at the forcing frequency", "forcing frequency f [sqrt(g/d)]",
                  "|F_L| / |y| at f [m g / d]", true, "one Fourier projection per point (no error bar)");
        meanVsKey(out, plan, rows, "oscillation_lift_phase", "plow.frequency", "plow.amplitude", "oscillation_phase",
                  "oscillating plow: phase of the lift against the tip height", "forcing frequency f [sqrt(g/d)]",
                  "phase [degrees] (> 0: the lift leads)", false, "one Fourier projection per point (no error bar)");
    }
    dragVsLoad(out, plan, rows);
    spectra(out, rows, fs::path(outDir));
    rheologyFigure(out, rows, fs::path(outDir));
    return out.written;
}

}  // namespace furrow
