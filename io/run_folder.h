// furrow — what a run folder guarantees (README "Reliability"): one process at a time (an exclusive
// flock on run.lock for the life of a run), checkpoints that are one atomic unit, and a resume that
// checks everything it continues before it changes anything.
//
// A checkpoint is a generation G of files, committed by one rename:
//   checkpoint_G.state   the engine state (saveState)
//   fields_G.state       the coarse-grained field blocks ([fields] runs), same step
//   checkpoint.json      the commit point, renamed in last: format, generation, step, the scene's hash,
//                        the size and FNV-1a hash of both files, and the length, row count and hash of
//                        the time series' prefix that belongs to the checkpoint
// Writing one: the time-series rows are appended (fsynced), the generation G+1 pair is written
// (NAME.partial, fsync, rename), checkpoint.json is replaced (fsync, rename, fsync of the folder), then
// generation G is removed. A kill at any instruction leaves checkpoint.json naming a complete pair.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "field_output.h"
#include "furrow/state.h"
#include "scene_file.h"
#include "timeseries.h"

namespace furrow {

/// 64-bit FNV-1a, continued from value.
std::uint64_t fnv1a(const std::string& bytes, std::uint64_t value = 1469598103934665603ull);

/// An exclusive lock on a run folder (flock on FOLDER/run.lock, which holds the owner's pid), held
/// until destruction. The kernel drops it when the process ends, however it ends.
class RunFolderLock {
public:
    /// Throws CommandError(badInput) naming the holder's pid if another process holds the lock, or
    /// CommandError(ioFailure) if the lock file cannot be opened.
    explicit RunFolderLock(const std::filesystem::path& folder);
    ~RunFolderLock();
    RunFolderLock(const RunFolderLock&) = delete;
    RunFolderLock& operator=(const RunFolderLock&) = delete;

private:
    int fd_ = -1;
};

/// Refuses an output folder before anything is computed: one that exists (without force), is not a
/// folder, or whose nearest existing ancestor is not a writable folder (with the system's reason).
/// Creates nothing.
void checkOutputFolder(const std::filesystem::path& out, bool force);
/// Creates the folder, its missing parents and snapshots/; with force, first removes furrow's own
/// outputs (run files, checkpoint generations, snapshots/particles_*.vtp) and nothing else.
void createOutputFolder(const std::filesystem::path& out, bool force);

/// Whether the folder holds a committed checkpoint (its checkpoint.json): what --resume continues.
bool hasCheckpoint(const std::filesystem::path& folder);

/// The scene hash kept in run.json and in every checkpoint: FNV-1a of scene.toml as written, in hex.
std::string sceneHash(const std::string& sceneToml);
/// run.json: the run's fixed protocol.
std::string runJsonText(std::int64_t endStep, double timeStep, const std::string& sceneHash);

/// The part of timeseries.csv that belongs to the latest checkpoint: its length, rows and FNV-1a.
struct SeriesDigest {
    std::uint64_t bytes = 0;
    std::uint64_t rows = 0;
    std::uint64_t hash = 1469598103934665603ull;
    void add(const std::string& text) {
        bytes += text.size();
        hash = fnv1a(text, hash);
    }
};

/// Writes a run's checkpoints as atomic units (see the top of this file).
class CheckpointWriter {
public:
    /// generation: the last committed one (0: none); digest: timeseries.csv as it stands.
    CheckpointWriter(std::filesystem::path out, std::string sceneHash, std::int64_t generation, SeriesDigest digest);
    /// Appends the series' pending rows, writes generation G+1 (fieldsBytes: the field blocks, or none),
    /// commits it and removes generation G. Throws CommandError(ioFailure).
    void write(Series& series, const State& state, const std::string* fieldsBytes);

private:
    std::filesystem::path out_;
    std::string sceneHash_;
    std::int64_t generation_;
    SeriesDigest digest_;
};

/// What a resume continues, read and checked.
struct ResumePoint {
    State state;
    std::optional<FieldBlockFile> fields;  ///< for a [fields] run
    Series series;                         ///< the rows up to the checkpoint
    std::int64_t endStep = 0;              ///< from run.json
    std::int64_t generation = 0;
    SeriesDigest digest;
    std::string sceneHash;
};

/// Reads the run folder's latest checkpoint for a resume of scene (loaded from the folder's
/// scene.toml) and checks, before anything is changed: scene.toml against the scene hash in run.json
/// and checkpoint.json; run.json's end step and time step; both files of the checkpoint against their
/// sizes and hashes, the state against the scene (bodies, plow, step); the time series' prefix against
/// its hash, row by row. Throws CommandError: badInput for a folder of another scene or run,
/// ioFailure for a missing, damaged or changed file.
ResumePoint readResumePoint(const std::filesystem::path& out, const Scene& scene, const Model& model);
/// Then makes the folder the checkpoint's: cuts timeseries.csv back to the checkpoint's rows, removes
/// other generations' files and recreates snapshots/ if it was deleted.
void prepareResume(const std::filesystem::path& out, const ResumePoint& point);

}  // namespace furrow
