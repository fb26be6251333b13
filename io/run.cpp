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
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>

#include <unistd.h>

#include "bed.h"
#include "bed_file.h"
#include "build_info.h"
#include "field_output.h"
#include "field_recorder.h"
#include "json_text.h"
#include "outputs.h"
#include "run_folder.h"
#include "summary.h"
#include "surface.h"
#include "timeseries.h"
#include "vtk_xml.h"

namespace fs = std::filesystem;

namespace furrow {

namespace {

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
    if (!fs::exists(out / "scene.toml") || !fs::exists(out / "run.json"))
        throw CommandError(exitcode::badInput, "--resume " + outDir + ": not a furrow run folder (no scene.toml and run.json)");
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
    // One process at a time in a run folder: the lock is taken before anything in it is read for a
    // resume or removed by --force, and held until the run ends.
    std::optional<RunFolderLock> lock;
    if (files && options.resume) lock.emplace(out);
    if (files && !options.resume) {
        checkOutputFolder(out, options.force);
        if (options.force && fs::is_directory(out)) lock.emplace(out);
    }
    const auto wallStart = std::chrono::steady_clock::now();

    World world(scene.params);
    Series series;
    std::unique_ptr<FieldRecorder> recorder;  // [fields]; only for runs that write files
    std::int64_t endStep = 0;
    const auto stop = options.stopRequested;
    const auto& run = scene.run;
    std::string hash;              // the scene's (run.json and every checkpoint)
    std::int64_t generation = 0;   // the last committed checkpoint
    SeriesDigest digest;           // timeseries.csv as committed
    if (options.resume) {
        ResumePoint point = readResumePoint(out, scene, model);  // checks everything; changes nothing
        prepareResume(out, point);
        endStep = point.endStep;
        hash = point.sceneHash;
        generation = point.generation;
        digest = point.digest;
        series = std::move(point.series);
        world.restoreState(point.state);  // rebuilds the neighbour list the checkpointed run had
        if (point.fields) {
            recorder = std::make_unique<FieldRecorder>(run.fields, point.fields->grid, point.fields->samplesPerBlock,
                                                       scene.params.domain.length);
            recorder->restore(*point.fields);
        }
        std::fprintf(stderr, "furrow: resuming %s at step %lld (t = %.3f) of %lld\n", out.c_str(),
                     static_cast<long long>(point.state.step), point.state.time, static_cast<long long>(endStep));
    } else {
        try {
            if (!run.bedFile.empty()) world.restoreState(loadBed(scene));
            else world.prepareBed(preparationProgress(options.quiet, stop));
            if (!options.quiet && ::isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
            world.placePlow();
        } catch (const ParameterError& error) {
            throw CommandError(exitcode::badInput, sceneErrorText(scene, error));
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
    // A checkpoint is one unit (run_folder.h): a kill at any point leaves the last whole one.
    std::optional<CheckpointWriter> checkpoints;
    auto checkpoint = [&] {
        if (!files) return;
        const State state = world.captureState();
        const std::string fieldsBytes = recorder ? recorder->checkpointBytes(state.step) : std::string();
        checkpoints->write(series, state, recorder ? &fieldsBytes : nullptr);
    };
    // snapshots/particles.pvd lists the snapshots as one time series for ParaView, rewritten (atomically)
    // with each. A resumed run starts from the snapshots already there, up to its own step (its time from
    // the step: dt is fixed in a run); later ones are written again as the run passes them.
    std::map<std::int64_t, PvdEntry> snapshots;
    bool snapshotsListed = false;
    auto snapshot = [&] {
        if (!files) return;
        const std::int64_t step = world.state().step;
        if (!snapshotsListed && options.resume) {
            static const std::regex written(R"(particles_([0-9]+)\.vtp)");
            std::error_code ec;
            for (const auto& entry : fs::directory_iterator(out / "snapshots", ec)) {
                std::smatch match;
                const std::string file = entry.path().filename().string();
                if (!std::regex_match(file, match, written)) continue;
                const std::int64_t earlier = std::stoll(match[1]);
                if (earlier < step) snapshots[earlier] = {static_cast<double>(earlier) * model.timeStep, file};
            }
        }
        snapshotsListed = true;
        char name[64];
        std::snprintf(name, sizeof name, "particles_%010lld.vtp", static_cast<long long>(step));
        std::vector<std::int32_t> counts;
        world.contactCounts(counts);  // the contacts of the last step (the same list the forces used)
        writeFileAtomic((out / "snapshots" / name).string(), vtpText(world.state(), scene.params.domain.length, counts));
        snapshots[step] = {world.state().time, name};
        std::vector<PvdEntry> listed;
        for (const auto& [ignored, entry] : snapshots) listed.push_back(entry);
        writeFileAtomic((out / "snapshots" / "particles.pvd").string(), pvdText(listed));
    };

    if (files && options.resume) checkpoints.emplace(out, hash, generation, digest);
    if (files && !options.resume) {
        try {
            createOutputFolder(out, options.force);
            if (!lock) {
                lock.emplace(out);
                // Another run may have made the folder while this one prepared its bed.
                if (!options.force && fs::exists(out / "scene.toml"))
                    throw CommandError(exitcode::badInput, "output folder " + out.string() + " was filled by another run meanwhile");
            }
            const std::string sceneText = sceneToToml(scene);
            hash = sceneHash(sceneText);
            writeFileAtomic((out / "scene.toml").string(), sceneText);
            writeFileAtomic((out / "run.json").string(), runJsonText(endStep, model.timeStep, hash));
            const std::string header = timeseriesHeader() + "\n";
            writeFileAtomic((out / "timeseries.csv").string(), header);
            digest.add(header);
            checkpoints.emplace(out, hash, generation, digest);
            if (run.snapshotInterval > 0) snapshot();
            checkpoint();
        } catch (const std::runtime_error& error) {
            if (dynamic_cast<const CommandError*>(&error)) throw;
            throw CommandError(exitcode::ioFailure, error.what());
        }
    }

    // surface.csv: the bed's profile when the plow is placed (lap 0) and each time its tip has travelled
    // one more period L (io/surface.h), rewritten whole at each lap. A resumed run keeps the laps up to
    // its checkpoint and goes on from there (a lap's profile is a function of the state of its step).
    const bool recordSurface = files && scene.params.plow.enabled && scene.params.plow.speed != 0;
    SurfaceRecord surface;
    surface.length = scene.params.domain.length;
    surface.columns = surfaceColumns(scene.params);
    int lastLap = lapOf(world.state(), scene.params);
    auto writeSurface = [&] { writeFileAtomic((out / "surface.csv").string(), surfaceCsv(surface)); };
    if (recordSurface) {
        if (options.resume) {
            std::error_code missing;
            if (fs::exists(out / "surface.csv", missing)) {
                try {
                    SurfaceRecord written = readSurfaceCsv(out / "surface.csv");
                    if (written.columns == surface.columns)
                        for (auto& lap : written.laps)
                            if (lap.time <= world.state().time) surface.laps.push_back(std::move(lap));
                } catch (const std::runtime_error& error) {
                    throw CommandError(exitcode::ioFailure, std::string("resume: ") + error.what());
                }
            }
        } else {
            surface.laps.push_back(measureLap(world.state(), scene.params, 0, surface.columns));
            writeSurface();
        }
    }
    // Steps to the next whole lap (the loop stops there; a rounding short is caught one step later).
    auto nextLapStep = [&](std::int64_t now) -> std::int64_t {
        if (!recordSurface) return std::numeric_limits<std::int64_t>::max();
        const auto& plow = world.state().plow;
        const double travelled = (plow.tipX - scene.params.plow.startX) * (scene.params.plow.speed > 0 ? 1.0 : -1.0);
        const double left = (lastLap + 1) * scene.params.domain.length - travelled;
        const double perStep = std::fabs(scene.params.plow.speed) * model.timeStep;
        return now + std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(left / perStep - 1e-6)));
    };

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
                                          nextMultiple(now, recorder ? run.fields.sampleInterval : 0), now + 1000, nextLapStep(now)});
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
            if (recordSurface && lapOf(state, scene.params) > lastLap) {
                lastLap = lapOf(state, scene.params);
                surface.laps.push_back(measureLap(state, scene.params, lastLap, surface.columns));
                writeSurface();
            }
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
            // The final state is always snapshotted, whether or not its step is a multiple of the interval.
            if (run.snapshotInterval > 0 && state.step % run.snapshotInterval != 0) snapshot();
            checkpoint();
            const std::string fields = recorder ? finishFields(*recorder, scene, series, out) : std::string();
            const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
            std::string ripples;
            if (recordSurface) {
                ripples = ripplesJson(analyzeSurface(surface, scene.params.domain.length / std::fabs(scene.params.plow.speed),
                                                     run.rippleSmoothing, scene.params.plow.speed < 0 ? -1.0 : 1.0));
                if (surface.laps.size() >= 2) writeSurfacePicture(surface, (out / "surface.png").string());
            }
            const Summary summary = summarize(scene, model, series, out, result.stateHash, state.step, wall, fields, ripples);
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
