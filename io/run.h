// furrow — headless commands: run a scene and write its outputs, describe a scene, prepare a bed.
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
#include <stdexcept>
#include <string>

#include "scene_file.h"

namespace furrow {

/// An error that ends a command with a given exit code and a one-line reason.
class CommandError : public std::runtime_error {
public:
    CommandError(int exitCode, const std::string& message) : std::runtime_error(message), code(exitCode) {}
    int code;
};

/// Exit codes of the furrow command line.
namespace exitcode {
inline constexpr int success = 0;
inline constexpr int badInput = 1;     ///< scene file, options, output folder refused
inline constexpr int blowUp = 2;       ///< the integration blew up (BlowUpError)
inline constexpr int ioFailure = 3;    ///< an output could not be written, a state file could not be read
inline constexpr int interrupted = 130;  ///< SIGINT/SIGTERM: checkpoint written, resumable
}  // namespace exitcode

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
/// The scene's [bed] file, checked against the scene (grain count, floor, width; no plow). Throws
/// CommandError naming the file and the fix.
State loadBed(const Scene& scene);
/// Loads OUTDIR/scene.toml for a resume.
Scene resumeScene(const std::string& outDir);

/// What a scene implies before running it (grain count, tau, damping, restitution ranges, dt margins,
/// run length and an estimated wall time, from timing 200 steps of the scene if calibrate).
std::string describeScene(const Scene& scene, int threads, bool calibrate = true);

/// Prepares the scene's bed and saves it with saveState; refuses an existing file unless force.
void prepareBedFile(const Scene& scene, const std::string& path, bool force, bool quiet, bool allowUnstable,
                    int threads, const volatile std::sig_atomic_t* stopRequested);

}  // namespace furrow
