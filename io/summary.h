// furrow — the end of a run: the steady-state window and summary.json (steady-state means and errors,
// effective friction, power and energy balance, spectra; spectra.csv is written beside it).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "furrow/world.h"
#include "scene_file.h"
#include "timeseries.h"

namespace furrow {

/// The steady-state window, rows [begin, end) of the series: from the (given or detected) start to the
/// (given) end. Detection: after the plow reaches its depth (tip height constant from then on), MSER-5
/// on lift and drag.
struct SteadyWindow {
    size_t holdStart = 0, begin = 0, end = 0;
    std::string method;
    bool valid() const { return end >= begin + 2; }
};

SteadyWindow steadyWindow(const Scene& scene, const Series& series);

/// Rows [begin, end) of a column.
std::vector<double> slice(const std::vector<double>& v, size_t begin, size_t end);

/// Statistics at the end of a run: summary.json (returned) and spectra.csv (written into out unless empty).
std::string summarize(const Scene& scene, const Model& model, const Series& series, const std::filesystem::path& out,
                      std::uint64_t hash, std::int64_t step, double wallSeconds, const std::string& fieldsJson);

}  // namespace furrow
