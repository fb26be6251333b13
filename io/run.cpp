// furrow — headless commands: the run loop with checkpoints, outputs and statistics; info; prepare.
#include "run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>

#include <unistd.h>

#include "bed_file.h"
#include "build_info.h"
#include "furrow/contact_law.h"
#include "field_output.h"
#include "outputs.h"

namespace fs = std::filesystem;

namespace furrow {

namespace {

/// Throughput assumed by `furrow info --no-calibrate` (particle-steps per second per thread; the
/// calibration measures the scene instead). Measured: default scene, Release, shared 2-core machine.
constexpr double kParticleStepsPerSecondPerThread = 3.0e6;

std::string jsonNumber(double value) {
    if (!std::isfinite(value)) return "null";
    char buffer[40];
    std::snprintf(buffer, sizeof buffer, "%.17g", value);
    return buffer;
}

std::string jsonString(const std::string& text) {
    std::string out = "\"";
    for (char c : text) {
        switch (c) {
            case '"': out += "\\\""; break;
            case '\\': out += "\\\\"; break;
            case '\n': out += "\\n"; break;
            case '\t': out += "\\t"; break;
            default:
                if (static_cast<unsigned char>(c) < 0x20) {
                    char buffer[8];
                    std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
                    out += buffer;
                } else {
                    out += c;
                }
        }
    }
    return out + "\"";
}

std::string hex(std::uint64_t value) {
    char buffer[24];
    std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(value));
    return buffer;
}

std::string duration(double seconds) {
    char buffer[32];
    if (!std::isfinite(seconds) || seconds < 0) return "?";
    const auto s = static_cast<long long>(std::llround(seconds));
    if (s >= 3600) std::snprintf(buffer, sizeof buffer, "%lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
    else std::snprintf(buffer, sizeof buffer, "%lld:%02lld", s / 60, s % 60);
    return buffer;
}

/// Files a run writes (removed by --force; nothing else in the folder is touched).
const char* const kRunFiles[] = {"scene.toml", "run.json",   "timeseries.csv", "checkpoint.state", "spectra.csv",
                                 "summary.json", "error.txt", "fields.csv",     "fields.vti",       "fields.state"};

/// Refuses or prepares the output folder before anything is computed; does not create it.
void checkOutputFolder(const fs::path& out, bool force) {
    std::error_code ec;
    if (fs::exists(out, ec)) {
        if (!fs::is_directory(out, ec))
            throw CommandError(exitcode::badInput, out.string() + " exists and is not a folder");
        if (!force)
            throw CommandError(exitcode::badInput, "output folder " + out.string() +
                                                       " exists; pass --force to overwrite its outputs or --resume to continue it");
        if (::access(out.c_str(), W_OK) != 0)
            throw CommandError(exitcode::ioFailure, "output folder " + out.string() + " is not writable");
        return;
    }
    fs::path parent = out.parent_path();
    if (parent.empty()) parent = ".";
    // The nearest existing ancestor must be a writable folder.
    while (!fs::exists(parent, ec) && parent.has_parent_path() && parent != parent.parent_path()) parent = parent.parent_path();
    if (!fs::is_directory(parent, ec) || ::access(parent.c_str(), W_OK) != 0)
        throw CommandError(exitcode::ioFailure, "cannot create output folder " + out.string() + ": " + parent.string() +
                                                    " is not a writable folder");
}

void createOutputFolder(const fs::path& out, bool force) {
    std::error_code ec;
    if (force && fs::exists(out, ec)) {
        for (const char* name : kRunFiles) {
            fs::remove(out / name, ec);
            fs::remove(out / (std::string(name) + ".partial"), ec);
        }
        fs::remove_all(out / "snapshots", ec);
    }
    fs::create_directories(out / "snapshots", ec);
    if (ec || !fs::is_directory(out / "snapshots"))
        throw CommandError(exitcode::ioFailure, "cannot create output folder " + out.string() + ": " + ec.message());
}

std::string readFile(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw CommandError(exitcode::ioFailure, "cannot read " + path.string());
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

/// The number after "key": in a small JSON file we wrote ourselves.
double jsonField(const std::string& text, const std::string& key, const fs::path& path) {
    const auto at = text.find("\"" + key + "\":");
    if (at == std::string::npos) throw CommandError(exitcode::ioFailure, path.string() + ": no " + key + " (corrupt run folder)");
    return std::strtod(text.c_str() + at + key.size() + 3, nullptr);
}

/// The time series in memory (column-major), as written to timeseries.csv.
struct Series {
    std::vector<std::vector<double>> columns;
    std::string pending;  ///< rows not yet appended to the file
    Series() : columns(timeseriesColumns().size()) {}
    size_t rows() const { return columns[0].size(); }
    void add(const Observables& o) {
        const auto& specs = timeseriesColumns();
        for (size_t c = 0; c < specs.size(); ++c) columns[c].push_back(specs[c].value(o));
        pending += timeseriesRow(o);
        pending += '\n';
    }
    const std::vector<double>& column(const std::string& name) const {
        const auto& specs = timeseriesColumns();
        for (size_t c = 0; c < specs.size(); ++c)
            if (name == specs[c].name) return columns[c];
        throw std::logic_error("no timeseries column " + name);
    }
};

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

/// Reads timeseries.csv back, keeping the rows up to lastStep, and rewrites it with exactly those.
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

std::string blockJson(const BlockAverage& b) {
    return "{\"mean\": " + jsonNumber(b.mean) + ", \"error\": " + jsonNumber(b.error) +
           ", \"blocks\": " + std::to_string(b.blocks) + ", \"samples\": " + std::to_string(b.samples) + "}";
}

std::vector<double> slice(const std::vector<double>& v, size_t begin, size_t end) {
    return {v.begin() + static_cast<std::ptrdiff_t>(begin), v.begin() + static_cast<std::ptrdiff_t>(end)};
}

/// The steady-state window, rows [begin, end) of the series: from the (given or detected) start to the
/// (given) end. Detection: after the plow reaches its depth (tip height constant from then on), MSER-5
/// on lift and drag.
struct SteadyWindow {
    size_t holdStart = 0, begin = 0, end = 0;
    std::string method;
    bool valid() const { return end >= begin + 2; }
};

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

/// The coarse-grained fields of a run ([fields]): samples go into blocks of consecutive samples, so that
/// the blocks inside the steady-state window (known only at the end) can be picked, and so that a
/// checkpoint can save them (fields.state) and a resumed run continue them.
class FieldRecorder {
public:
    FieldRecorder(const FieldsParams& params, const CoarseGrainSettings& grid, std::int64_t samplesPerBlock, double length)
        : params_(params), grid_(grid), samplesPerBlock_(std::max<std::int64_t>(1, samplesPerBlock)), length_(length) {
        CoarseGrainer check(grid_);  // throws std::invalid_argument on a bad grid
    }

    /// Whether the sample at the world's current state counts (start time, or the steady state).
    bool wanted(const State& state, const RunParams& run, bool plow) const {
        const double eps = 1e-9;
        if (params_.start) return state.time >= *params_.start - eps;
        if (run.steadyStateEnd && state.time > *run.steadyStateEnd + eps) return false;
        if (run.steadyStateStart) return state.time >= *run.steadyStateStart - eps;
        return !plow || state.plow.phase == PlowPhase::holding;
    }

    void sample(const World& world) {
        if (blocks_.empty() || blocks_.back().samples() >= samplesPerBlock_) {
            blocks_.emplace_back();
            blocks_.back().firstTime = world.state().time;
            blocks_.back().live = std::make_unique<CoarseGrainer>(grid_);
        }
        auto& block = blocks_.back();
        block.live->sample(world);
        block.lastTime = world.state().time;
    }

    /// Every block's time averages (for the checkpoint and the end).
    std::vector<FieldBlock> blocks() const {
        std::vector<FieldBlock> out;
        for (const auto& b : blocks_) {
            FieldBlock block{b.firstTime, b.lastTime, combineFields({b.frozen, b.live->fields()}, length_)};
            out.push_back(std::move(block));
        }
        return out;
    }

    std::string checkpointBytes(std::int64_t step) const { return fieldBlocksBytes(grid_, step, samplesPerBlock_, blocks()); }

    /// Continues from a checkpoint's blocks (the last one keeps filling).
    void restore(const FieldBlockFile& file) {
        blocks_.clear();
        samplesPerBlock_ = file.samplesPerBlock;
        for (const auto& b : file.blocks) {
            blocks_.emplace_back();
            blocks_.back().firstTime = b.firstTime;
            blocks_.back().lastTime = b.lastTime;
            blocks_.back().frozen = b.fields;
            blocks_.back().live = std::make_unique<CoarseGrainer>(grid_);
        }
    }

    const CoarseGrainSettings& grid() const { return grid_; }
    std::int64_t samplesPerBlock() const { return samplesPerBlock_; }

private:
    struct Block {
        double firstTime = 0, lastTime = 0;
        CoarseGrainFields frozen;  ///< samples before a resume
        std::unique_ptr<CoarseGrainer> live;
        std::int64_t samples() const { return frozen.samples + live->sampleCount(); }
    };
    FieldsParams params_;
    CoarseGrainSettings grid_;
    std::int64_t samplesPerBlock_;
    double length_;
    std::vector<Block> blocks_;
};

const char* frameName(CoarseGrainFrame frame) { return frame == CoarseGrainFrame::plow ? "plow" : "lab"; }

/// Writes fields.csv and fields.vti from the blocks in the steady-state window (or all of them if the
/// scene gives a start time) and returns summary.json's "fields" object.
std::string finishFields(const FieldRecorder& recorder, const Scene& scene, const Series& series, const fs::path& out) {
    const auto blocks = recorder.blocks();
    const auto& f = scene.run.fields;
    const auto& time = series.column("time");
    std::vector<size_t> picked;
    std::string selection;
    if (f.start) {
        selection = "from the given start t = " + jsonNumber(*f.start);
        for (size_t k = 0; k < blocks.size(); ++k) picked.push_back(k);
    } else {
        const SteadyWindow window = steadyWindow(scene, series);
        const double from = window.valid() ? time[window.begin] : 0.0;
        const double to = window.valid() ? time[window.end - 1] : 0.0;
        const double eps = 1e-9;
        for (size_t k = 0; k < blocks.size(); ++k)
            if (window.valid() && blocks[k].firstTime >= from - eps && blocks[k].lastTime <= to + eps) picked.push_back(k);
        if (!picked.empty()) {
            selection = "steady state: the sample blocks inside the window from t = " + jsonNumber(from);
        } else {
            for (size_t k = 0; k < blocks.size(); ++k) picked.push_back(k);
            selection = blocks.empty() ? "no samples (the plow never reached its depth?)"
                                       : "every sample with the plow at depth (no sample block lies inside the steady window)";
        }
    }
    std::vector<CoarseGrainFields> chosen;
    for (size_t k : picked) chosen.push_back(blocks[k].fields);
    const double first = picked.empty() ? 0.0 : blocks[picked.front()].firstTime;
    const double last = picked.empty() ? 0.0 : blocks[picked.back()].lastTime;
    const size_t used = picked.size();
    const CoarseGrainFields fields = chosen.empty() ? CoarseGrainer(recorder.grid()).fields()
                                                    : combineFields(chosen, scene.params.domain.length);
    try {
        writeFieldsCsv(fields, (out / "fields.csv").string());
        writeFieldsVti(fields, (out / "fields.vti").string());
    } catch (const FieldFileError& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    const auto& g = recorder.grid();
    std::ostringstream json;
    json << "{\"csv\": \"fields.csv\", \"vti\": \"fields.vti\", \"samples\": " << fields.samples
         << ", \"blocks_used\": " << used << ", \"blocks\": " << blocks.size()
         << ", \"first_sample_time\": " << jsonNumber(first) << ", \"last_sample_time\": " << jsonNumber(last)
         << ", \"selection\": " << jsonString(selection) << ", \"frame\": \"" << frameName(g.frame) << "\""
         << ", \"kernel\": \"" << (g.kernel == CoarseGrainKernel::gaussian ? "gaussian" : "lucy") << "\""
         << ", \"width\": " << jsonNumber(g.width) << ", \"sample_interval\": " << f.sampleInterval
         << ", \"grid\": {\"origin_x\": " << jsonNumber(g.originX) << ", \"origin_y\": " << jsonNumber(g.originY)
         << ", \"cell_size\": " << jsonNumber(g.cellSize) << ", \"nx\": " << g.nx << ", \"ny\": " << g.ny
         << ", \"x_relative_to\": \"" << (g.frame == CoarseGrainFrame::plow ? "plow tip" : "lab origin") << "\"}}";
    return json.str();
}

/// Statistics at the end of a run: summary.json (returned) and spectra.csv (written).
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

/// Progress on stderr: sim time, steps/s, particle-steps/s, time left.
struct Progress {
    bool enabled;
    bool terminal = ::isatty(STDERR_FILENO) != 0;
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now(), last = start;
    std::int64_t firstStep = 0;
    bool printed = false;

    void update(std::int64_t step, std::int64_t endStep, double time, double endTime, std::int64_t bodies, bool force = false) {
        if (!enabled) return;
        const auto now = std::chrono::steady_clock::now();
        const double sinceLast = std::chrono::duration<double>(now - last).count();
        if (!force && sinceLast < (terminal ? 0.5 : 10.0)) return;
        last = now;
        const double elapsed = std::chrono::duration<double>(now - start).count();
        const double rate = elapsed > 0 ? static_cast<double>(step - firstStep) / elapsed : 0.0;
        char line[200];
        std::snprintf(line, sizeof line, "t = %.2f / %.2f  step %lld  %.3g steps/s  %.3g particle-steps/s  left %s",
                      time, endTime, static_cast<long long>(step), rate, rate * static_cast<double>(bodies),
                      rate > 0 ? duration(static_cast<double>(endStep - step) / rate).c_str() : "?");
        std::fprintf(stderr, terminal ? "\r%-100s" : "%s\n", line);
        std::fflush(stderr);
        printed = true;
    }
    void finish() {
        if (enabled && terminal && printed) std::fprintf(stderr, "\n");
        printed = false;
    }
};

void checkInterrupt(const volatile std::sig_atomic_t* stop, const std::string& what) {
    if (stop && *stop) throw CommandError(exitcode::interrupted, "interrupted " + what);
}

ProgressFn preparationProgress(bool quiet, const volatile std::sig_atomic_t* stop) {
    auto last = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    const bool terminal = ::isatty(STDERR_FILENO) != 0;
    return [=](double done, const std::string& status) {
        checkInterrupt(stop, "while preparing the bed (nothing written)");
        if (quiet) return;
        const auto now = std::chrono::steady_clock::now();
        if (std::chrono::duration<double>(now - *last).count() < (terminal ? 0.5 : 10.0)) return;
        *last = now;
        std::fprintf(stderr, terminal ? "\rpreparing %3.0f%%  %-80s" : "preparing %3.0f%%  %s\n", 100 * done, status.c_str());
        std::fflush(stderr);
    };
}


void setThreads(Scene& scene, int threads) {
    if (threads > 0) scene.params.numerics.threads = threads;
}

/// A stand-in for a bed that has not been prepared yet (for timing only): the scene's grain count in
/// touching rows (diameters from the scene's distribution) over the floor, a bed of the right size and
/// depth that needs no settling.
State latticeBed(const SceneParams& s) {
    State state;
    const double p = s.grains.polydispersity, length = s.domain.length;
    std::uint64_t seed = 0x9e3779b97f4a7c15ull;
    auto uniform = [&] {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        return static_cast<double>(seed >> 11) * 0x1.0p-53;
    };
    auto radius = [&] { return 0.5 * (1 - p + 2 * p * uniform()); };
    std::vector<double> x, y, r;
    auto row = [&](double height, int limit) {
        std::vector<double> radii;
        double used = 0;
        while (static_cast<int>(radii.size()) < limit) {
            const double next = radius();
            if (used + 2 * next > length) break;
            radii.push_back(next);
            used += 2 * next;
        }
        const double stretch = used > 0 ? length / used : 1.0;
        double cursor = 0;
        for (double a : radii) {
            x.push_back((cursor + a) * stretch);
            y.push_back(height);
            r.push_back(a);
            cursor += 2 * a;
        }
        return static_cast<int>(radii.size());
    };
    const double pitch = 1 + p / 2;  // rows of mean grains within the list skin of each other; the largest overlap a little
    if (s.domain.floor == FloorKind::frozenGrains) state.floorCount = row(0.5 * (1 + p) - 0.5, 1 << 30);
    std::vector<double> fx(x), fy(y), fr(r);
    x.clear(), y.clear(), r.clear();
    const double floorTop = s.domain.floor == FloorKind::frozenGrains ? 1 + p : 0.0;
    int placed = 0;
    for (int k = 0; placed < s.grains.count; ++k) placed += row(floorTop + 0.5 * pitch + k * pitch, s.grains.count - placed);
    state.grainCount = placed;
    x.insert(x.end(), fx.begin(), fx.end());
    y.insert(y.end(), fy.begin(), fy.end());
    r.insert(r.end(), fr.begin(), fr.end());
    const size_t n = x.size();
    state.x = x;
    state.y = y;
    state.radius = r;
    for (auto* v : {&state.vx, &state.vy, &state.spin, &state.fx, &state.fy, &state.torque}) v->assign(n, 0.0);
    for (int i = 0; i < placed; ++i) state.grainId.push_back(i);
    if (s.domain.floor == FloorKind::flatWall && s.material.tangentialModel == TangentialModel::spring)
        state.wallSpringStretch.assign(static_cast<size_t>(placed), 0.0);
    double top = 0;
    for (int i = 0; i < placed; ++i) top = std::max(top, y[static_cast<size_t>(i)] + r[static_cast<size_t>(i)]);
    state.bedSurfaceHeight = top;
    state.bedPackingFraction = 0.7;
    return state;
}

/// Particle-steps per second of the scene on its threads: 200 steps timed after 20 warm-up steps, on
/// the scene's own bed if it has one (a [bed] file or listed grains), else on latticeBed. The plow is
/// placed as a run places it. Returns the rate and what it was measured on.
std::pair<double, std::string> calibrateRate(const Scene& scene) {
    World world(scene.params);
    std::string on;
    if (!scene.run.bedFile.empty()) {
        world.restoreState(loadBed(scene));
        on = "the [bed] file";
    } else if (!scene.params.grains.explicitGrains.empty()) {
        world.prepareBed();
        on = "the listed grains";
    } else {
        world.restoreState(latticeBed(scene.params));
        on = "a stand-in bed (grains in rows; the settled bed has more contacts)";
    }
    if (scene.params.plow.enabled) world.placePlow();
    world.step(20);
    const auto start = std::chrono::steady_clock::now();
    const int steps = 200;
    world.step(steps);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto& st = world.state();
    const double bodies = st.grainCount + st.floorCount + st.plowDiskCount;
    return {seconds > 0 ? steps * bodies / seconds : 0.0, on};
}

}  // namespace

Scene resumeScene(const std::string& outDir) {
    const fs::path out(outDir);
    if (!fs::is_directory(out)) throw CommandError(exitcode::badInput, "--resume " + outDir + ": no such run folder");
    if (!fs::exists(out / "scene.toml") || !fs::exists(out / "checkpoint.state"))
        throw CommandError(exitcode::badInput, "--resume " + outDir + ": not a furrow run folder (no scene.toml and checkpoint.state)");
    if (fs::exists(out / "summary.json"))
        throw CommandError(exitcode::badInput, "--resume " + outDir + ": the run is already complete (summary.json exists)");
    try {
        return loadSceneFile((out / "scene.toml").string());
    } catch (const SceneFileError& error) {
        throw CommandError(exitcode::badInput, error.what());
    }
}

RunResult runScene(const Scene& sceneIn, const RunOptions& options) {
    Scene scene = sceneIn;
    setThreads(scene, options.threads);
    Model model;
    try {
        model = checkScene(scene, options.allowUnstable || options.resume);
    } catch (const SceneFileError& error) {
        throw CommandError(exitcode::badInput, error.what());
    }
    const fs::path out(options.outDir);
    const bool files = !out.empty();
    if (files && !options.resume) checkOutputFolder(out, options.force);
    const auto wallStart = std::chrono::steady_clock::now();

    World world(scene.params);
    Series series;
    std::unique_ptr<FieldRecorder> recorder;  // [fields]; only for runs that write files
    std::int64_t endStep = 0;
    const auto stop = options.stopRequested;
    const auto& run = scene.run;
    if (options.resume) {
        endStep = static_cast<std::int64_t>(jsonField(readFile(out / "run.json"), "end_step", out / "run.json"));
        State checkpoint;
        try {
            checkpoint = loadState((out / "checkpoint.state").string());
        } catch (const StateFileError& error) {
            throw CommandError(exitcode::ioFailure, error.what());
        }
        world.restoreState(checkpoint);  // rebuilds the neighbour list the checkpointed run had
        series = reloadSeries(out / "timeseries.csv", checkpoint.step);
        if (run.fields.enabled) {
            try {
                const auto file = parseFieldBlocks(readFile(out / "fields.state"), (out / "fields.state").string());
                if (file.step != checkpoint.step)
                    throw CommandError(exitcode::ioFailure, (out / "fields.state").string() + " is from step " +
                                                                std::to_string(file.step) + ", the checkpoint from step " +
                                                                std::to_string(checkpoint.step) + " (torn checkpoint)");
                recorder = std::make_unique<FieldRecorder>(run.fields, file.grid, file.samplesPerBlock, scene.params.domain.length);
                recorder->restore(file);
            } catch (const FieldFileError& error) {
                throw CommandError(exitcode::ioFailure, error.what());
            }
        }
        std::fprintf(stderr, "furrow: resuming %s at step %lld (t = %.3f) of %lld\n", out.c_str(),
                     static_cast<long long>(checkpoint.step), checkpoint.time, static_cast<long long>(endStep));
    } else {
        try {
            if (!run.bedFile.empty()) world.restoreState(loadBed(scene));
            else world.prepareBed(preparationProgress(options.quiet, stop));
            if (!options.quiet && ::isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
            world.placePlow();
        } catch (const ParameterError& error) {
            throw CommandError(exitcode::badInput, scene.sourceName + ": " + error.what());
        } catch (const BlowUpError& error) {
            throw CommandError(exitcode::blowUp, std::string("while preparing the bed: ") + error.what());
        }
        endStep = std::llround(run.totalTime / model.timeStep);
        if (run.holdTime && scene.params.plow.enabled) {
            const auto& plow = world.state().plow;
            const double lowering = plow.phase == PlowPhase::holding ? 0.0 : (plow.tipY - plow.targetTipY) / scene.params.plow.loweringSpeed;
            endStep = std::min(endStep, static_cast<std::int64_t>(std::ceil((lowering + *run.holdTime) / model.timeStep)));
        }
        series.add(world.observables());
        if (files && run.fields.enabled) {
            // Blocks of about 1/32 of the run's field samples: the steady window picks whole blocks.
            const std::int64_t expected = (endStep - world.state().step) / run.fields.sampleInterval;
            try {
                recorder = std::make_unique<FieldRecorder>(run.fields, fieldGrid(run.fields, world.state().plow.targetTipY),
                                                           (expected + 31) / 32, scene.params.domain.length);
            } catch (const std::invalid_argument& error) {
                throw CommandError(exitcode::badInput, scene.sourceName + ": [fields]: " + error.what());
            }
        }
    }
    const double endTime = static_cast<double>(endStep) * model.timeStep;

    // Checkpoint: the captured state carries where its neighbour list was built, so the resumed
    // process rebuilds the same list and continues bit-identically from any step (SIGINT included).
    auto checkpoint = [&] {
        if (!files) return;
        appendRows(out / "timeseries.csv", series);
        const State state = world.captureState();
        // fields.state first: a checkpoint.state always has its fields.state (same step) next to it.
        if (recorder) writeFileAtomic((out / "fields.state").string(), recorder->checkpointBytes(state.step));
        try {
            saveState(state, (out / "checkpoint.state").string());
        } catch (const StateFileError& error) {
            throw CommandError(exitcode::ioFailure, error.what());
        }
    };
    std::vector<std::pair<double, std::string>> snapshots;
    auto snapshot = [&] {
        if (!files) return;
        char name[64];
        std::snprintf(name, sizeof name, "particles_%010lld.vtp", static_cast<long long>(world.state().step));
        writeFileAtomic((out / "snapshots" / name).string(),
                        vtpText(world.state(), scene.params.domain.length, scene.params.domain.floor == FloorKind::flatWall));
    };

    if (files && !options.resume) {
        try {
            createOutputFolder(out, options.force);
            writeFileAtomic((out / "scene.toml").string(), sceneToToml(scene));
            writeFileAtomic((out / "run.json").string(),
                            "{\"end_step\": " + std::to_string(endStep) + ", \"time_step\": " + jsonNumber(model.timeStep) +
                                ", \"furrow_version\": " + jsonString(furrowVersion()) + "}\n");
            writeFileAtomic((out / "timeseries.csv").string(), timeseriesHeader() + "\n");
            if (run.snapshotInterval > 0) snapshot();
            checkpoint();
        } catch (const std::runtime_error& error) {
            if (dynamic_cast<const CommandError*>(&error)) throw;
            throw CommandError(exitcode::ioFailure, error.what());
        }
    }

    const auto& state = world.state();
    const std::int64_t bodies = state.grainCount + state.floorCount + state.plowDiskCount;
    Progress progress{!options.quiet && files};
    progress.firstStep = state.step;
    const std::int64_t tableInterval = options.table ? std::max<std::int64_t>(1, std::llround(1.0 / model.timeStep)) : 0;
    if (options.table) {
        std::printf("bed surface %.2f d, packing fraction %.3f, dt/tau %.3g, %lld steps\n", state.bedSurfaceHeight,
                    state.bedPackingFraction, scene.params.numerics.timeStepOverTau, static_cast<long long>(endStep));
        std::printf("%8s %8s %8s %8s %9s %9s %9s %7s\n", "t", "tipY", "lift", "drag", "M_area", "M_mom", "M_geo", "l");
        std::fflush(stdout);
    }
    auto nextMultiple = [](std::int64_t step, std::int64_t interval) {
        return interval > 0 ? (step / interval + 1) * interval : std::numeric_limits<std::int64_t>::max();
    };

    try {
        while (state.step < endStep) {
            const std::int64_t now = state.step;
            std::int64_t next = std::min({endStep, nextMultiple(now, run.sampleInterval), nextMultiple(now, run.checkpointInterval),
                                          nextMultiple(now, run.snapshotInterval), nextMultiple(now, tableInterval),
                                          nextMultiple(now, recorder ? run.fields.sampleInterval : 0), now + 1000});
            if (options.crashAtStep > now) next = std::min(next, options.crashAtStep);
            // A field sample needs the contacts' powers of its step: record them for that step only (the
            // world reports them only while recording is on, so it goes off after the sample).
            const bool fieldStep = recorder && next % run.fields.sampleInterval == 0;
            if (fieldStep) {
                if (next - now > 1) world.step(next - now - 1);
                world.setContactRecording(true);
                world.step(1);
                if (recorder->wanted(state, run, scene.params.plow.enabled)) recorder->sample(world);
                world.setContactRecording(false);
            } else {
                world.step(next - now);
            }
            const std::int64_t step = state.step;
            if (step % run.sampleInterval == 0 || step == endStep) series.add(world.observables());
            if (tableInterval && step % tableInterval == 0) {
                const auto& o = world.observables();
                std::printf("%8.2f %8.2f %8.2f %8.2f %9.2f %9.2f %9.2f %7.2f\n", o.time, o.plowTipY, o.liftForce, o.dragForce,
                            o.plowedMassArea, o.plowedMassMomentum, o.plowedMassGeometric, o.contactLength);
                std::fflush(stdout);
            }
            if (run.snapshotInterval > 0 && step % run.snapshotInterval == 0) snapshot();
            if (step == options.crashAtStep) std::_Exit(99);  // a simulated crash: nothing flushed
            if (run.checkpointInterval > 0 && step % run.checkpointInterval == 0 && step < endStep) checkpoint();
            if (stop && *stop) {
                checkpoint();
                progress.finish();
                throw CommandError(exitcode::interrupted,
                                   "interrupted at step " + std::to_string(step) + " (t = " + std::to_string(state.time) + ")" +
                                       (files ? "; checkpoint written, continue with: furrow run --resume " + out.string() : ""));
            }
            progress.update(step, endStep, state.time, endTime, bodies);
        }
    } catch (const BlowUpError& error) {
        // Keep what was computed (rows up to the last good sample), say why, no summary.
        progress.finish();
        if (files) {
            appendRows(out / "timeseries.csv", series);
            writeFileAtomic((out / "error.txt").string(), std::string(error.what()) + "\n");
        }
        throw CommandError(exitcode::blowUp, error.what());
    } catch (const std::runtime_error& error) {
        if (dynamic_cast<const CommandError*>(&error)) throw;
        progress.finish();
        throw CommandError(exitcode::ioFailure, error.what());
    }
    progress.update(state.step, endStep, state.time, endTime, bodies, true);
    progress.finish();

    RunResult result;
    result.stateHash = stateHash(state);
    result.steps = state.step;
    if (files) {
        try {
            checkpoint();
            const std::string fields = recorder ? finishFields(*recorder, scene, series, out) : std::string();
            const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
            writeFileAtomic((out / "summary.json").string(),
                            summarize(scene, model, series, out, result.stateHash, state.step, wall, fields));
        } catch (const std::runtime_error& error) {
            if (dynamic_cast<const CommandError*>(&error)) throw;
            throw CommandError(exitcode::ioFailure, error.what());
        }
    }
    return result;
}

std::string describeScene(const Scene& sceneIn, int threads, bool calibrate) {
    Scene scene = sceneIn;
    setThreads(scene, threads);
    const Model model = checkScene(scene, true);
    const auto& s = scene.params;
    const auto& m = s.material;
    const double p = s.grains.polydispersity;
    std::ostringstream out;
    char line[256];
    auto print = [&](const char* format, auto... values) {
        std::snprintf(line, sizeof line, format, values...);
        out << line;
    };
    const bool explicitGrains = !s.grains.explicitGrains.empty();
    const int grains = explicitGrains ? static_cast<int>(s.grains.explicitGrains.size()) : s.grains.count;
    print("scene %s (%s)\n", s.name.c_str(), scene.sourceName.c_str());
    print("  grains           %d %s, diameters %.3g to %.3g d\n", grains, explicitGrains ? "(listed)" : "(prepared bed)",
          2 * model.minGrainRadius, 2 * model.maxGrainRadius);
    if (!explicitGrains) {
        const double meanArea = std::numbers::pi / 4 * (1 + p * p / 3);
        print("  bed depth        about %.1f d at packing 0.82 over L = %g d\n", grains * meanArea / (0.82 * s.domain.length),
              s.domain.length);
    }
    print("  tau              %.5g sqrt(d/g)  (pi sqrt(m/2k), k = %g)\n", model.tau, m.stiffness);
    print("  eta              %.5g  (%s)\n", model.eta,
          m.eta ? "given" : ("from restitution " + std::to_string(m.restitution.value_or(0.8)) + " of two mean disks").c_str());

    // Restitution over the size distribution, per contact kind (the prefactors depend on the radii).
    struct Range {
        double low = 1e300, high = -1e300;
        void add(double v) {
            low = std::min(low, v);
            high = std::max(high, v);
        }
    };
    auto collide = [&](double reducedRadius, double mEff) {
        return analyzeCollision(normalStiffness(m.stiffness, reducedRadius), normalDamping(model.eta, reducedRadius), mEff)
            .restitution;
    };
    Range grainGrain, grainPlow, grainFloor;
    const int samples = 11;
    const double rLow = model.minGrainRadius, rHigh = model.maxGrainRadius;
    for (int a = 0; a < samples; ++a) {
        const double ri = rLow + (rHigh - rLow) * a / (samples - 1);
        const double mi = grainMass(ri, p);
        for (int b = 0; b < samples; ++b) {
            const double rj = rLow + (rHigh - rLow) * b / (samples - 1);
            const double mj = grainMass(rj, p);
            grainGrain.add(collide(ri * rj / (ri + rj), mi * mj / (mi + mj)));
            const double rf = 0.5 * (1 - p) + p * b / (samples - 1);  // floor grains: the bed's distribution
            if (s.domain.floor == FloorKind::frozenGrains) grainFloor.add(collide(ri * rf / (ri + rf), mi));
        }
        if (s.domain.floor == FloorKind::flatWall) grainFloor.add(collide(ri, mi));
        const double a2 = s.plow.diskDiameter / 2;
        grainPlow.add(collide(ri * a2 / (ri + a2), mi));
    }
    print("  restitution      grain-grain %.3f to %.3f\n", grainGrain.low, grainGrain.high);
    if (s.plow.enabled) print("                   grain-plow  %.3f to %.3f (plow disks %g d)\n", grainPlow.low, grainPlow.high, s.plow.diskDiameter);
    if (s.domain.floor != FloorKind::none) print("                   grain-floor %.3f to %.3f\n", grainFloor.low, grainFloor.high);

    const double ratio = s.numerics.timeStepOverTau, limit = model.stableTimeStep / model.tau;
    print("  dt/tau           %.4g (dt = %.4g); stability limit dt/tau < %.4g (%s)\n", ratio, model.timeStep, limit,
          model.stiffestPair.c_str());
    if (ratio < limit) print("  margin           dt is %.1f%% of the limit (x%.1f headroom)\n", 100 * ratio / limit, limit / ratio);
    else print("  margin           UNSTABLE: dt is %.0f%% of the limit; the run is refused without --allow-unstable\n", 100 * ratio / limit);

    // Run length and an estimate of the wall time.
    const double dt = model.timeStep;
    std::int64_t steps = std::llround(scene.run.totalTime / dt);
    std::string hold;
    if (scene.run.holdTime && s.plow.enabled) {
        const double lowering = (s.plow.startClearance + s.plow.tipDepth) / s.plow.loweringSpeed;
        steps = std::min(steps, static_cast<std::int64_t>(std::ceil((lowering + *scene.run.holdTime) / dt)));
        hold = " (lowering about " + std::to_string(lowering).substr(0, 6) + " + hold " + std::to_string(*scene.run.holdTime).substr(0, 6) + ")";
    }
    const double floorGrains = s.domain.floor == FloorKind::frozenGrains ? s.domain.length : 0.0;
    const double plowDisks = s.plow.enabled ? s.plow.bladeLength / (s.plow.diskDiameter * s.plow.diskSpacingFraction) : 0.0;
    const double bodies = grains + floorGrains + plowDisks;
    double rate = kParticleStepsPerSecondPerThread * std::max(1, s.numerics.threads);
    std::string rateSource = "assumed (--no-calibrate)";
    if (calibrate) {
        try {
            const auto [measured, on] = calibrateRate(scene);
            if (measured > 0) {
                rate = measured;
                rateSource = "measured: 200 steps on " + on;
            }
        } catch (const std::exception& error) {
            rateSource = std::string("assumed (calibration failed: ") + error.what() + ")";
        }
    }
    print("  run              %.4g sqrt(d/g)%s = %lld steps, %lld samples, %s snapshots, checkpoint every %lld steps\n",
          static_cast<double>(steps) * dt, hold.c_str(), static_cast<long long>(steps),
          static_cast<long long>(steps / scene.run.sampleInterval + 1),
          scene.run.snapshotInterval > 0 ? std::to_string(steps / scene.run.snapshotInterval + 1).c_str() : "no",
          static_cast<long long>(scene.run.checkpointInterval));
    print("  wall time        about %s for the run (%.3g particle-steps at ~%.2g per second on %d thread%s,\n",
          duration(static_cast<double>(steps) * bodies / rate).c_str(), static_cast<double>(steps) * bodies, rate,
          s.numerics.threads, s.numerics.threads > 1 ? "s" : "");
    out << "                   " << rateSource << ")\n";
    if (!explicitGrains && scene.run.bedFile.empty())
        print("  preparation      up to %s more (settling for at most %g sqrt(d/g)); cache it with furrow prepare\n",
              duration(s.preparation.maxSettleTime / dt * bodies / rate).c_str(), s.preparation.maxSettleTime);
    if (!scene.run.bedFile.empty()) print("  bed              loaded from %s\n", scene.run.bedFile.c_str());
    if (scene.run.fields.enabled) {
        const auto& f = scene.run.fields;
        const auto grid = fieldGrid(f, 0.0);
        print("  fields           %s frame, %s w = %g, %d x %d cells of %g d over x %g..%g, y %g..%g%s, every %lld steps, %s\n",
              f.frame == CoarseGrainFrame::plow ? "plow" : "lab", f.kernel == CoarseGrainKernel::gaussian ? "gaussian" : "lucy",
              f.width, grid.nx, grid.ny, f.cellSize, f.xMin, f.xMax, f.yMin, f.yMax,
              f.frame == CoarseGrainFrame::plow ? " (from the tip)" : "", static_cast<long long>(f.sampleInterval),
              f.start ? ("from t = " + std::to_string(*f.start)).c_str() : "steady state");
    }
    return out.str();
}

void prepareBedFile(const Scene& sceneIn, const std::string& path, bool force, bool quiet, bool allowUnstable, int threads,
                    const volatile std::sig_atomic_t* stopRequested) {
    Scene scene = sceneIn;
    setThreads(scene, threads);
    try {
        checkScene(scene, allowUnstable);
    } catch (const SceneFileError& error) {
        throw CommandError(exitcode::badInput, error.what());
    }
    if (!scene.params.grains.explicitGrains.empty())
        throw CommandError(exitcode::badInput, scene.sourceName + ": the scene lists its grains; there is no bed to prepare");
    std::error_code ec;
    if (fs::exists(path, ec) && !force) throw CommandError(exitcode::badInput, path + " exists; pass --force to overwrite it");
    World world(scene.params);
    try {
        world.prepareBed(preparationProgress(quiet, stopRequested));
    } catch (const ParameterError& error) {
        throw CommandError(exitcode::badInput, scene.sourceName + ": " + error.what());
    } catch (const BlowUpError& error) {
        throw CommandError(exitcode::blowUp, error.what());
    }
    if (!quiet && ::isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
    try {
        saveState(world.captureState(), path);
    } catch (const StateFileError& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    if (!quiet)
        std::fprintf(stderr, "furrow: saved a bed of %d grains (surface %.2f d, packing %.3f) to %s\n", world.state().grainCount,
                     world.state().bedSurfaceHeight, world.state().bedPackingFraction, path.c_str());
}

State loadBed(const Scene& scene) {
    State bed;
    try {
        bed = loadState(scene.run.bedFile);
    } catch (const StateFileError& error) {
        throw CommandError(exitcode::ioFailure, std::string("[bed] file: ") + error.what());
    }
    const auto& s = scene.params;
    auto refuse = [&](const std::string& why) {
        throw CommandError(exitcode::badInput, scene.run.bedFile + ": " + why + " (prepare it again with furrow prepare)");
    };
    if (!s.grains.explicitGrains.empty()) refuse("a scene with explicit grains cannot load a bed");
    if (bed.plowDiskCount != 0) refuse("this state has a plow (a checkpoint, not a bed)");
    if (bed.grainCount != s.grains.count)
        refuse("the bed has " + std::to_string(bed.grainCount) + " grains, the scene's grains.count is " +
               std::to_string(s.grains.count));
    if ((bed.floorCount > 0) != (s.domain.floor == FloorKind::frozenGrains)) refuse("the bed's floor differs from domain.floor");
    // Positions are wrapped into [0, L) when the neighbour list is built and drift by less than the
    // skin until the next build: a bed of this domain lies within the skin of [0, L).
    const double slack = s.numerics.skin + 1e-9;
    for (int b = 0; b < bed.bodyCount(); ++b)
        if (bed.x[b] < -slack || bed.x[b] > s.domain.length + slack) refuse("the bed is wider than domain.length");
    return bed;
}

}  // namespace furrow
