// furrow — the end of a run: the steady-state window and summary.json (steady-state means and errors,
// effective friction, power and energy balance, spectra; spectra.csv is written beside it).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "furrow/analysis/steady.h"
#include "furrow/world.h"
#include "scene_file.h"
#include "timeseries.h"

namespace furrow {

/// The run's steady-state window (furrow/analysis/steady.h) from its time series: the at_depth column,
/// a lap of L / |v|, MSER-5 on lift, drag and the three plowed masses, or the scene's given start/end.
SteadyWindow steadyWindow(const Scene& scene, const Series& series);

/// Rows [begin, end) of a column.
std::vector<double> slice(const std::vector<double>& v, size_t begin, size_t end);

/// Statistics at the end of a run: summary.json (returned) and spectra.csv (written into out unless empty).
struct Summary {
    std::string json;   ///< summary.json
    std::string table;  ///< the short table `furrow run` ends with (the same numbers)
};
Summary summarize(const Scene& scene, const Model& model, const Series& series, const std::filesystem::path& out,
                  std::uint64_t hash, std::int64_t step, double wallSeconds, const std::string& fieldsJson,
                  const std::string& ripplesJson = "");

}  // namespace furrow
