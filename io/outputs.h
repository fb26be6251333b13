// furrow — run outputs: the time-series columns, VTK polydata snapshots, and atomic file writing.
// (The statistics are in the analysis library, analysis/include/furrow/analysis/.)
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "furrow/state.h"
#include "furrow/world.h"

namespace furrow {

/// One timeseries.csv column: its header name and the Observables field it comes from.
struct TimeseriesColumn {
    const char* name;
    double (*value)(const Observables&);
};
/// The columns of timeseries.csv, in order (time and step first).
const std::vector<TimeseriesColumn>& timeseriesColumns();
/// The header line of timeseries.csv (no newline).
std::string timeseriesHeader();
/// One row of timeseries.csv (no newline); doubles with 17 significant digits so they read back exactly.
std::string timeseriesRow(const Observables& o);

/// Writes content to path atomically (path.partial, flushed and fsynced, then renamed).
/// Throws std::runtime_error naming the path on failure.
void writeFileAtomic(const std::string& path, const std::string& content);

/// A VTK XML polydata file (binary: appended raw arrays, io/vtk_xml.h; the time as field data TIME) of every body, grains in id order: points, radius, velocity, spin,
/// contact count, id and kind (0 grain, 1 floor grain, 2 plow disk).
/// contactCounts: one per body, as World::contactCounts gives them (the flat wall counts for its grains).
std::string vtpText(const State& state, double length, std::span<const std::int32_t> contactCounts);

}  // namespace furrow
