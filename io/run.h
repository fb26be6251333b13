// furrow — the run driver: run a scene (or resume a run) and write its run folder.
//
// A run folder holds
//   scene.toml        the scene as it was run (every parameter written out)
//   run.json          the run's fixed protocol (end step, time step), written once at the start
//   timeseries.csv    one row per sample (columns from furrow::Observables), appended and flushed at
//                     checkpoints
//   checkpoint.state  the latest checkpoint (saveState, atomic)
//   snapshots/particles_STEP.vtp   VTK polydata for ParaView, and particles.pvd listing them
//   spectra.csv       power spectra of lift and drag (at the end)
//   fields.csv, fields.vti   time-averaged coarse-grained fields ([fields]; io/field_output.h), at the end
//   fields.state      the field sample blocks at the latest checkpoint (same step as checkpoint.state)
//   summary.json      steady-state means and errors, ...: written last; its presence marks a complete run
//   error.txt         why the run stopped, if it blew up
// Every file but the appended time series is written to NAME.partial and renamed.
#pragma once

#include <csignal>
#include <cstdint>
#include <functional>
#include <string>

#include "command.h"
#include "scene_file.h"

namespace furrow {

struct RunOptions {
    std::string outDir;            ///< run folder; empty: no files (the table-printing default run)
    bool force = false;            ///< reuse an existing folder (its furrow outputs are removed)
    bool resume = false;           ///< continue the run in outDir from its checkpoint
    bool quiet = false;            ///< no progress line
    bool allowUnstable = false;    ///< run a time step past the stability limit
    bool table = false;            ///< print a line of lift, drag and plowed mass per unit time to stdout
    int threads = 0;               ///< worker threads (0: the scene's)
    std::int64_t crashAtStep = -1; ///< testing: exit abruptly (no flush, no checkpoint) at this step
    const volatile std::sig_atomic_t* stopRequested = nullptr;  ///< set by a signal handler
};

/// What a completed run ended with.
struct RunResult {
    std::uint64_t stateHash = 0;
    std::int64_t steps = 0;
};

/// Runs a scene (or resumes the run in options.outDir, whose scene.toml is then used).
/// Throws CommandError with the exit code and reason.
RunResult runScene(const Scene& scene, const RunOptions& options);
/// Loads OUTDIR/scene.toml for a resume.
Scene resumeScene(const std::string& outDir);

}  // namespace furrow
