// furrow — the run folder's lock, atomic checkpoints and checked resume (see run_folder.h).
#include "run_folder.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>
#include <vector>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include "bed_file.h"
#include "build_info.h"
#include "command.h"
#include "json_text.h"
#include "furrow/world.h"
#include "outputs.h"

namespace fs = std::filesystem;

namespace furrow {

namespace {

constexpr int kManifestFormat = 1;
const char* const kManifest = "checkpoint.json";

std::string generationFile(const char* stem, std::int64_t generation) {
    char name[64];
    std::snprintf(name, sizeof name, "%s_%06lld.state", stem, static_cast<long long>(generation));
    return name;
}

/// Whether a file name is a checkpoint generation's (checkpoint_N.state, fields_N.state, or .partial).
bool generationFileName(const std::string& name) {
    static const std::regex pattern(R"((checkpoint|fields)_[0-9]{6,}\.state(\.partial)?)");
    return std::regex_match(name, pattern);
}

void syncPath(const fs::path& path, bool directory) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | (directory ? O_DIRECTORY : 0));
    if (fd < 0) return;
    ::fsync(fd);
    ::close(fd);
}

std::string readBytes(const fs::path& path, const std::string& why) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw CommandError(exitcode::ioFailure, "cannot read " + path.string() + why);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

/// The raw token after "key": in a small JSON file furrow wrote (a quoted string keeps its quotes).
std::string jsonToken(const std::string& text, const std::string& key, const fs::path& file) {
    const auto at = text.find("\"" + key + "\": ");
    if (at == std::string::npos)
        throw CommandError(exitcode::ioFailure, file.string() + ": no \"" + key + "\" (damaged, or written by an older furrow)");
    const size_t begin = at + key.size() + 4;
    if (begin < text.size() && text[begin] == '"') {
        const auto close = text.find('"', begin + 1);
        if (close == std::string::npos) throw CommandError(exitcode::ioFailure, file.string() + ": \"" + key + "\" is cut off");
        return text.substr(begin, close + 1 - begin);
    }
    const auto end = text.find_first_of(",}\n", begin);
    return text.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
}

std::int64_t jsonInteger(const std::string& text, const std::string& key, const fs::path& file, std::int64_t low,
                         std::int64_t high) {
    const std::string token = jsonToken(text, key, file);
    std::int64_t value = 0;
    const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (error != std::errc() || end != token.data() + token.size() || value < low || value > high)
        throw CommandError(exitcode::ioFailure, file.string() + ": \"" + key + "\" is " + token + ", expected a whole number from " +
                                                    std::to_string(low) + " to " + std::to_string(high) + " (damaged run folder)");
    return value;
}

std::string jsonText(const std::string& text, const std::string& key, const fs::path& file) {
    const std::string token = jsonToken(text, key, file);
    if (token.size() < 2 || token.front() != '"')
        throw CommandError(exitcode::ioFailure, file.string() + ": \"" + key + "\" is " + token + ", expected a string");
    return token.substr(1, token.size() - 2);
}

std::uint64_t jsonHash(const std::string& text, const std::string& key, const fs::path& file) {
    const std::string value = jsonText(text, key, file);
    std::uint64_t hash = 0;
    const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), hash, 16);
    if (value.size() != 16 || error != std::errc() || end != value.data() + value.size())
        throw CommandError(exitcode::ioFailure, file.string() + ": \"" + key + "\" is not a 64-bit hash");
    return hash;
}

/// A file of the checkpoint, checked against the size and hash checkpoint.json gives for it.
std::string checkedFile(const fs::path& out, const std::string& name, const std::string& manifest, const std::string& key) {
    const fs::path path = out / name;
    const std::string bytes = readBytes(path, " (the checkpoint in checkpoint.json is incomplete)");
    const auto size = static_cast<std::uint64_t>(jsonInteger(manifest, key + "_bytes", out / kManifest, 0, INT64_MAX));
    const std::uint64_t hash = jsonHash(manifest, key + "_hash", out / kManifest);
    if (bytes.size() != size || fnv1a(bytes) != hash)
        throw CommandError(exitcode::ioFailure, path.string() + " is not the file checkpoint.json committed (" +
                                                    std::to_string(bytes.size()) + " bytes, " + hex(fnv1a(bytes)) + "; expected " +
                                                    std::to_string(size) + " bytes, " + hex(hash) +
                                                    "): it was changed or damaged after the checkpoint; the run cannot be resumed");
    return bytes;
}

