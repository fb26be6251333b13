// furrow — the steady-state window and summary.json (see summary.h).
#include "summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "build_info.h"
#include "furrow/analysis/spectrum.h"
#include "furrow/analysis/statistics.h"
#include "json_text.h"
#include "outputs.h"

namespace fs = std::filesystem;

namespace furrow {

namespace {

std::string blockJson(const BlockAverage& b) {
    return "{\"mean\": " + jsonNumber(b.mean) + ", \"error\": " + jsonNumber(b.error) +
           ", \"blocks\": " + std::to_string(b.blocks) + ", \"samples\": " + std::to_string(b.samples) + "}";
}

}  // namespace

std::vector<double> slice(const std::vector<double>& v, size_t begin, size_t end) {
    return {v.begin() + static_cast<std::ptrdiff_t>(begin), v.begin() + static_cast<std::ptrdiff_t>(end)};
}

SteadyWindow steadyWindow(const Scene& scene, const Series& series) {
    const auto& time = series.column("time");
    const auto& tipY = series.column("plow_tip_y");
    const size_t n = series.rows();
    SteadyWindow w;
    if (scene.params.plow.enabled && n > 0) {
        w.holdStart = n - 1;
        while (w.holdStart > 0 && tipY[w.holdStart - 1] == tipY[n - 1]) --w.holdStart;
    }
    w.begin = w.holdStart;
    if (scene.run.steadyStateStart) {
        w.begin = static_cast<size_t>(std::lower_bound(time.begin(), time.end(), *scene.run.steadyStateStart) - time.begin());
        w.method = "given";
    } else {
        const auto lift = slice(series.column("lift_force"), w.holdStart, n);
        const auto drag = slice(series.column("drag_force"), w.holdStart, n);
        w.begin = w.holdStart + std::max(mserTruncation(lift), mserTruncation(drag));
        w.method = "auto (plow at depth, then MSER-5 on lift and drag)";
    }
    w.end = n;
    if (scene.run.steadyStateEnd)
        w.end = static_cast<size_t>(std::upper_bound(time.begin(), time.end(), *scene.run.steadyStateEnd) - time.begin());
    w.begin = std::min(w.begin, w.end);
    return w;
}

std::string summarize(const Scene& scene, const Model& model, const Series& series, const fs::path& out,
                      std::uint64_t hash, std::int64_t step, double wallSeconds, const std::string& fieldsJson) {
    const auto& time = series.column("time");
    const size_t n = series.rows();
    const SteadyWindow window = steadyWindow(scene, series);
    const size_t begin = window.begin, end = window.end, holdStart = window.holdStart;
    const std::string& startMethod = window.method;
    const bool windowOk = window.valid();

    std::ostringstream json;
    json << "{\n";
    json << "  \"furrow_version\": " << jsonString(furrowVersion()) << ",\n";
    json << "  \"furrow_commit\": " << jsonString(furrowCommit()) << ",\n";
    json << "  \"state_hash\": " << jsonString(hex(hash)) << ",\n";
    json << "  \"final_step\": " << step << ",\n";
    json << "  \"final_time\": " << jsonNumber(n ? time[n - 1] : 0.0) << ",\n";
    json << "  \"time_step\": " << jsonNumber(model.timeStep) << ",\n";
    json << "  \"wall_seconds\": " << jsonNumber(wallSeconds) << ",\n";
    json << "  \"samples\": " << n << ",\n";
    json << "  \"steady_state\": {\n";
    json << "    \"start\": " << jsonNumber(windowOk ? time[begin] : 0.0) << ",\n";
    json << "    \"end\": " << jsonNumber(windowOk ? time[end - 1] : 0.0) << ",\n";
    json << "    \"start_method\": " << jsonString(startMethod) << ",\n";
    json << "    \"plow_at_depth\": " << jsonNumber(n ? time[holdStart] : 0.0) << ",\n";
    json << "    \"valid\": " << (windowOk ? "true" : "false") << ",\n";
    json << "    \"means\": {\n";
    const char* averaged[] = {"lift_force", "drag_force", "plowed_mass_geometric", "plowed_mass_area",
                              "plowed_mass_momentum", "contact_length", "avalanche_angle", "injected_power",
                              "collisional_power", "frictional_power", "translational_kinetic", "contact_count"};
    std::map<std::string, BlockAverage> means;
    for (size_t k = 0; k < std::size(averaged); ++k) {
        means[averaged[k]] = blockAverage(windowOk ? slice(series.column(averaged[k]), begin, end) : std::vector<double>{},
                                          scene.run.errorBlocks);
        json << "      " << jsonString(averaged[k]) << ": " << blockJson(means[averaged[k]])
             << (k + 1 < std::size(averaged) ? ",\n" : "\n");
    }
    json << "    },\n";
    // Effective friction F_D / (F_L + M g) with each plowed-mass method (paper: one mu_eff for all alpha, v, y).
    const double g = scene.params.domain.gravity;
    auto muEff = [&](const char* mass) {
        const double denominator = means["lift_force"].mean + means[mass].mean * g;
        return denominator != 0 ? means["drag_force"].mean / denominator : 0.0;
    };
    json << "    \"effective_friction\": {\"geometric\": " << jsonNumber(muEff("plowed_mass_geometric"))
         << ", \"area\": " << jsonNumber(muEff("plowed_mass_area"))
         << ", \"momentum\": " << jsonNumber(muEff("plowed_mass_momentum")) << "},\n";
    const double dissipated = means["collisional_power"].mean + means["frictional_power"].mean;
    const double injected = means["injected_power"].mean;
    json << "    \"power_balance\": {\"injected\": " << jsonNumber(injected) << ", \"dissipated\": " << jsonNumber(dissipated)
         << ", \"drag_times_speed\": " << jsonNumber(means["drag_force"].mean * scene.params.plow.speed)
         << ", \"relative_mismatch\": " << jsonNumber(injected != 0 ? (dissipated - injected) / injected : 0.0)
         << ", \"frictional_fraction\": " << jsonNumber(dissipated != 0 ? means["frictional_power"].mean / dissipated : 0.0)
         << "}\n";
    json << "  },\n";

    // Energy balance over the whole run: the ledger's residual, absolute and relative to the energy moved.
    const double residual = n ? series.column("energy_residual")[n - 1] : 0.0;
    const double moved = n ? std::max({std::fabs(series.column("injected_work")[n - 1]),
                                       series.column("collisional_dissipation")[n - 1] +
                                           series.column("frictional_dissipation")[n - 1],
                                       1e-300})
                           : 1.0;
    json << "  \"energy_balance\": {\"residual\": " << jsonNumber(residual)
         << ", \"relative_residual\": " << jsonNumber(residual / moved) << "},\n";

    // Spectra of lift and drag over the window (the whole series if the window is short).
    const double spacing = static_cast<double>(scene.run.sampleInterval) * model.timeStep;
    const size_t specBegin = end - begin >= 64 ? begin : 0;
    const auto liftSpectrum = powerSpectrum(slice(series.column("lift_force"), specBegin, end), spacing);
    const auto dragSpectrum = powerSpectrum(slice(series.column("drag_force"), specBegin, end), spacing);
    if (!out.empty()) {
        std::string csv = "frequency,lift_power,drag_power\n";
        char buffer[96];
        for (size_t k = 0; k < liftSpectrum.frequency.size(); ++k) {
            std::snprintf(buffer, sizeof buffer, "%.10g,%.10g,%.10g\n", liftSpectrum.frequency[k], liftSpectrum.power[k],
                          dragSpectrum.power[k]);
            csv += buffer;
        }
        writeFileAtomic((out / "spectra.csv").string(), csv);
    }
    json << "  \"spectra\": {\"lift_slope\": " << jsonNumber(spectralSlope(liftSpectrum))
         << ", \"drag_slope\": " << jsonNumber(spectralSlope(dragSpectrum))
         << ", \"segments\": " << liftSpectrum.segments << ", \"segment_length\": " << liftSpectrum.segmentLength
         << ", \"from_time\": " << jsonNumber(n ? time[std::min(specBegin, n - 1)] : 0.0)
         << ", \"method\": \"Welch, Hann window, log-log least squares over 10 bins per decade\"},\n";
    json << "  \"fields\": " << (fieldsJson.empty() ? "null" : fieldsJson) << ",\n";
    json << "  \"scene\": " << sceneToJson(scene) << "\n";
    json << "}\n";
    return json.str();
}

}  // namespace furrow
