// furrow — `furrow render SCENE.toml -o OUTDIR`: simulate a scene and draw frames (PNG) and a movie
// (H.264 through ffmpeg) without a display, on OSMesa.
//
//   furrow render assets/scenes/default.toml -o frames --every 450 --size 1280x720 --color-by speed-plow
//   furrow render assets/scenes/default.toml -o frames --field pressure --streamlines --movie plow.mp4
//
// The simulation runs on the calling thread; a worker thread owns the GL context and draws, reads
// back and encodes each frame while the simulation continues (one frame in flight).
#pragma once

#include <csignal>
#include <memory>

namespace CLI {
class App;
}

namespace furrow {

struct RenderCommandOptions;

/// Adds the render subcommand to the command line; the returned options are filled by parsing.
std::shared_ptr<RenderCommandOptions> addRenderCommand(CLI::App& app);
/// Whether the render subcommand was given.
bool renderCommandSelected(const RenderCommandOptions& options);
/// Runs it; returns the exit code, throws CommandError (io/run.h) with the code and reason.
int runRenderCommand(const RenderCommandOptions& options, const volatile std::sig_atomic_t* stopRequested);

}  // namespace furrow
