// furrow — the command line.
//
//   furrow                          the app on the embedded default scene (with a display; without one,
//                                   the headless run printing lift, drag and plowed mass, no files)
//   furrow gui [SCENE.toml]         the app (SDL2 + ImGui) on a scene
//   furrow run SCENE.toml -o OUT    simulate without a display and write the outputs (io/run.h)
//   furrow run --resume OUT         continue a stopped run
//   furrow info SCENE.toml          what a scene implies before running it
//   furrow prepare SCENE.toml -o bed.state   prepare and save a bed, for [bed] file = ...
//   furrow sweep SPEC.toml -o OUT [-j N]      many runs of a scene with keys varied (io/sweep.h)
//   furrow sweep --collect OUT                the sweep's table from the points that have finished
//   furrow keys                     every scene-file key as Markdown (docs/SCENE_KEYS.md)
//
// Exit codes: 0 success, 1 bad input, 2 blow-up, 3 I/O failure, 4 a sweep with failed points,
// 130 interrupted (resumable).
#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bed.h"
#include "build_info.h"
#include "command.h"
#include "run.h"
#include "scene_info.h"
#include "scene_file.h"
#include "sweep.h"
#include "scene_keys.h"
#include "accuracy.h"
#ifdef FURROW_HAVE_RENDER
#include "render_command.h"  // furrow render (app/headless/)
#endif
#ifdef FURROW_HAVE_GUI
#include "gui_app.h"  // furrow gui (app/gui/)
#endif

namespace {

volatile std::sig_atomic_t stopRequested = 0;

extern "C" void requestStop(int) { stopRequested = 1; }

void installSignalHandlers() {
    struct sigaction action = {};
    action.sa_handler = requestStop;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
}

furrow::Scene loadScene(const std::string& path, const std::vector<std::string>& overrides) {
    try {
        return furrow::loadSceneFile(path, overrides);
    } catch (const furrow::SceneFileError& error) {
        throw furrow::CommandError(furrow::exitcode::badInput, error.what());
    }
}

int fail(int code, const std::string& message) {
    std::fprintf(stderr, "furrow: %s\n", message.c_str());
    return code;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"furrow: a 2D granular DEM lab for a plow dragged over a bed of sand (Percier et al. 2011).\n"
                 "With no arguments, runs the small default scene and prints lift, drag and plowed mass.",
                 "furrow"};
    app.set_version_flag("--version", std::string(furrow::furrowVersion()) + " (" + furrow::furrowCommit() + ")");
    app.require_subcommand(0, 1);

    std::string scenePath, outDir, resumeDir;
    bool force = false, quiet = false, allowUnstable = false;
    int threads = 0;
    long long crashAtStep = -1;
    std::vector<std::string> overrides;
    bool noCalibrate = false;
    const char* setHelp = "Override a scene key: --set run.total_time=5 --set plow.angle=30 (TOML values; checked like the file)";

    auto* run = app.add_subcommand("run", "Simulate a scene without a display and write its outputs to a folder");
    run->add_option("scene", scenePath, "Scene file (TOML); not needed with --resume")->check(CLI::ExistingFile);
    run->add_option("-o,--output", outDir, "Output folder (refused if it exists, unless --force)");
    run->add_option("--resume", resumeDir, "Continue the stopped run in this folder from its checkpoint");
    run->add_flag("--force", force, "Overwrite the outputs in an existing output folder");
    run->add_flag("-q,--quiet", quiet, "No progress line (for scripts)");
    run->add_flag("--allow-unstable", allowUnstable, "Run a time step past the stability limit");
    run->add_option("-j,--threads", threads, "Worker threads (default: the scene's numerics.threads)")->check(CLI::Range(1, 256));
    run->add_option("--set", overrides, setHelp)->allow_extra_args(false);
    run->add_option("--crash-at-step", crashAtStep, "Testing: exit abruptly at this step, as a crash would")->group("");

    auto* info = app.add_subcommand("info", "Show what a scene implies before running it (tau, damping, restitution, dt margin, run length)");
    info->add_option("scene", scenePath, "Scene file (TOML)")->required()->check(CLI::ExistingFile);
    info->add_option("-j,--threads", threads, "Threads to assume for the wall-time estimate")->check(CLI::Range(1, 256));
    info->add_option("--set", overrides, setHelp)->allow_extra_args(false);
    info->add_flag("--no-calibrate", noCalibrate,
                   "Estimate the wall time from a fixed throughput instead of timing the scene");

    auto* keys = app.add_subcommand("keys", "Print the reference of every scene-file key as Markdown (docs/SCENE_KEYS.md)");