/// The rows of timeseries.csv text, each parsed in full; throws naming the first row that is not.
Series parseSeries(const std::string& text, const fs::path& path) {
    Series series;
    std::istringstream in(text);
    std::string line;
    std::getline(in, line);
    if (line != timeseriesHeader())
        throw CommandError(exitcode::ioFailure, path.string() + ": unexpected header (written by another furrow version?)");
    for (size_t row = 1; std::getline(in, line); ++row) {
        std::vector<double> values;
        const char* p = line.c_str();
        bool numbers = true;
        for (;;) {
            char* end = nullptr;
            const double value = std::strtod(p, &end);
            if (end == p) {
                numbers = false;
                break;
            }
            values.push_back(value);
            p = end;
            if (*p != ',') break;
            ++p;
        }
        if (!numbers || *p != '\0' || values.size() != series.columns.size())
            throw CommandError(exitcode::ioFailure, path.string() + ": row " + std::to_string(row) + " is not a row of numbers");
        for (size_t c = 0; c < values.size(); ++c) series.columns[c].push_back(values[c]);
    }
    return series;
}

}  // namespace

std::uint64_t fnv1a(const std::string& bytes, std::uint64_t value) {
    for (char c : bytes) {
        value ^= static_cast<unsigned char>(c);
        value *= 1099511628211ull;
    }
    return value;
}

RunFolderLock::RunFolderLock(const fs::path& folder) {
    const fs::path path = folder / "run.lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw CommandError(exitcode::ioFailure, "cannot open " + path.string() + ": " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        const int error = errno;
        char holder[32] = {};
        const ssize_t n = ::pread(fd_, holder, sizeof holder - 1, 0);
        ::close(fd_);
        fd_ = -1;
        if (error != EWOULDBLOCK)
            throw CommandError(exitcode::ioFailure, "cannot lock " + path.string() + ": " + std::strerror(error));
        std::string pid(holder, n > 0 ? static_cast<size_t>(n) : 0);
        while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
        throw CommandError(exitcode::badInput, "run folder " + folder.string() + " is in use by process " +
                                                   (pid.empty() ? std::string("(unknown)") : pid) +
                                                   " (another furrow run); wait for it to end or stop it first");
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
        // The lock holds without the pid; a second process is then told "(unknown)".
    }
}

RunFolderLock::~RunFolderLock() {
    if (fd_ >= 0) ::close(fd_);
}

void checkOutputFolder(const fs::path& out, bool force) {
    std::error_code ec;
    if (fs::exists(out, ec)) {
        if (!fs::is_directory(out, ec)) throw CommandError(exitcode::badInput, out.string() + " exists and is not a folder");
        if (!force)
            throw CommandError(exitcode::badInput, "output folder " + out.string() +
                                                       " exists; pass --force to overwrite its outputs or --resume to continue it");
        if (::access(out.c_str(), W_OK) != 0)
            throw CommandError(exitcode::ioFailure, "output folder " + out.string() + " is not writable: " + std::strerror(errno));
        return;
    }
    // The missing folders are created later (after the bed is prepared); the nearest existing
    // ancestor must be a folder that can be written.
    fs::path ancestor = fs::absolute(out, ec).parent_path();
    while (!ancestor.empty() && !fs::exists(ancestor, ec) && ancestor != ancestor.parent_path()) ancestor = ancestor.parent_path();
    if (!fs::is_directory(ancestor, ec))
        throw CommandError(exitcode::ioFailure, "cannot create output folder " + out.string() + ": " + ancestor.string() +
                                                    " is a file, not a folder");
    if (::access(ancestor.c_str(), W_OK | X_OK) != 0)
        throw CommandError(exitcode::ioFailure, "cannot create output folder " + out.string() + " in " + ancestor.string() + ": " +
                                                    std::strerror(errno));
}

