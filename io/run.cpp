// furrow — the run driver: a scene run with checkpoints, snapshots, the time series and, at the end,
// the fields and summary.json (see run.h).
#include "run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include <unistd.h>

#include "bed.h"
#include "bed_file.h"
#include "build_info.h"
#include "field_output.h"
#include "field_recorder.h"
#include "json_text.h"
#include "outputs.h"
#include "summary.h"
#include "timeseries.h"

namespace fs = std::filesystem;

namespace furrow {

namespace {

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

/// The run's progress line: sim time, steps/s, particle-steps/s, time left.
struct RunProgress {
    ProgressLine line;
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
    std::int64_t firstStep = 0;

    void update(std::int64_t step, std::int64_t endStep, double time, double endTime, std::int64_t bodies, bool force = false) {
        if (!line.due(force)) return;
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const double rate = elapsed > 0 ? static_cast<double>(step - firstStep) / elapsed : 0.0;
        char text[200];
        std::snprintf(text, sizeof text, "t = %.2f / %.2f  step %lld  %.3g steps/s  %.3g particle-steps/s  left %s",
                      time, endTime, static_cast<long long>(step), rate, rate * static_cast<double>(bodies),
                      rate > 0 ? duration(static_cast<double>(endStep - step) / rate).c_str() : "?");
        line.show(text);
    }
    void finish() { line.finish(); }
};

void setThreads(Scene& scene, int threads) {
    if (threads > 0) scene.params.numerics.threads = threads;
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
            checkStateFits(checkpoint, model);
        } catch (const StateFileError& error) {
            throw CommandError(exitcode::ioFailure, error.what());
        } catch (const StateError& error) {
            throw CommandError(exitcode::ioFailure, (out / "checkpoint.state").string() + ": " + error.what());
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
        std::vector<std::int32_t> counts;
        world.contactCounts(counts);  // the contacts of the last step (the same list the forces used)
        writeFileAtomic((out / "snapshots" / name).string(), vtpText(world.state(), scene.params.domain.length, counts));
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
    RunProgress progress{ProgressLine(!options.quiet && files)};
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
                if (recorder->wanted(world, run, scene.params.plow.enabled)) recorder->sample(world);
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
            const Summary summary = summarize(scene, model, series, out, result.stateHash, state.step, wall, fields);
            writeFileAtomic((out / "summary.json").string(), summary.json);
            std::fputs(summary.table.c_str(), stdout);
            std::fflush(stdout);
        } catch (const std::runtime_error& error) {
            if (dynamic_cast<const CommandError*>(&error)) throw;
            throw CommandError(exitcode::ioFailure, error.what());
        }
    }
    return result;
}

}  // namespace furrow
