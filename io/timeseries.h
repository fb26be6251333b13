// furrow — a run's time series in memory (one column per timeseries.csv column) and its file:
// appended at checkpoints, reloaded and cut back to the checkpoint on a resume.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "furrow/world.h"

namespace furrow {

/// The time series in memory (column-major), as written to timeseries.csv.
struct Series {
    std::vector<std::vector<double>> columns;
    std::string pending;  ///< rows not yet appended to the file
    Series();
    size_t rows() const { return columns[0].size(); }
    /// Adds a row (and queues it for the file).
    void add(const Observables& o);
    /// The column with this timeseries.csv name; throws std::logic_error for an unknown name.
    const std::vector<double>& column(const std::string& name) const;
};

/// Appends the pending rows to the file (flushed and fsynced); throws CommandError(ioFailure).
void appendRows(const std::filesystem::path& path, Series& series);

/// Reads timeseries.csv back, keeping the rows up to lastStep, and rewrites it with exactly those.
Series reloadSeries(const std::filesystem::path& path, std::int64_t lastStep);

}  // namespace furrow
