// furrow — sweeps: many runs of one scene with some keys varied (`furrow sweep`, issue 9).
//
// A sweep spec (TOML) names a base scene and the scene keys it varies:
//
//   scene = "../scenes/default.toml"   # the base scene, relative to the spec
//   replicates = 2                     # optional: preparation.seed, seed + 1, ... (a bed each)
//   [set]                              # optional: applied to every point's base scene (like --set)
//   run.total_time = 40
//   [grid]                             # every combination of these values
//   plow.angle = [15, 30, 45]
//   plow.speed = [2, 4]
//   [[points]]                         # and/or explicit points
//   plow.angle = 60
//   plow.speed = 3
//
// The output folder OUT holds
//   sweep_plan.toml         the points (names, overrides, beds); a rerun with another spec is refused
//   beds/bed_HASH.state     one prepared bed per distinct bed-affecting setting (and bed_HASH.toml)
//   points/NAME/            an ordinary run folder per point (furrow run's outputs), NAME = "angle=30_speed=4"
//   status/NAME.failed      why a point failed (blow-up, refused scene, crash)
//   logs/NAME.log           the point's stderr
//   sweep.csv, sweep.json   one row per point: swept keys, status, summary.json's statistics
//   sweep.sbatch            with --slurm: a Slurm job array, one task per point
#pragma once

#include <csignal>
#include <string>
#include <vector>

#include "run.h"

namespace furrow {

namespace exitcode {
inline constexpr int pointsFailed = 4;  ///< furrow sweep: the sweep ran, some points failed (status/NAME.failed)
}  // namespace exitcode

/// One point of a sweep: a run of the base scene with these overrides.
struct SweepPoint {
    std::string name;                    ///< folder name under points/, e.g. "angle=30_speed=4"
    std::vector<std::string> overrides;  ///< "KEY=VALUE" applied after the base scene's --set
    std::vector<std::string> values;     ///< per swept key, the value the point runs with (TOML text)
    std::string sceneHash;               ///< FNV-1a of the point's scene (sceneToToml), without the bed file
    std::string bed;                     ///< the shared bed's file name under beds/ (empty: the scene brings its own)
};

/// A sweep spec resolved into points (loadSweepSpec) or read back from OUT/sweep_plan.toml.
struct SweepPlan {
    std::string specPath;                    ///< absolute path of the spec
    std::string baseScenePath;               ///< absolute path of the base scene
    std::vector<std::string> baseOverrides;  ///< the spec's [set], then the command line's --set
    std::vector<std::string> keys;           ///< the swept scene keys (dotted), in the spec's order
    std::vector<SweepPoint> points;
};

/// Reads a sweep spec and resolves its points; every value is checked against the base scene as
/// --set checks it. Throws SceneFileError "SPEC:LINE: key: reason" (an unknown key names the nearest).
SweepPlan loadSweepSpec(const std::string& specPath, const std::vector<std::string>& commandLineOverrides);

/// The plan as TOML (what OUT/sweep_plan.toml holds), and read back.
std::string sweepPlanToToml(const SweepPlan& plan);
SweepPlan readSweepPlan(const std::string& outDir);

/// The scene of one point, with its shared bed's file under outDir/beds/ set.
Scene sweepPointScene(const SweepPlan& plan, size_t index, const std::string& outDir);

struct SlurmOptions {
    std::string partition, time, account, memory;
    int cpusPerTask = 1;
    std::vector<std::string> extra;  ///< more "#SBATCH" options, e.g. "--qos=short"
};

struct SweepOptions {
    std::string specPath;
    std::string outDir;
    std::vector<std::string> overrides;  ///< --set for every point
    int jobs = 1;                         ///< points at once
    int threads = 0;                      ///< threads per point (0: the machine's cores / jobs)
    long long point = -1;                 ///< run only this point (a Slurm array task), 0-based
    bool slurm = false;                   ///< write OUT/sweep.sbatch instead of running
    SlurmOptions slurmOptions;
    bool retryFailed = false;             ///< run failed points again from scratch
    bool quiet = false;
    bool allowUnstable = false;
    const volatile std::sig_atomic_t* stopRequested = nullptr;
};

/// furrow sweep SPEC -o OUT: runs the points not yet finished (resuming interrupted ones), -j at a
/// time as child processes of this binary, then writes the table. With point >= 0 runs that point
/// only; with slurm writes the job array. Returns the exit code (0, 4 if points failed, 130).
int runSweep(const SweepOptions& options);

/// furrow sweep --collect OUT: the table from whatever points have finished. Returns 0, or 4 if some
/// points failed.
int collectSweep(const std::string& outDir, bool quiet);

}  // namespace furrow