void createOutputFolder(const fs::path& out, bool force) {
    std::error_code ec;
    if (force && fs::exists(out, ec)) {
        static const char* const runFiles[] = {"scene.toml",  "run.json",   "timeseries.csv", kManifest,    "spectra.csv",
                                               "summary.json", "error.txt", "fields.csv",     "fields.vti",     "rheology.csv", "shear_band.csv",
                                               "surface.csv", "surface.png", "checkpoint.state", "fields.state"};  // (the last two: older furrow)
        for (const char* name : runFiles) {
            fs::remove(out / name, ec);
            fs::remove(out / (std::string(name) + ".partial"), ec);
        }
        for (const auto& entry : fs::directory_iterator(out, ec))
            if (generationFileName(entry.path().filename().string())) fs::remove(entry.path(), ec);
        // The snapshots furrow wrote; the user's own files in snapshots/ stay.
        static const std::regex snapshot(R"(particles(_[0-9]+\.vtp|\.pvd)(\.partial)?)");
        if (fs::is_directory(out / "snapshots", ec))
            for (const auto& entry : fs::directory_iterator(out / "snapshots", ec))
                if (std::regex_match(entry.path().filename().string(), snapshot)) fs::remove(entry.path(), ec);
    }
    ec.clear();
    fs::create_directories(out / "snapshots", ec);
    if (ec || !fs::is_directory(out / "snapshots"))
        throw CommandError(exitcode::ioFailure, "cannot create output folder " + out.string() + ": " +
                                                    (ec ? ec.message() : std::string("not a folder")));
}

bool hasCheckpoint(const fs::path& folder) { return fs::exists(folder / kManifest); }

std::string sceneHash(const std::string& sceneToml) { return hex(fnv1a(sceneToml)); }

std::string runJsonText(std::int64_t endStep, double timeStep, const std::string& hash) {
    return "{\"end_step\": " + std::to_string(endStep) + ", \"time_step\": " + jsonNumber(timeStep) +
           ", \"scene_hash\": " + jsonString(hash) + ", \"furrow_version\": " + jsonString(furrowVersion()) + "}\n";
}

CheckpointWriter::CheckpointWriter(fs::path out, std::string hash, std::int64_t generation, SeriesDigest digest)
    : out_(std::move(out)), sceneHash_(std::move(hash)), generation_(generation), digest_(digest) {}