    auto* prepare = app.add_subcommand("prepare", "Prepare a scene's bed (drop and settle) and save it for [bed] file = ...");
    prepare->add_option("scene", scenePath, "Scene file (TOML)")->required()->check(CLI::ExistingFile);
    prepare->add_option("-o,--output", outDir, "Bed file to write (e.g. bed.state)")->required();
    prepare->add_flag("--force", force, "Overwrite an existing bed file");
    prepare->add_flag("-q,--quiet", quiet, "No progress line");
    prepare->add_flag("--allow-unstable", allowUnstable, "Accept a time step past the stability limit");
    prepare->add_option("-j,--threads", threads, "Worker threads")->check(CLI::Range(1, 256));
    prepare->add_option("--set", overrides, setHelp)->allow_extra_args(false);

    furrow::SweepOptions sweepOptions;
    std::string collectDir;
    auto* sweep = app.add_subcommand("sweep", "Run a sweep: a base scene with keys varied (a grid and/or listed points), "
                                              "each point a run folder under OUT/points/, then OUT/sweep.csv and sweep.json");
    sweep->add_option("spec", sweepOptions.specPath, "Sweep spec (TOML; io/sweep.h and the README show one)")->check(CLI::ExistingFile);
    sweep->add_option("-o,--output", sweepOptions.outDir, "Output folder (a rerun of the same spec into it resumes)");
    sweep->add_option("-j,--jobs", sweepOptions.jobs, "Points run at once (child processes)")->check(CLI::Range(1, 256));
    sweep->add_option("--threads", sweepOptions.threads, "Threads per point (default: the cores divided by -j)")->check(CLI::Range(1, 256));
    sweep->add_option("--set", sweepOptions.overrides, "Override a key of every point's base scene: --set run.total_time=5")
        ->allow_extra_args(false);
    sweep->add_flag("--retry-failed", sweepOptions.retryFailed, "Run the points that failed before again, from scratch");
    sweep->add_flag("-q,--quiet", sweepOptions.quiet, "No progress line");
    sweep->add_flag("--allow-unstable", sweepOptions.allowUnstable, "Run time steps past the stability limit");
    sweep->add_option("--point", sweepOptions.point, "Run only this point (0-based; what a Slurm array task runs)")
        ->check(CLI::Range(0LL, 100000000LL));
    sweep->add_option("--collect", collectDir, "Build OUT/sweep.csv and sweep.json from the points that have finished (no spec needed)");
    sweep->add_flag("--slurm", sweepOptions.slurm, "Write OUT/sweep.sbatch, a Slurm job array of one task per point, instead of running");
    sweep->add_option("--partition", sweepOptions.slurmOptions.partition, "--slurm: the partition");
    sweep->add_option("--time", sweepOptions.slurmOptions.time, "--slurm: each task's time limit (e.g. 2:00:00)");
    sweep->add_option("--account", sweepOptions.slurmOptions.account, "--slurm: the account to charge");
    sweep->add_option("--mem", sweepOptions.slurmOptions.memory, "--slurm: memory per task (e.g. 2G)");
    sweep->add_option("--cpus-per-task", sweepOptions.slurmOptions.cpusPerTask, "--slurm: cores per task (the point's threads)")
        ->check(CLI::Range(1, 256));
    sweep->add_option("--sbatch-option", sweepOptions.slurmOptions.extra, "--slurm: another #SBATCH line, e.g. --sbatch-option=--qos=short")
        ->allow_extra_args(false);

