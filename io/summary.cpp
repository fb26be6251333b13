// furrow — the steady-state window and summary.json (see summary.h).
#include "summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "build_info.h"
#include "furrow/analysis/friction.h"
#include "furrow/analysis/spectrum.h"
#include "furrow/analysis/statistics.h"
#include "furrow/simd.h"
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
    SteadyInput input;
    input.time = series.column("time");
    if (scene.params.plow.enabled) {
        input.atDepth = series.column("at_depth");
        const double speed = std::fabs(scene.params.plow.speed);
        input.lapTime = speed > 0 ? scene.params.domain.length / speed : 0.0;
    }
    for (const char* name : {"lift_force", "drag_force", "plowed_mass_geometric", "plowed_mass_area", "plowed_mass_momentum"})
        input.watched.push_back(series.column(name));
    input.givenStart = scene.run.steadyStateStart;
    input.givenEnd = scene.run.steadyStateEnd;
    return findSteadyWindow(input);
}

Summary summarize(const Scene& scene, const Model& model, const Series& series, const fs::path& out,
                  std::uint64_t hash, std::int64_t step, double wallSeconds, const std::string& fieldsJson,
                  const std::string& ripplesJson) {
    const auto& time = series.column("time");
    const size_t n = series.rows();
    const SteadyWindow window = steadyWindow(scene, series);
    const size_t begin = window.begin, end = window.end, depthStart = window.depthStart;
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
    // The pair kernel's instruction set the run's World picked (furrow/simd.h; it changes no result).
    json << "  \"simd\": " << jsonString(simdPathName(selectSimdPath())) << ",\n";
    json << "  \"samples\": " << n << ",\n";
    // Adaptive activity: the mode and the run's mean awake fraction (1 with activity = "all").
    {
        const auto& awake = series.column("awake_fraction");
        double sum = 0;
        for (double value : awake) sum += value;
        json << "  \"activity\": " << jsonString(scene.params.numerics.activity == ActivityMode::adaptive ? "adaptive" : "all")
             << ",\n";
        json << "  \"awake_fraction\": " << jsonNumber(awake.empty() ? 1.0 : sum / static_cast<double>(awake.size())) << ",\n";
    }
    json << "  \"steady_state\": {\n";
    json << "    \"start\": " << jsonNumber(windowOk ? time[begin] : 0.0) << ",\n";
    json << "    \"end\": " << jsonNumber(windowOk ? time[end - 1] : 0.0) << ",\n";
    json << "    \"start_method\": " << jsonString(startMethod) << ",\n";
    json << "    \"plow_at_depth\": " << jsonNumber(depthStart < n ? time[depthStart] : 0.0) << ",\n";
    json << "    \"one_lap_after_depth\": " << jsonNumber(window.lapEnd < n ? time[window.lapEnd] : 0.0) << ",\n";
    json << "    \"valid\": " << (windowOk ? "true" : "false") << ",\n";
    json << "    \"means\": {\n";
    const char* averaged[] = {"lift_force", "drag_force", "plowed_mass_geometric", "plowed_mass_area",
                              "plowed_mass_momentum", "contact_length", "avalanche_angle", "injected_power",
                              "collisional_power", "frictional_power", "translational_kinetic", "contact_count", "awake_fraction"};
    std::map<std::string, BlockAverage> means;
    for (size_t k = 0; k < std::size(averaged); ++k) {
        means[averaged[k]] = blockAverage(windowOk ? slice(series.column(averaged[k]), begin, end) : std::vector<double>{},
                                          scene.run.errorBlocks);
        json << "      " << jsonString(averaged[k]) << ": " << blockJson(means[averaged[k]])
             << (k + 1 < std::size(averaged) ? ",\n" : "\n");
    }
    json << "    },\n";
    // Effective friction F_D / (F_L + M g) with each plowed-mass method (paper: one mu_eff for all alpha, v, y),
    // by the ratio of means with its block error (furrow/analysis/friction.h).
    const double g = scene.params.domain.gravity;
    auto inWindow = [&](const char* name) { return windowOk ? slice(series.column(name), begin, end) : std::vector<double>{}; };
    std::map<std::string, EffectiveFriction> mu;
    for (const char* method : {"geometric", "area", "momentum"})
        mu[method] = frictionRatioOfMeans(inWindow("lift_force"), inWindow("drag_force"),
                                          inWindow((std::string("plowed_mass_") + method).c_str()), g, scene.run.errorBlocks);
    json << "    \"effective_friction\": {\"geometric\": " << jsonNumber(mu["geometric"].value)
         << ", \"area\": " << jsonNumber(mu["area"].value) << ", \"momentum\": " << jsonNumber(mu["momentum"].value)
         << ", \"estimator\": \"ratio of means <F_D> / (<F_L> + g <M>)\"},\n";
    json << "    \"effective_friction_error\": {\"geometric\": " << jsonNumber(mu["geometric"].error)
         << ", \"area\": " << jsonNumber(mu["area"].error) << ", \"momentum\": " << jsonNumber(mu["momentum"].error)
         << ", \"estimator\": \"first-order propagation from block means\", \"blocks\": " << mu["area"].points << "},\n";
    // Whether the plowed mass still drifts inside the window (the mound still growing): a line through its block means.
    const Drift drift = driftOver(inWindow("time"), inWindow("plowed_mass_area"), scene.run.errorBlocks);
    json << "    \"plowed_mass_drift\": {\"change\": " << jsonNumber(drift.change) << ", \"error\": " << jsonNumber(drift.changeError)
         << ", \"significant\": " << (drift.significant ? "true" : "false")
         << ", \"method\": \"area mass: least-squares line through the block means, slope times the window's duration\"},\n";
    const double dissipated = means["collisional_power"].mean + means["frictional_power"].mean;
    const double injected = means["injected_power"].mean;
    // P_f / P_d with P_d = P_c + P_f, a ratio of means with its block error.
    std::vector<double> dissipatedRows = inWindow("collisional_power");
    {
        const auto frictional = inWindow("frictional_power");
        for (size_t i = 0; i < dissipatedRows.size(); ++i) dissipatedRows[i] += frictional[i];
    }
    const RatioOfMeans frictionalFraction = ratioOfMeans(inWindow("frictional_power"), dissipatedRows, scene.run.errorBlocks);
    json << "    \"power_balance\": {\"injected\": " << jsonNumber(injected) << ", \"dissipated\": " << jsonNumber(dissipated)
         << ", \"drag_times_speed\": " << jsonNumber(means["drag_force"].mean * scene.params.plow.speed)
         << ", \"relative_mismatch\": " << jsonNumber(injected != 0 ? (dissipated - injected) / injected : 0.0)
         << ", \"frictional_fraction\": " << jsonNumber(frictionalFraction.value)
         << ", \"frictional_fraction_error\": " << jsonNumber(frictionalFraction.error) << "}\n";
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
    // The plow modes and the washboard's ripples (surface.csv; io/surface.h), null for a plow that does not move.
    {
        const auto& plow = scene.params.plow;
        const char* mode = plow.mode == PlowMode::fixed ? "fixed" : plow.mode == PlowMode::oscillating ? "oscillating" : "free";
        json << "  \"plow_mode\": " << jsonString(mode) << ",\n";
        json << "  \"ripples\": " << (ripplesJson.empty() ? "null" : ripplesJson) << ",\n";
        // The oscillating plow: the lift's response at the forcing frequency, Fourier projections of the lift
        // and of the tip height over the last whole periods at depth (furrow/analysis/spectrum.h).
        if (plow.enabled && plow.mode == PlowMode::oscillating) {
            std::vector<std::uint8_t> atDepth;
            for (double flag : series.column("at_depth")) atDepth.push_back(flag != 0 ? 1 : 0);
            const ForcedResponse r = forcedResponse(series.column("time"), series.column("lift_force"), series.column("plow_tip_y"),
                                                    plow.frequency, atDepth);
            json << "  \"oscillation\": {\"frequency\": " << jsonNumber(r.frequency) << ", \"periods\": " << r.periods
                 << ", \"lift_amplitude\": " << jsonNumber(r.signalAmplitude) << ", \"height_amplitude\": " << jsonNumber(r.referenceAmplitude)
                 << ", \"gain\": " << jsonNumber(r.gain) << ", \"phase\": " << jsonNumber(r.phase)
                 << ", \"method\": \"Fourier projections of lift_force and plow_tip_y at plow.frequency over the last whole periods "
                    "at depth; gain in m g / d, phase of the lift against the height in degrees (> 0: the lift leads)\"},\n";
        } else {
            json << "  \"oscillation\": null,\n";
        }
    }
    json << "  \"scene\": " << sceneToJson(scene) << "\n";
    json << "}\n";

    // The table printed at the end of `furrow run`: the same numbers.
    std::ostringstream table;
    char line[200];
    if (windowOk) {
        std::snprintf(line, sizeof line, "steady window    t = %.2f to %.2f (%zu samples; %s)\n", time[begin], time[end - 1],
                      end - begin, startMethod.c_str());
    } else {
        std::snprintf(line, sizeof line, "steady window    none (%s): the run is too short for a steady state\n", startMethod.c_str());
    }
    table << line;
    auto row = [&](const char* label, double value, double error, const char* unit) {
        std::snprintf(line, sizeof line, "  %-22s %12.5g +- %-10.3g %s\n", label, value, error, unit);
        table << line;
    };
    if (windowOk) {
        row("lift F_L", means["lift_force"].mean, means["lift_force"].error, "m g");
        row("drag F_D", means["drag_force"].mean, means["drag_force"].error, "m g");
        row("M geometric", means["plowed_mass_geometric"].mean, means["plowed_mass_geometric"].error, "m");
        row("M area", means["plowed_mass_area"].mean, means["plowed_mass_area"].error, "m");
        row("M momentum", means["plowed_mass_momentum"].mean, means["plowed_mass_momentum"].error, "m");
        row("mu_eff (M geometric)", mu["geometric"].value, mu["geometric"].error, "ratio of means");
        row("mu_eff (M area)", mu["area"].value, mu["area"].error, "ratio of means");
        row("mu_eff (M momentum)", mu["momentum"].value, mu["momentum"].error, "ratio of means");
        row("P_f / P_d", frictionalFraction.value, frictionalFraction.error, "");
        if (drift.significant) {
            std::snprintf(line, sizeof line, "  note: M (area) still changes by %.3g +- %.2g over the window; run longer\n",
                          drift.change, drift.changeError);
            table << line;
        }
        std::snprintf(line, sizeof line, "  (errors: standard errors from %d block means; summary.json has every mean)\n",
                      means["lift_force"].blocks);
        table << line;
    }
    return {json.str(), table.str()};
}

}  // namespace furrow