void CheckpointWriter::write(Series& series, const State& state, const std::string* fieldsBytes) {
    // 1. The rows since the last checkpoint (only appended: the committed prefix never changes).
    digest_.add(series.pending);
    appendRows(out_ / "timeseries.csv", series);
    digest_.rows = series.rows();
    // 2. The next generation's pair, each whole and synced before the commit.
    const std::int64_t next = generation_ + 1;
    const std::string stateName = generationFile("checkpoint", next), fieldsName = generationFile("fields", next);
    const std::vector<char> file = stateFileBytes(state);
    const std::string stateBytes(file.begin(), file.end());
    try {
        writeFileAtomic((out_ / stateName).string(), stateBytes);  // NAME.partial, fsync, rename
        if (fieldsBytes) writeFileAtomic((out_ / fieldsName).string(), *fieldsBytes);
    } catch (const std::runtime_error& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    // 3. The commit: checkpoint.json names the new pair.
    std::ostringstream manifest;
    manifest << "{\"format\": " << kManifestFormat << ", \"generation\": " << next << ", \"step\": " << state.step
             << ", \"time\": " << jsonNumber(state.time) << ", \"scene_hash\": " << jsonString(sceneHash_)
             << ", \"state_bytes\": " << stateBytes.size() << ", \"state_hash\": " << jsonString(hex(fnv1a(stateBytes)))
             << ", \"fields\": " << (fieldsBytes ? 1 : 0) << ", \"fields_bytes\": " << (fieldsBytes ? fieldsBytes->size() : 0)
             << ", \"fields_hash\": " << jsonString(hex(fieldsBytes ? fnv1a(*fieldsBytes) : fnv1a("")))
             << ", \"timeseries_bytes\": " << digest_.bytes << ", \"timeseries_rows\": " << digest_.rows
             << ", \"timeseries_hash\": " << jsonString(hex(digest_.hash)) << "}\n";
    try {
        writeFileAtomic((out_ / kManifest).string(), manifest.str());
    } catch (const std::runtime_error& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    syncPath(out_, true);
    // 4. The previous generation is no longer needed.
    std::error_code ec;
    if (generation_ > 0) {
        fs::remove(out_ / generationFile("checkpoint", generation_), ec);
        fs::remove(out_ / generationFile("fields", generation_), ec);
    }
    generation_ = next;
}

ResumePoint readResumePoint(const fs::path& out, const Scene& scene, const Model& model) {
    ResumePoint point;
    const fs::path manifestPath = out / kManifest, runJsonPath = out / "run.json";
    auto refuse = [&](const std::string& why) {
        throw CommandError(exitcode::badInput, "--resume " + out.string() + ": " + why);
    };
    point.sceneHash = sceneHash(readBytes(out / "scene.toml", ""));

    // run.json: written once at the start, for this scene.
    const std::string runJson = readBytes(runJsonPath, "");
    if (jsonText(runJson, "scene_hash", runJsonPath) != point.sceneHash)
        refuse("scene.toml is not the scene run.json was written for (scene hash " + point.sceneHash + ", run.json has " +
               jsonText(runJson, "scene_hash", runJsonPath) + "): the scene was edited or the files come from another run");
    const auto longest = static_cast<double>(std::llround(scene.run.totalTime / model.timeStep));
    if (!(longest >= 1 && longest < 9e18)) refuse("the scene's run.total_time / dt is not a step count");
    point.endStep = jsonInteger(runJson, "end_step", runJsonPath, 1, static_cast<std::int64_t>(longest));
    if (jsonToken(runJson, "time_step", runJsonPath) != jsonNumber(model.timeStep))
        refuse("run.json's time step " + jsonToken(runJson, "time_step", runJsonPath) + " is not the scene's " +
               jsonNumber(model.timeStep));

    // checkpoint.json: the last committed checkpoint, of this scene.
    if (!fs::exists(manifestPath))
        refuse("no complete checkpoint (the run stopped before its first one, or the folder was made by an older furrow); "
               "start it again with --force");
    const std::string manifest = readBytes(manifestPath, "");
    const auto format = jsonInteger(manifest, "format", manifestPath, 0, INT32_MAX);
    if (format != kManifestFormat)
        throw CommandError(exitcode::ioFailure, manifestPath.string() + ": checkpoint format " + std::to_string(format) +
                                                    ", this furrow reads " + std::to_string(kManifestFormat));
    if (jsonText(manifest, "scene_hash", manifestPath) != point.sceneHash)
        refuse("the checkpoint is of another scene (its scene hash " + jsonText(manifest, "scene_hash", manifestPath) +
               ", this run's scene.toml " + point.sceneHash + ")");
    point.generation = jsonInteger(manifest, "generation", manifestPath, 1, 999999999);
    const std::int64_t step = jsonInteger(manifest, "step", manifestPath, 0, point.endStep);

    // The state: the committed file, of this scene's bodies, at the committed step.
    const std::string stateName = generationFile("checkpoint", point.generation);
    const std::string stateBytes = checkedFile(out, stateName, manifest, "state");
    try {
        point.state = parseStateFile(std::vector<char>(stateBytes.begin(), stateBytes.end()), (out / stateName).string());
        checkStateFits(point.state, model);
    } catch (const StateFileError& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    } catch (const StateError& error) {
        throw CommandError(exitcode::ioFailure, (out / stateName).string() + ": " + error.what());
    }
    const auto& s = scene.params;
    const int grains = s.grains.explicitGrains.empty() ? s.grains.count : static_cast<int>(s.grains.explicitGrains.size());
    if (point.state.step != step) refuse(stateName + " is at step " + std::to_string(point.state.step) + ", checkpoint.json says " + std::to_string(step));
    if (point.state.grainCount != grains)
        refuse(stateName + " has " + std::to_string(point.state.grainCount) + " grains, the scene " + std::to_string(grains));
    if ((point.state.plowDiskCount > 0) != s.plow.enabled)
        refuse(stateName + (s.plow.enabled ? " has no plow (a bed, not a checkpoint)" : " has a plow the scene does not"));
    if ((point.state.floorCount > 0) != (s.domain.floor == FloorKind::frozenGrains)) refuse(stateName + ": the floor differs from domain.floor");

    // The field blocks of a [fields] run, at the same step.
    if (scene.run.fields.enabled) {
        if (jsonInteger(manifest, "fields", manifestPath, 0, 1) != 1) refuse("the checkpoint has no field blocks, the scene has [fields]");
        const std::string fieldsName = generationFile("fields", point.generation);
        const std::string bytes = checkedFile(out, fieldsName, manifest, "fields");
        try {
            point.fields = parseFieldBlocks(bytes, (out / fieldsName).string());
        } catch (const FieldFileError& error) {
            throw CommandError(exitcode::ioFailure, error.what());
        }
        if (point.fields->step != step) refuse(fieldsName + " is from step " + std::to_string(point.fields->step) + ", the checkpoint from " + std::to_string(step));
    }

    // The time series up to the checkpoint: the bytes the run wrote, every row a row.
    const fs::path seriesPath = out / "timeseries.csv";
    const std::string series = readBytes(seriesPath, "");
    point.digest.bytes = static_cast<std::uint64_t>(jsonInteger(manifest, "timeseries_bytes", manifestPath, 1, INT64_MAX));
    point.digest.rows = static_cast<std::uint64_t>(jsonInteger(manifest, "timeseries_rows", manifestPath, 1, INT64_MAX));
    point.digest.hash = jsonHash(manifest, "timeseries_hash", manifestPath);
    if (series.size() < point.digest.bytes)
        throw CommandError(exitcode::ioFailure, seriesPath.string() + " is shorter than at the checkpoint (" +
                                                    std::to_string(series.size()) + " bytes, " + std::to_string(point.digest.bytes) +
                                                    " then): the run cannot be resumed");
    const std::string prefix = series.substr(0, point.digest.bytes);
    if (fnv1a(prefix) != point.digest.hash)
        throw CommandError(exitcode::ioFailure, seriesPath.string() + " was changed after the run wrote it (its first " +
                                                    std::to_string(point.digest.rows) +
                                                    " rows differ from the checkpoint's hash): the run cannot be resumed");
    point.series = parseSeries(prefix, seriesPath);
    if (point.series.rows() != point.digest.rows)
        throw CommandError(exitcode::ioFailure, seriesPath.string() + " has " + std::to_string(point.series.rows()) +
                                                    " rows up to the checkpoint, checkpoint.json says " + std::to_string(point.digest.rows));
    return point;
}

void prepareResume(const fs::path& out, const ResumePoint& point) {
    const fs::path seriesPath = out / "timeseries.csv";
    std::error_code ec;
    if (fs::file_size(seriesPath, ec) > point.digest.bytes &&
        ::truncate(seriesPath.c_str(), static_cast<off_t>(point.digest.bytes)) != 0)
        throw CommandError(exitcode::ioFailure, "cannot cut " + seriesPath.string() + " back to the checkpoint: " + std::strerror(errno));
    const std::string keep[] = {generationFile("checkpoint", point.generation), generationFile("fields", point.generation)};
    for (const auto& entry : fs::directory_iterator(out, ec)) {
        const std::string name = entry.path().filename().string();
        if (generationFileName(name) && name != keep[0] && name != keep[1]) fs::remove(entry.path(), ec);
    }
    ec.clear();
    fs::create_directories(out / "snapshots", ec);
    if (ec) throw CommandError(exitcode::ioFailure, "cannot create " + (out / "snapshots").string() + ": " + ec.message());
}

}  // namespace furrow
