// furrow — the render subcommand (see render_command.h).
#include "render_command.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <vector>

#include <CLI/CLI.hpp>
#include <unistd.h>

#include "bed_file.h"
#include "frame_worker.h"
#include "command.h"
#include "scene_file.h"
#include "snapshot.h"
#include "surface.h"

namespace fs = std::filesystem;

namespace furrow {

struct RenderCommandOptions {
    CLI::App* command = nullptr;
    std::string scenePath, outDir, from, size = "1280x720", colorBy = "speed", field = "none", colormap;
    std::string movie, ffmpeg, camera, pan, grainRange, fieldRange, surfaceRun;
    std::vector<std::string> overrides;  ///< --set KEY=VALUE
    long long every = 0, frames = 0, cgEvery = 0;
    double fps = 0, duration = 0, start = 0, zoom = 1, movieRate = 30, cgCell = 0.5, cgWidth = 1.0;
    int threads = 0, seeds = 16;
    bool streamlines = false, log = false, linear = false, quiet = false, noPng = false, allowUnstable = false, movieCompact = false;
};

namespace {

/// CLI11 checks of a number's sign whose message says what is wanted: CLI11's PositiveNumber and
/// NonNegativeNumber print "Value 0 not in range 0.000000 to 1797693134862315708...".
CLI::Validator numberAbove(bool allowZero) {
    return CLI::Validator(
        [allowZero](std::string& text) -> std::string {
            double value = 0;
            if (!CLI::detail::lexical_cast(text, value)) return "'" + text + "' is not a number";
            if (allowZero ? value >= 0 : value > 0) return {};
            return std::string(allowZero ? "must be 0 or more" : "must be greater than 0") + ", not " + text;
        },
        allowZero ? "NONNEGATIVE" : "POSITIVE");
}
const CLI::Validator positiveNumber = numberAbove(false);
const CLI::Validator nonNegativeNumber = numberAbove(true);

}  // namespace

std::shared_ptr<RenderCommandOptions> addRenderCommand(CLI::App& app) {
    auto o = std::make_shared<RenderCommandOptions>();
    auto* c = app.add_subcommand("render", "Simulate a scene and draw it without a display: PNG frames and an H.264 movie");
    o->command = c;
    c->add_option("scene", o->scenePath, "Scene file (TOML); not needed with --surface")->check(CLI::ExistingFile);
    c->add_option("--surface", o->surfaceRun,
                  "Draw the space-time picture of a run's surface.csv (lap against x, colour h - mean) into OUTDIR/surface.png "
                  "and analyse its ripples again (OUTDIR/ripples.json, with the run's scene.toml) instead of simulating")
        ->check(CLI::ExistingDirectory);
    c->add_option("--set", o->overrides,
                  "Override a scene key: --set plow.angle=30 --set 'bed.file=\"bed.state\"' (TOML values; checked like the file)")
        ->allow_extra_args(false);
    c->add_option("-o,--output", o->outDir, "Folder for frame_NNNNNN.png and frames.csv (created if needed)")->required();
    c->add_option("--every", o->every, "Steps between frames")->check(positiveNumber);
    c->add_option("--fps", o->fps, "Frames per unit of simulated time sqrt(d/g), instead of --every (default 10)")
        ->check(positiveNumber);
    c->add_option("--frames", o->frames, "Number of frames (default: the scene's run.total_time)")->check(positiveNumber);
    c->add_option("--duration", o->duration, "Simulated time to render, instead of --frames (sqrt(d/g))")->check(positiveNumber);
    c->add_option("--start", o->start, "Simulate this long after placing the plow before the first frame (sqrt(d/g))")
        ->check(nonNegativeNumber);
    c->add_option("--size", o->size, "Image size WIDTHxHEIGHT in pixels")->capture_default_str();
    c->add_option("--color-by", o->colorBy, "Grain colour: " + render::grainColoringNames())->capture_default_str();
    c->add_option("--field", o->field,
                  "Coarse-grained heatmap (plow frame): " + fieldOptionNames() +
                      "; several, comma separated, write frame_N_FIELD.png for all but the first (the movie shows the first)")
        ->capture_default_str();
    std::string logFields;  // the heatmaps drawn on a log scale by default (the field table's)
    for (const FieldInfo& f : fieldTable())
        if (f.heatmap() && f.logScale) logFields += (logFields.empty() ? "" : " and ") + std::string(f.option);
    c->add_flag("--log", o->log, "Logarithmic colour scale for every field (default: log for " + logFields + ")");
    c->add_flag("--linear", o->linear, "Linear colour scale for every field");
    c->add_option("--colormap", o->colormap, "viridis, magma, inferno, plasma or coolwarm (default: per quantity)");
    c->add_option("--range", o->fieldRange, "Field colour range LOW,HIGH (default: 2% to 98% of the values)");
    c->add_option("--grain-range", o->grainRange, "Grain colour range LOW,HIGH (default: 1% to 99% of the values)");
    c->add_flag("--streamlines", o->streamlines, "Velocity streamlines in the plow frame, through the coarse-grained field");
    c->add_option("--seeds", o->seeds, "Number of streamlines")->check(CLI::Range(1, 500))->capture_default_str();
    c->add_option("--cg-every", o->cgEvery, "Steps between coarse-graining samples (default: a quarter of --every, at most 200)")
        ->check(positiveNumber);
    c->add_option("--cg-cell", o->cgCell, "Coarse-graining cell size (d)")->check(positiveNumber)->capture_default_str();
    c->add_option("--cg-width", o->cgWidth, "Gaussian kernel width w (d)")->check(positiveNumber)->capture_default_str();
    c->add_option("--camera", o->camera, "Fixed camera X,Y,WIDTH (d) instead of following the plow");
    c->add_option("--zoom", o->zoom, "Zoom factor on the default camera (2 shows half the width)")->check(positiveNumber);
    c->add_option("--pan", o->pan, "Shift the camera by DX,DY (d)");
    c->add_option("--movie", o->movie, "Also encode an H.264 movie (yuv420p) through ffmpeg, e.g. out.mp4");
    c->add_option("--movie-fps", o->movieRate, "Playback frames per second of the movie")->check(positiveNumber)->capture_default_str();
    c->add_flag("--no-png", o->noPng, "Write the movie only, no PNG frames");
    c->add_flag("--movie-compact", o->movieCompact,
                "x264 veryfast with B-frames and lookahead: a 2.5 times smaller movie for 2.7 times the encoding CPU "
                "(default: ultrafast zerolatency, each frame encoded as it arrives)");
    c->add_option("--ffmpeg", o->ffmpeg, "The ffmpeg executable (default: ffmpeg on PATH)");
    c->add_option("--from", o->from, "Start from a saved state (a bed from furrow prepare, or a checkpoint with its plow)")
        ->check(CLI::ExistingFile);
    c->add_option("-j,--threads", o->threads, "Simulation worker threads (default: the scene's)")->check(CLI::Range(1, 256));
    c->add_flag("-q,--quiet", o->quiet, "No progress line");
    c->add_flag("--allow-unstable", o->allowUnstable, "Run a time step past the stability limit");
    return o;
}

bool renderCommandSelected(const RenderCommandOptions& options) { return options.command && options.command->parsed(); }

namespace {

/// "A,B" or "A,B,C" as numbers; false if malformed.
bool parseNumbers(const std::string& text, std::vector<double>& out, size_t count) {
    out.clear();
    const char* p = text.c_str();
    for (size_t k = 0; k < count; ++k) {
        char* end = nullptr;
        const double v = std::strtod(p, &end);
        if (end == p || !std::isfinite(v)) return false;
        out.push_back(v);
        p = end;
        if (k + 1 < count) {
            if (*p != ',') return false;
            ++p;
        }
    }
    return *p == '\0';
}

void parseSize(const std::string& text, int& width, int& height) {
    static const std::regex pattern(R"(^([0-9]{1,5})[xX]([0-9]{1,5})$)");
    std::smatch m;
    if (!std::regex_match(text, m, pattern))
        throw badInput("render: --size '" + text + "' is not WIDTHxHEIGHT (e.g. 1280x720)");
    width = std::stoi(m[1]);
    height = std::stoi(m[2]);
    if (width < 16 || height < 16 || width > 8192 || height > 8192)
        throw badInput("render: --size " + text + ": each side must be between 16 and 8192 pixels");
}

/// Creates the folder and proves it writable with a probe file.
void prepareFolder(const fs::path& folder) {
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (!fs::is_directory(folder, ec))
        throw CommandError(exitcode::ioFailure, "render: cannot create output folder " + folder.string() +
                                                    (ec ? ": " + ec.message() : ": a file of that name exists"));
    const fs::path probe = folder / ".furrow-write-probe";
    {
        std::ofstream out(probe);
        if (!out || !(out << "x") || !out.flush())
            throw CommandError(exitcode::ioFailure, "render: output folder " + folder.string() + " is not writable");
    }
    fs::remove(probe, ec);
}

/// The render's progress line: frames, sim time, steps/s, drawing time.
struct RenderProgress {
    ProgressLine line;
    void update(int frame, long long frames, double time, long long step, double stepsPerSecond, const headless::FrameTimes& t,
                bool force = false) {
        if (!line.due(force)) return;
        char text[200];
        std::snprintf(text, sizeof text, "frame %d / %lld  t = %.2f  step %lld  %.3g steps/s  drawing %.1f ms/frame", frame, frames,
                      time, step, stepsPerSecond, t.frames ? 1e3 * t.drawing / t.frames : 0.0);
        line.show(text);
    }
};

}  // namespace

int runRenderCommand(const RenderCommandOptions& o, const volatile std::sig_atomic_t* stop) {
    // Everything that can be refused is checked before the (possibly long) simulation starts.
    int width = 0, height = 0;
    parseSize(o.size, width, height);
    if (!o.surfaceRun.empty()) {
        // The washboard's space-time picture from a finished (or running) run folder: no simulation, no GL.
        const fs::path csv = fs::path(o.surfaceRun) / "surface.csv";
        if (!fs::exists(csv))
            throw badInput("render: --surface " + o.surfaceRun + " has no surface.csv (a run with a moving plow writes one)");
        try {
            const SurfaceRecord record = readSurfaceCsv(csv);
            fs::create_directories(o.outDir);
            const fs::path picture = fs::path(o.outDir) / "surface.png";
            writeSurfacePicture(record, picture.string(), width, height);
            if (!o.quiet) std::printf("%s: %zu laps, %d columns\n", picture.c_str(), record.laps.size(), record.columns);
            // The ripple analysis again, with this build's code and the run's own scene (its speed, smoothing):
            // summary.json's "ripples" as of now, for a run analysed by an older build.
            const fs::path sceneFile = fs::path(o.surfaceRun) / "scene.toml";
            if (fs::exists(sceneFile)) {
                const Scene scene = loadSceneFile(sceneFile.string());
                const double speed = scene.params.plow.speed;
                if (speed != 0) {
                    const fs::path json = fs::path(o.outDir) / "ripples.json";
                    std::ofstream(json) << ripplesJson(analyzeSurface(record, scene.params.domain.length / std::fabs(speed),
                                                                      scene.run.rippleSmoothing, speed < 0 ? -1.0 : 1.0))
                                        << "\n";
                    if (!o.quiet) std::printf("%s: the ripples of summary.json, analysed again\n", json.c_str());
                }
            }
        } catch (const std::exception& error) {
            throw CommandError(exitcode::ioFailure, std::string("render --surface: ") + error.what());
        }
        return 0;
    }
    if (o.scenePath.empty()) throw badInput("render: give a scene file to simulate (or --surface RUN_DIR for a run's surface picture)");
    const double aspect = static_cast<double>(width) / height;
    render::SnapshotSettings look;
    if (!render::parseGrainColoring(o.colorBy, look.coloring))
        throw badInput("render: --color-by '" + o.colorBy + "': use one of " + render::grainColoringNames());
    std::vector<std::pair<const FieldInfo*, std::string>> fieldList;  // the fields after the first, with their names
    {
        std::stringstream names(o.field);
        std::string name;
        bool first = true;
        while (std::getline(names, name, ',')) {
            const FieldInfo* kind = nullptr;
            if (!render::parseField(name, kind)) throw badInput("render: --field '" + name + "': use one of " + fieldOptionNames());
            if (first) look.field = kind;
            else fieldList.emplace_back(kind, name);
            first = false;
        }
    }
    if (o.log && o.linear) throw badInput("render: give --log or --linear, not both");
    if (o.log || o.linear) look.fieldLog = o.log;
    look.streamlines = o.streamlines;
    look.streamlineSeeds = o.seeds;
    if (!o.colormap.empty()) {
        render::ColorMap map;
        if (!render::parseColorMap(o.colormap, map)) throw badInput("render: --colormap '" + o.colormap + "': use viridis, magma, inferno, plasma or coolwarm");
        if (look.field) look.fieldMap = map;
        else look.grainMap = map;
    }
    std::vector<double> numbers;
    if (!o.fieldRange.empty()) {
        if (!parseNumbers(o.fieldRange, numbers, 2) || !(numbers[1] > numbers[0])) throw badInput("render: --range '" + o.fieldRange + "': give LOW,HIGH with LOW < HIGH");
        look.fieldLow = numbers[0];
        look.fieldHigh = numbers[1];
    }
    if (!o.grainRange.empty()) {
        if (!parseNumbers(o.grainRange, numbers, 2) || !(numbers[1] > numbers[0])) throw badInput("render: --grain-range '" + o.grainRange + "': give LOW,HIGH with LOW < HIGH");
        look.grainLow = numbers[0];
        look.grainHigh = numbers[1];
    }
    std::optional<render::Camera> fixedCamera;
    if (!o.camera.empty()) {
        if (!parseNumbers(o.camera, numbers, 3) || !(numbers[2] > 0)) throw badInput("render: --camera '" + o.camera + "': give X,Y,WIDTH with WIDTH > 0");
        fixedCamera = render::Camera{numbers[0], numbers[1], numbers[2]};
    }
    double panX = 0, panY = 0;
    if (!o.pan.empty()) {
        if (!parseNumbers(o.pan, numbers, 2)) throw badInput("render: --pan '" + o.pan + "': give DX,DY");
        panX = numbers[0];
        panY = numbers[1];
    }
    if (o.noPng && o.movie.empty()) throw badInput("render: --no-png without --movie would write nothing");
    if (o.every > 0 && o.fps > 0) throw badInput("render: give --every or --fps, not both");
    if (o.frames > 0 && o.duration > 0) throw badInput("render: give --frames or --duration, not both");

    headless::FrameWorkerSettings output;
    output.width = width;
    output.height = height;
    output.movieFramesPerSecond = o.movieRate;
    if (o.movieCompact) output.movieEncoding = headless::MovieEncoding::compact();
    if (!o.movie.empty()) {
        output.ffmpeg = headless::findFfmpeg(o.ffmpeg);
        if (output.ffmpeg.empty())
            throw badInput(std::string("render: ") +
                           (o.ffmpeg.empty() ? "--movie needs ffmpeg, which is not on PATH (apt-get install ffmpeg, or give --ffmpeg PATH)"
                                             : "--ffmpeg " + o.ffmpeg + " is not an executable file"));
        if (width % 2 || height % 2) throw badInput("render: --movie needs an even width and height (H.264 yuv420p), not " + o.size);
    }

    Scene scene;
    try {
        scene = loadSceneFile(o.scenePath, o.overrides);
    } catch (const SceneFileError& error) {
        throw CommandError(exitcode::badInput, error.what());
    }
    if (o.threads > 0) scene.params.numerics.threads = o.threads;
    Model model;
    try {
        model = checkScene(scene, o.allowUnstable);
    } catch (const SceneFileError& error) {
        throw CommandError(exitcode::badInput, error.what());
    }
    const double dt = model.timeStep;

    const fs::path out(o.outDir);
    prepareFolder(out);
    if (!o.movie.empty()) {
        fs::path parent = fs::path(o.movie).parent_path();
        prepareFolder(parent.empty() ? fs::path(".") : parent);
        output.ffmpegLog = (out / "ffmpeg.log").string();
        output.moviePath = o.movie;
    }
    if (!o.noPng) output.pngFolder = out.string();

    // The drawing thread and its context come up before the simulation, so that a missing OSMesa fails fast.
    std::unique_ptr<headless::FrameWorker> worker;
    try {
        worker = std::make_unique<headless::FrameWorker>(output);
    } catch (const render::RenderError& error) {
        throw CommandError(exitcode::ioFailure, std::string("render: ") + error.what());
    } catch (const headless::OutputError& error) {
        throw CommandError(exitcode::ioFailure, std::string("render: ") + error.what());
    }

    // The bed: a saved state, the scene's bed file, or a fresh preparation; then the plow.
    World world(scene.params);
    try {
        std::string statePath = o.from.empty() ? scene.run.bedFile : o.from;
        if (!statePath.empty()) {
            State saved;
            try {
                saved = loadState(statePath);
            } catch (const StateFileError& error) {
                throw CommandError(exitcode::ioFailure, std::string("render: ") + error.what());
            }
            if (scene.params.grains.explicitGrains.empty() && saved.grainCount != scene.params.grains.count)
                throw badInput("render: " + statePath + " has " + std::to_string(saved.grainCount) + " grains, the scene's grains.count is " +
                               std::to_string(scene.params.grains.count));
            try {
                world.restoreState(saved);
            } catch (const StateError& error) {
                throw CommandError(exitcode::ioFailure, "render: " + statePath + ": " + error.what());
            }
            if (saved.plowDiskCount == 0) world.placePlow();
        } else {
            if (!o.quiet) std::fprintf(stderr, "furrow: preparing the bed (%d grains)...\n", scene.params.grains.count);
            world.prepareBed([&](double, const std::string&) {
                if (stop && *stop) throw CommandError(exitcode::interrupted, "render: interrupted while preparing the bed (nothing written)");
            });
            world.placePlow();
        }
    } catch (const ParameterError& error) {
        throw CommandError(exitcode::badInput, sceneErrorText(scene, error));
    } catch (const BlowUpError& error) {
        throw CommandError(exitcode::blowUp, std::string("render: while preparing the bed: ") + error.what());
    }

    // While the recording works on a frame, the simulation steps on one thread and leaves it a core
    // (FrameWorker::coreSharingFlag); the worker outlives the world.
    world.setCoreSharingFlag(worker->coreSharingFlag());

    // Frame times.
    const long long every = o.every > 0 ? o.every : std::max(1LL, std::llround(1.0 / ((o.fps > 0 ? o.fps : 10.0) * dt)));
    const double renderTime = o.duration > 0 ? o.duration : scene.run.totalTime;
    const long long frames = o.frames > 0 ? o.frames : static_cast<long long>(std::floor(renderTime / (every * dt))) + 1;
    const long long cgEvery = o.cgEvery > 0 ? o.cgEvery : std::clamp(every / 4, 1LL, 200LL);

    const State& state = world.state();
    auto cameraNow = [&] {
        if (fixedCamera) return *fixedCamera;
        render::Camera c = render::defaultCamera(world, aspect);
        c.width /= o.zoom;
        c.centerX += panX;
        c.centerY += panY;
        return c;
    };

    // Coarse-graining for the heatmap and the streamlines: a plow-frame grid over the view, averaged
    // from the moment the plow reaches its depth (the lowering transient is dropped then).
    const bool needFields = look.field || !fieldList.empty() || look.streamlines;
    std::unique_ptr<CoarseGrainer> grainer;
    if (needFields) {
        if (!state.plowDiskCount) throw badInput("render: --field and --streamlines need a scene with a plow (they are plow-frame averages)");
        try {
            grainer = std::make_unique<CoarseGrainer>(render::fieldGridFor(world, cameraNow(), aspect, o.cgCell, o.cgWidth));
        } catch (const std::invalid_argument& error) {
            throw badInput(std::string("render: coarse-graining grid: ") + error.what());
        }
        bool contacts = look.field && look.field->needsContacts;
        for (const auto& f : fieldList) contacts = contacts || (f.first && f.first->needsContacts);
        if (contacts) world.setContactRecording(true);  // the contacts' powers
    }
    bool holding = world.observables().plowAtDepth;
    auto sampleFields = [&] {
        if (!grainer) return;
        if (!holding && world.observables().plowAtDepth) {
            holding = true;
            grainer->reset();
        }
        grainer->sample(world);
    };

    auto stepTo = [&](std::int64_t target) {
        while (state.step < target) {
            if (stop && *stop) return false;
            std::int64_t next = std::min<std::int64_t>(target, state.step + 1000);
            if (grainer) next = std::min<std::int64_t>(next, (state.step / cgEvery + 1) * cgEvery);
            world.step(next - state.step);
            if (grainer && state.step % cgEvery == 0) sampleFields();
        }
        return true;
    };

    std::FILE* csv = std::fopen((out / "frames.csv").c_str(), "w");
    if (!csv) throw CommandError(exitcode::ioFailure, "render: cannot write " + (out / "frames.csv").string());
    std::fprintf(csv, "frame,step,time,plow_tip_x,plow_tip_y,camera_x,camera_y,camera_width,image_width,image_height\n");

    look.caption = scene.params.name;
    RenderProgress progress{ProgressLine(!o.quiet)};
    int written = 0;
    const auto wallStart = std::chrono::steady_clock::now();
    const std::int64_t firstStep = state.step;
    auto finishOutputs = [&] {
        std::fclose(csv);
        csv = nullptr;
        worker->finish();
    };
    try {
        bool interrupted = !stepTo(state.step + std::llround(o.start / dt));
        for (long long frame = 0; frame < frames && !interrupted; ++frame) {
            if (frame > 0 && !stepTo(state.step + every)) {
                interrupted = true;
                break;
            }
            if (grainer && grainer->sampleCount() == 0) sampleFields();  // the first frame has one sample
            const render::Camera camera = cameraNow();
            const CoarseGrainFields fields = grainer ? grainer->fields() : CoarseGrainFields{};
            char name[48];
            std::snprintf(name, sizeof name, "frame_%06lld", frame);
            worker->submit(render::makeSnapshot(world, look, camera, grainer ? &fields : nullptr), std::string(name) + ".png");
            for (const auto& [kind, kindName] : fieldList) {
                render::SnapshotSettings other = look;
                other.field = kind;
                other.fieldMap.reset();
                other.fieldLow.reset();
                other.fieldHigh.reset();
                worker->submit(render::makeSnapshot(world, other, camera, &fields), std::string(name) + "_" + kindName + ".png", false);
            }
            std::fprintf(csv, "%lld,%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%d\n", frame, static_cast<long long>(state.step), state.time,
                         state.plow.tipX, state.plow.tipY, camera.centerX, camera.centerY, camera.width, width, height);
            std::fflush(csv);
            ++written;
            const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
            progress.update(written, frames, state.time, static_cast<long long>(state.step),
                            wall > 0 ? static_cast<double>(state.step - firstStep) / wall : 0.0, worker->times());
        }
        if (interrupted || (stop && *stop)) {
            finishOutputs();
            progress.line.finish();
            throw CommandError(exitcode::interrupted, "render: interrupted at step " + std::to_string(state.step) + "; " +
                                                          std::to_string(written) + " frames written" +
                                                          (o.movie.empty() ? "" : ", movie " + o.movie + " finished"));
        }
        finishOutputs();
    } catch (const BlowUpError& error) {
        if (csv) std::fclose(csv);
        try {
            worker->finish();
        } catch (...) {
        }
        throw CommandError(exitcode::blowUp, std::string("render: ") + error.what());
    } catch (const headless::OutputError& error) {
        if (csv) std::fclose(csv);
        throw CommandError(exitcode::ioFailure, std::string("render: ") + error.what());
    } catch (const render::RenderError& error) {
        if (csv) std::fclose(csv);
        throw CommandError(exitcode::ioFailure, std::string("render: ") + error.what());
    }
    const auto t = worker->times();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
    progress.line.finish();
    std::printf("furrow: %d frames (%dx%d) in %s%s%s; drawing %.1f ms/frame (%.0f frames/s), %.1f s wall (%s)\n", written, width,
                height, out.c_str(), o.movie.empty() ? "" : ", movie ", o.movie.c_str(), t.frames ? 1e3 * t.drawing / t.frames : 0.0,
                t.drawing > 0 ? t.frames / t.drawing : 0.0, wall, worker->glDescription().c_str());
    return exitcode::success;
}

}  // namespace furrow
