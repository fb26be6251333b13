// furrow — the interactive app: an SDL2 window with an OpenGL 3.3 core context, Dear ImGui panels,
// the renderer's picture of the latest frame from the simulation worker (app/sim_worker.h), live plots
// and a status bar. The UI thread only draws and sends commands; it never waits for a step.
#pragma once

#include <csignal>
#include <optional>
#include <stdexcept>
#include <string>

#include "furrow/state.h"
#include "scene_file.h"
#include "sim_worker.h"

namespace furrow::gui {

/// No display to open a window on (SDL could not start its video subsystem or make a GL 3.3 context).
class NoDisplayError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct GuiOptions {
    Scene scene;
    std::optional<State> bed;       ///< a prepared bed (the scene's [bed] file); empty: prepare one
    std::string sceneSource;        ///< shown in the title ("default.toml (built in)" or the path)
    int width = 1600, height = 900; ///< window size (pixels)
    int frames = 0;                 ///< > 0: exit after this many frames once the plow is placed
    /// > 0: exit at the first frame that shows at least this simulated time (unit: sqrt(d/g)); with
    /// frames, at whichever comes first. Tests wait for a state this way, not for a number of frames,
    /// since what a window shows after N frames depends on how fast the machine is.
    double untilTime = 0;
    std::string screenshot;         ///< PNG of the whole window written at the last frame (frames or untilTime)
    std::string savePlotsFolder;    ///< the plots shown at the last frame saved here as "Save plots" does (PNG + CSV)
    int threads = 0;                ///< simulation threads (0: the scene's)
    std::string recordFolder;       ///< record PNG frames and a movie here from the start (the Record panel's)
    app::ViewRequest view;          ///< colours, heatmap and streamlines at the start (the View panel)
    bool startPaused = false;       ///< open with the simulation paused (the plow placed, waiting for Run)
    bool showHelp = false;          ///< open with the help overlay shown (F1 or ? toggles it)
    double maxFramesPerSecond = 0;  ///< the UI sleeps to stay below this (0: 40 on software GL, else 60)
    const volatile std::sig_atomic_t* stopRequested = nullptr;  ///< set by a signal handler: close the window
};

/// Whether a window can be opened; if not, why (SDL's message).
bool displayAvailable(std::string& why);

/// Runs the window until it is closed (or options.frames / untilTime are reached). Returns an exit code:
/// 0, 2 if the simulation blew up before untilTime, 3 if a file could not be written.
/// Throws NoDisplayError without a display.
int runGui(const GuiOptions& options);

}  // namespace furrow::gui