    furrow::AccuracyOptions accuracyOptions;
    auto* accuracy = app.add_subcommand("accuracy", "Speed against accuracy: reference problems over a grid of numerical settings, "
                                                    "each run timed; OUT/pareto.csv, pareto.png, summary.txt (--stability: the stability map)");
    accuracy->add_option("-o,--output", accuracyOptions.outDir, "Output folder (refused if it exists, unless --force)");
    accuracy->add_flag("--quick", accuracyOptions.quick, "A subset of about 2 minutes (a small plow bed, fewer settings)");
    accuracy->add_flag("--stability", accuracyOptions.stability,
                       "Bisect the critical dt/tau of each integrator in double and float (pair kinds, the plow at v = 2, 4, 8, 16): "
                       "OUT/stability.csv, stability.png");
    accuracy->add_flag("--force", accuracyOptions.force, "Overwrite the outputs in an existing output folder");
    accuracy->add_flag("-q,--quiet", accuracyOptions.quiet, "No progress line");
    accuracy->add_option("--scale", accuracyOptions.scale, "Testing: scale every run length by this (0, 1]")->group("");

#ifdef FURROW_HAVE_RENDER
    const auto renderOptions = furrow::addRenderCommand(app);
#endif

#ifdef FURROW_HAVE_GUI
    furrow::gui::GuiOptions guiOptions;
    std::string guiScene;
    auto* gui = app.add_subcommand("gui", "Open the interactive app (a window) on a scene; the default scene if none");
    gui->add_option("scene", guiScene, "Scene file (TOML)")->check(CLI::ExistingFile);
    gui->add_option("--set", overrides, setHelp)->allow_extra_args(false);
    gui->add_option("-j,--threads", guiOptions.threads, "Simulation threads (default: the scene's)")->check(CLI::Range(1, 256));
    gui->add_option("--size", guiOptions.width, "Window width in pixels (the height is 9/16 of it)")->check(CLI::Range(320, 8192));
    gui->add_option("--record", guiOptions.recordFolder, "Record PNG frames and movie.mp4 into this folder from the start (as the Record panel)");
    std::string guiColorBy = "speed", guiField = "none";
    gui->add_option("--color-by", guiColorBy, "Grain colour at the start (the View panel's): " + furrow::render::grainColoringNames())
        ->capture_default_str();
    gui->add_option("--field", guiField, "Heatmap at the start: " + furrow::fieldOptionNames())->capture_default_str();
    gui->add_flag("--streamlines", guiOptions.view.streamlines, "Plow-frame streamlines at the start");
    gui->add_flag("--help-overlay", guiOptions.showHelp, "Open with the help overlay of keys and mouse actions (F1 or ? toggles it)");
    gui->add_flag("--paused", guiOptions.startPaused, "Open with the simulation paused (Run in the Numerics panel starts it)");
    gui->add_option("--max-fps", guiOptions.maxFramesPerSecond, "Frame-rate cap (default: 40 on a software renderer, else 60)")
        ->check(CLI::Range(1.0, 1000.0));
    gui->add_option("--frames", guiOptions.frames, "Testing: exit after N frames once the plow is placed")->check(CLI::Range(1, 1000000));
    gui->add_option("--until-time", guiOptions.untilTime,
                    "Testing: exit at the first frame showing simulated time T (sqrt(d/g)) or later, once the plow is placed")
        ->check(CLI::PositiveNumber);
    gui->add_option("--screenshot", guiOptions.screenshot, "Testing: write the window as a PNG at the last frame (with --frames or --until-time)");
    gui->add_option("--save-plots", guiOptions.savePlotsFolder,
                    "Write the plots shown at the last frame (with --frames or --until-time) into this folder, as PNG and CSV, as the Save plots button does");
    // The app; without a display, say so and name the headless commands. fallback: run the table instead.
    auto openApp = [&](const std::string& path, bool fallback) -> int {
        std::string why;
        if (!furrow::gui::displayAvailable(why)) {
            const std::string shown = path.empty() ? "assets/scenes/default.toml" : path;
            std::fprintf(stderr,
                         "furrow: no display for the window (%s). Headless: furrow run %s -o runs/out  or  furrow render %s -o frames/\n",
                         why.c_str(), shown.c_str(), shown.c_str());
            return fallback ? -1 : furrow::exitcode::badInput;
        }
        furrow::Scene scene = path.empty() ? furrow::parseScene(furrow::defaultSceneText(), "default.toml (built in)", ".", overrides)
                                           : loadScene(path, overrides);
        guiOptions.sceneSource = path.empty() ? "default.toml (built in)" : path;
        if (!furrow::render::parseGrainColoring(guiColorBy, guiOptions.view.coloring))
            throw furrow::CommandError(furrow::exitcode::badInput,
                                       "--color-by '" + guiColorBy + "': use one of " + furrow::render::grainColoringNames());
        if (!furrow::render::parseField(guiField, guiOptions.view.field))
            throw furrow::CommandError(furrow::exitcode::badInput, "--field '" + guiField + "': use one of " + furrow::fieldOptionNames());
        guiOptions.height = guiOptions.width * 9 / 16;
        if (!scene.run.bedFile.empty()) guiOptions.bed = furrow::loadBed(scene);  // checked against the scene
        guiOptions.scene = std::move(scene);
        guiOptions.stopRequested = &stopRequested;
        try {
            return furrow::gui::runGui(guiOptions);
        } catch (const furrow::gui::NoDisplayError& error) {
            std::fprintf(stderr, "furrow: %s. Headless: furrow run %s -o runs/out\n", error.what(),
                         path.empty() ? "assets/scenes/default.toml" : path.c_str());
            return fallback ? -1 : furrow::exitcode::badInput;
        }
    };
#endif

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& error) {
        if (error.get_exit_code() == 0) return app.exit(error);  // --help, --version
        return fail(furrow::exitcode::badInput, std::string(error.what()) + " (see furrow --help)");
    }

    installSignalHandlers();
    try {
        if (*keys) {
            std::fputs(furrow::sceneKeysMarkdown().c_str(), stdout);
            return furrow::exitcode::success;
        }
        if (*run) {
            furrow::RunOptions options;
            options.force = force;
            options.quiet = quiet;
            options.allowUnstable = allowUnstable;
            options.threads = threads;
            options.crashAtStep = crashAtStep;
            options.stopRequested = &stopRequested;
            furrow::Scene scene;
            if (!resumeDir.empty()) {
                if (!outDir.empty() && outDir != resumeDir)
                    return fail(furrow::exitcode::badInput, "give either -o or --resume, not both");
                if (!overrides.empty()) return fail(furrow::exitcode::badInput, "--set cannot change a run being resumed");
                options.resume = true;
                options.outDir = resumeDir;
                scene = furrow::resumeScene(resumeDir);
            } else {
                if (scenePath.empty()) return fail(furrow::exitcode::badInput, "run: give a scene file (or --resume OUTDIR); see furrow run --help");
                if (outDir.empty()) return fail(furrow::exitcode::badInput, "run: give an output folder with -o OUTDIR");
                options.outDir = outDir;
                scene = loadScene(scenePath, overrides);
            }
            const auto result = furrow::runScene(scene, options);
            std::printf("furrow: run complete: %lld steps, state hash %016llx, outputs in %s\n",
                        static_cast<long long>(result.steps), static_cast<unsigned long long>(result.stateHash),
                        options.outDir.c_str());
            return furrow::exitcode::success;
        }
#ifdef FURROW_HAVE_RENDER
        if (furrow::renderCommandSelected(*renderOptions)) return furrow::runRenderCommand(*renderOptions, &stopRequested);
#endif
        if (*sweep) {
            if (!collectDir.empty()) {
                if (!sweepOptions.specPath.empty() || !sweepOptions.outDir.empty())
                    return fail(furrow::exitcode::badInput, "sweep --collect OUT takes no spec and no -o");
                return furrow::collectSweep(collectDir, sweepOptions.quiet);
            }
            if (sweepOptions.specPath.empty()) return fail(furrow::exitcode::badInput, "sweep: give a spec (or --collect OUT); see furrow sweep --help");
            if (sweepOptions.outDir.empty()) return fail(furrow::exitcode::badInput, "sweep: give an output folder with -o OUT");
            if (sweepOptions.slurm && sweepOptions.point >= 0) return fail(furrow::exitcode::badInput, "give either --slurm or --point");
            sweepOptions.stopRequested = &stopRequested;
            return furrow::runSweep(sweepOptions);
        }
        if (*accuracy) {
            accuracyOptions.stopRequested = &stopRequested;
            return furrow::runAccuracy(accuracyOptions);
        }
        if (*info) {
            std::fputs(furrow::describeScene(loadScene(scenePath, overrides), threads, !noCalibrate).c_str(), stdout);
            return furrow::exitcode::success;
        }
        if (*prepare) {
            furrow::prepareBedFile(loadScene(scenePath, overrides), outDir, force, quiet, allowUnstable, threads, &stopRequested);
            return furrow::exitcode::success;
        }

#ifdef FURROW_HAVE_GUI
        if (*gui) return openApp(guiScene, false);
        // No subcommand: the app on the default scene if there is a display.
        if (const int code = openApp("", true); code >= 0) return code;
        std::fprintf(stderr, "furrow: running the default scene headless instead (a table of lift, drag, plowed mass)\n");
#endif
        // No subcommand (and no window): the default scene headless with a table on stdout.
        const auto scene = furrow::parseScene(furrow::defaultSceneText(), "default.toml (built in)");
        std::printf("furrow: preparing a bed of %d grains (L = %g d)\n", scene.params.grains.count, scene.params.domain.length);
        std::fflush(stdout);
        furrow::RunOptions options;
        options.table = true;
        options.quiet = true;
        options.stopRequested = &stopRequested;
        const auto start = std::chrono::steady_clock::now();
        const auto result = furrow::runScene(scene, options);
        std::printf("done in %.1f s (%lld steps, state hash %016llx)\n",
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                    static_cast<long long>(result.steps), static_cast<unsigned long long>(result.stateHash));
        return furrow::exitcode::success;
    } catch (const furrow::CommandError& error) {
        return fail(error.code, error.what());
    } catch (const furrow::SceneFileError& error) {
        return fail(furrow::exitcode::badInput, error.what());
    } catch (const std::exception& error) {
        return fail(furrow::exitcode::ioFailure, error.what());
    }
}
