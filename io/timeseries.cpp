// furrow — a run's time series in memory and in timeseries.csv (see timeseries.h).
#include "timeseries.h"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include <unistd.h>

#include "command.h"
#include "outputs.h"

namespace fs = std::filesystem;

namespace furrow {

Series::Series() : columns(timeseriesColumns().size()) {}

void Series::add(const Observables& o) {
    const auto& specs = timeseriesColumns();
    for (size_t c = 0; c < specs.size(); ++c) columns[c].push_back(specs[c].value(o));
    pending += timeseriesRow(o);
    pending += '\n';
}

const std::vector<double>& Series::column(const std::string& name) const {
    const auto& specs = timeseriesColumns();
    for (size_t c = 0; c < specs.size(); ++c)
        if (name == specs[c].name) return columns[c];
    throw std::logic_error("no timeseries column " + name);
}

void appendRows(const fs::path& path, Series& series) {
    if (series.pending.empty()) return;
    std::FILE* file = std::fopen(path.c_str(), "ab");
    if (!file) throw CommandError(exitcode::ioFailure, "cannot append to " + path.string());
    const bool ok = std::fwrite(series.pending.data(), 1, series.pending.size(), file) == series.pending.size() &&
                    std::fflush(file) == 0;
    ::fsync(fileno(file));
    std::fclose(file);
    if (!ok) throw CommandError(exitcode::ioFailure, "failed appending to " + path.string() + " (disk full?)");
    series.pending.clear();
}

Series reloadSeries(const fs::path& path, std::int64_t lastStep) {
    std::ifstream in(path);
    if (!in) throw CommandError(exitcode::ioFailure, "cannot read " + path.string());
    std::string line;
    std::getline(in, line);
    if (line != timeseriesHeader())
        throw CommandError(exitcode::ioFailure, path.string() + ": unexpected header (written by another furrow version?)");
    Series series;
    std::string kept = line + "\n";
    const size_t stepColumn = 1;
    while (std::getline(in, line)) {
        std::vector<double> values;
        const char* p = line.c_str();
        char* end = nullptr;
        for (;;) {
            values.push_back(std::strtod(p, &end));
            if (end == p) break;
            p = end;
            if (*p != ',') break;
            ++p;
        }
        if (values.size() != series.columns.size() || *end != '\0') break;  // a torn last line
        if (values[stepColumn] > static_cast<double>(lastStep)) break;
        for (size_t c = 0; c < values.size(); ++c) series.columns[c].push_back(values[c]);
        kept += line + "\n";
    }
    writeFileAtomic(path.string(), kept);
    return series;
}

}  // namespace furrow
