// furrow — the interactive app's simulation thread (MuJoCo `simulate` style): the worker owns the
// World; the UI sends commands, applied at step boundaries, and reads the latest published frame.
//
//   furrow::app::SimWorker worker({scene});            // prepares the bed on its thread, places the plow
//   worker.send(furrow::app::command::SetPaused{true});
//   if (worker.fetch()) draw(worker.frame().snapshot);  // never blocks the worker, never waits for it
//
// Handoff: a lock-free triple buffer (TripleBuffer): the worker fills a back slot and swaps it with the
// middle one; the UI swaps the middle one into its front slot when a new frame is there. Neither side
// ever waits for the other. Commands: a small mutex-guarded queue (CommandQueue), drained by the worker
// between steps, so a command never lands inside a step.
//
// Recording: command::StartRecording hands frames (snapshots, as the view asks) to a FrameRecorder on the
// worker thread at fixed intervals of simulated time; a slow recorder slows the simulation, not the UI.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "furrow/params.h"
#include "furrow/state.h"
#include "demo.h"
#include "furrow/world.h"
#include "snapshot.h"

namespace furrow::app {

/// Three slots handed between one writer and one reader without locks. The writer owns the back slot,
/// the reader the front slot; the middle slot changes hands through one atomic exchange, tagged with a
/// "fresh" bit, so the reader always gets the latest complete value and never a half-written one.
template <class T>
class TripleBuffer {
public:
    /// The slot the writer fills (writer thread only).
    T& back() { return slots_[backIndex_]; }
    /// Hands the back slot over as the newest value (writer thread only).
    void publish() {
        const unsigned old = middle_.exchange(backIndex_ | kFresh, std::memory_order_acq_rel);
        backIndex_ = old & kIndexMask;
    }
    /// Takes the newest value if one was published since the last call (reader thread only).
    bool update() {
        if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
        const unsigned old = middle_.exchange(frontIndex_, std::memory_order_acq_rel);
        frontIndex_ = old & kIndexMask;
        return true;
    }
    /// The reader's current value (reader thread only).
    T& front() { return slots_[frontIndex_]; }
    const T& front() const { return slots_[frontIndex_]; }

private:
    static constexpr unsigned kFresh = 4, kIndexMask = 3;
    T slots_[3]{};
    unsigned backIndex_ = 0, frontIndex_ = 1;
    std::atomic<unsigned> middle_{2};
};

/// Plow controls, applied live (speeds in sqrt(g d), lengths in d, angles in degrees).
struct PlowControls {
    double speed = 4.0;          ///< horizontal speed v (unit: sqrt(g d))
    double angleOfAttack = 45.0; ///< alpha, reached gradually (unit: degrees)
    double tipDepth = 3.0;       ///< target tip height below the bed surface, reached at the lowering speed (unit: d)
    double loweringSpeed = 0.25; ///< vertical speed towards a new tip height, live (unit: sqrt(g d))
    // The mode's parameters (plow.mode, fixed by the scene), live.
    double amplitude = 0.5;      ///< oscillating: A (unit: d)
    double frequency = 0.05;     ///< oscillating: f (unit: sqrt(g / d))
    double bladeMass = 20.0;     ///< free: M_p (unit: m̄)
    double springStiffness = 0;  ///< free: k_p (unit: m̄ g / d)
    double springDamping = 0;    ///< free: c_p (unit: m̄ sqrt(g / d))
};

/// What the worker draws into the published snapshot (the UI pans and zooms the camera itself).
struct ViewRequest {
    render::GrainColoring coloring = render::GrainColoring::speedLab;
    const FieldInfo* field = nullptr;  ///< the heatmap (a row of furrow::fieldTable()); nullptr: none
    std::optional<bool> fieldLog;              ///< log colour scale; default: the field's
    std::optional<render::ColorMap> fieldMap;  ///< default: the field's
    std::optional<double> fieldLow, fieldHigh; ///< a fixed colour range; default: from each frame's values
    bool streamlines = false;
    int streamlineSeeds = 8;     ///< streamlines drawn (furrow render's default is 16; the app's view is smaller)
    double aspect = 16.0 / 9.0;  ///< width / height of the scene view
};

/// Where recorded frames go. The app hands in one that draws with the headless renderer (FrameWorker);
/// tests hand in a fake. Called on the worker thread only.
class FrameRecorder {
public:
    virtual ~FrameRecorder() = default;
    /// One frame (index 0, 1, ...). May block while the recorder is busy: the simulation waits for it, the UI
    /// does not. Throws std::exception on failure (message shown to the user).
    virtual void submit(render::RenderSnapshot snapshot, int index) = 0;
    /// Writes what is pending and closes the files (the movie); throws on failure.
    virtual void finish() = 0;
    /// Where the frames go, for messages ("frames/ and movie.mp4").
    virtual std::string destination() const = 0;
};

/// A recording: frame 0 at once, then one frame per 1 / framesPerTime of simulated time, on the step nearest
/// each frame's time. Frames follow the simulated time: none while paused (Step commands record as they go).
struct RecordRequest {
    std::shared_ptr<FrameRecorder> recorder;
    double framesPerTime = 10;      ///< frames per unit of simulated time sqrt(d/g)
    double aspect = 16.0 / 9.0;     ///< the recording's width / height
    /// Camera: the default (plow-following) one, its width times zoom, its centre moved by pan (unit: d).
    double zoom = 1, panX = 0, panY = 0;
};

/// The blade turns to a new angle gradually, so the grains it sweeps are pushed aside by the contact law
/// instead of being overlapped at once: at most this fast (unit: degrees per sqrt(d / g)).
inline constexpr double kMaxBladeTurnRate = 20.0;

/// The fastest a point of the blade may move into resting grains through a live turn or depth change
/// (unit: sqrt(g d)): half the speed at which the heaviest grain, hit by a blade disk, would reach the
/// overlap guard in an undamped impact, delta_max = v sqrt(m / k_n) with the law's own k_n
/// (contact_law.h; damping only lowers delta_max).
double safeBladeSpeed(const Model& model);

/// How fast the worker turns the blade: kMaxBladeTurnRate, or slower so that its far end moves at most
/// at safeBladeSpeed (unit: degrees per sqrt(d / g)). A depth change's lowering speed is held to
/// safeBladeSpeed too.
double bladeTurnRate(const Model& model);

namespace command {
struct SetPlow { PlowControls plow; };                ///< angle changes turn the blade gradually
struct SetMaterial { MaterialParams material; };      ///< live; the ledger restarts
struct SetTimeStepOverTau { double value = 0.01; };   ///< live
struct SetThreads { int threads = 1; };
struct SetPaused { bool paused = false; };
struct Step { std::int64_t steps = 1; };              ///< advance exactly this many steps, then pause
struct SetSpeedLimit { double simTimePerSecond = 0; };  ///< simulated time per wall second; 0: as fast as possible
struct SetView { ViewRequest view; };
struct Reset {};                                      ///< back to the prepared bed, plow placed anew; during a
                                                      ///< preparation, cancels it (a later Reset prepares anew)
struct NewScene { SceneParams scene; std::optional<State> bed; };  ///< a new scene (fresh bed unless given);
                                                                   ///< cancels a preparation under way
struct StartRecording { RecordRequest request; };     ///< finishes the current recording first
struct StopRecording {};                              ///< the recorder's finish(); also on Reset, NewScene and shutdown
}  // namespace command

using Command = std::variant<command::SetPlow, command::SetMaterial, command::SetTimeStepOverTau, command::SetThreads,
                             command::SetPaused, command::Step, command::SetSpeedLimit, command::SetView,
                             command::Reset, command::NewScene, command::StartRecording, command::StopRecording>;

/// Many producers, one consumer. push never waits for a step (the lock guards a vector swap only).
class CommandQueue {
public:
    void push(Command command);
    /// Moves every queued command into out (cleared first), oldest first.
    void drain(std::vector<Command>& out);
    /// Waits until a command is queued or the timeout passes; true if one is queued.
    bool waitFor(double seconds);
    void notify();

private:
    std::mutex mutex_;
    std::condition_variable changed_;
    std::vector<Command> pending_;
    bool woken_ = false;
};

/// Samples of the time series for the live plots, decimated by 2 whenever full (bounded memory). The
/// value columns are timeseries.csv's, picked by name (columnNames()) and computed by the file's own
/// column functions, so a plot shows what the file has.
struct SampleHistory {
    static constexpr std::size_t kCapacity = 8192;
    std::vector<double> time;        ///< "time" (unit: sqrt(d / g))
    std::vector<double> lift, drag;  ///< "lift_force", "drag_force": F_L, F_D (unit: m̄ g)
    std::vector<double> plowedMass;  ///< "plowed_mass_area": the area method (unit: m̄)
    std::vector<double> energyResidual;  ///< "energy_residual" (unit: m̄ g d)
    std::vector<double> bladeHeight;     ///< "plow_tip_y": the blade's tip height (unit: d)
    std::vector<std::uint8_t> atDepth;   ///< Observables::plowAtDepth (steady-state candidates)
    std::vector<std::int32_t> setting;   ///< index into `settings` of the controls each sample ran with
    /// The plow and material settings visited, in order: a new one at every live change that can
    /// change the steady state (plow speed, angle, depth, material, dt/tau).
    std::vector<std::string> settings;
    std::vector<double> settingAngle;    ///< each setting's angle of attack (unit: degrees; NaN if not known)
    std::vector<double> settingLapTime;  ///< each setting's L / |v| (unit: sqrt(d / g); 0 if not known)
    std::int64_t stride = 1;         ///< samples taken every stride-th sample interval
    std::int64_t taken = 0;          ///< samples offered since the last clear

    void add(const Observables& o);
    /// The timeseries.csv columns kept, in the order above.
    static std::vector<std::string> columnNames();
    /// Starts a new setting (later samples carry its index), described by `label`.
    void beginSetting(std::string label, double angle, double lapTime);
    void clear();
    std::size_t size() const { return time.size(); }
};

/// What the worker is doing.
enum class SimPhase { preparing, running, paused, failed };

struct SimStatus {
    SimPhase phase = SimPhase::preparing;
    double progress = 0;            ///< of bed preparation, in [0, 1]; never goes back within one preparation
    double preparationSecondsLeft = -1;  ///< estimated wall time left of the preparation (-1: not known yet)
    std::string message;            ///< last error or notice ("" if none)
    double stepsPerSecond = 0;      ///< measured over the last half second of stepping
    double particleStepsPerSecond = 0;
    double stepSeconds = 0;         ///< wall time spent inside World::step since the start
    std::int64_t stepsTaken = 0;    ///< steps since the start (all worlds)
    int grainCount = 0;
    double timeStep = 0, tau = 0;   ///< (unit: sqrt(d / g))
    StabilityLimits stability;      ///< the model's time-step limits (Model::stability)
    std::optional<SimdPath> simdPath;  ///< the pair kernel's instruction set the World runs (World::simdPath; none before one publishes)
    double energyScale = 0;         ///< injected work + |initial energy| for a relative residual (unit: m̄ g d)
    bool plowAtDepth = false;
    std::int64_t fieldSamples = 0;  ///< samples averaged in the heatmap and streamlines shown (0: none)
    SceneParams scene;              ///< the scene as the world runs it now (live changes included)
    PlowControls plow;              ///< the targets last requested
    double speedLimit = 0;          ///< simulated time per wall second asked for (0: as fast as possible)
    double bladeTurnRate = 0;       ///< how fast the blade turns to a new angle (unit: degrees per sqrt(d / g))
    double safeBladeSpeed = 0;      ///< fastest blade point speed of a turn or depth change (unit: sqrt(g d))
    bool slowMotion = false;        ///< a demo's slow motion holds the speed below speedLimit now (a collision's contact)
    int threads = 1;
    bool recording = false;         ///< a recording is running
    int recordedFrames = 0;         ///< frames submitted by the current (or the last) recording
    std::string recordMessage;      ///< "recording to X: N frames", "recorded N frames to X", or why it stopped
};

/// One published frame.
struct SimFrame {
    std::uint64_t sequence = 0;     ///< increases by one per publish
    render::RenderSnapshot snapshot;
    Observables observables;
    SampleHistory history;
    DemoReadout demo;               ///< a scene without a plow: its own readouts (kind none for a plow scene)
    SimStatus status;
};

struct SimWorkerSettings {
    SceneParams scene;
    std::optional<State> bed;       ///< a prepared bed (bed file); empty: prepare one
    std::int64_t sampleInterval = 20;   ///< steps between history samples (and between command checks)
    double publishRate = 60;        ///< frames per wall second at most
    bool startPaused = false;
    /// A teaching demo (a scene without a plow, DemoKind) opens paused at its slow-motion speed
    /// (demoSpeedLimit), the first scene and every one loaded later; false: demos start running.
    bool demosOpenPaused = true;
    int threads = 0;                ///< 0: the scene's numerics.threads
    ViewRequest view;
};

class SimWorker {
public:
    /// Starts the thread; preparation runs there (watch status().phase).
    explicit SimWorker(SimWorkerSettings settings);
    ~SimWorker();
    SimWorker(const SimWorker&) = delete;
    SimWorker& operator=(const SimWorker&) = delete;

    /// Queues a command (any thread).
    void send(Command command);
    /// Takes the newest frame if there is one (the UI thread only); true if frame() changed.
    bool fetch() { return frames_.update(); }
    /// The frame taken by the last fetch (the UI thread only).
    const SimFrame& frame() const { return frames_.front(); }
    /// Stops and joins the thread (also done by the destructor).
    void stop();
    /// The UI says it is drawing (any thread): meanwhile the simulation runs each stage on its own
    /// thread alone (World::setCoreSharingFlag), leaving the other cores to the drawing. For a window
    /// drawn on the CPU (software GL); results are unchanged.
    void setUiDrawing(bool drawing) { shareCores(uiDrawing_, drawing); }
    /// The same for the Record panel's recording while it works on a frame (any thread: the recorder's
    /// threads call it, headless::FrameWorkerSettings::coreSharingChanged): it draws and encodes on the CPU.
    void setRecordingWorking(bool working) { shareCores(recordingWorking_, working); }

private:
    /// The worker thread's side: the World, the sample history, the status and the recording; lives in
    /// run(), on the worker thread, and is touched by nothing else.
    struct Simulation;
    void run();

    SimWorkerSettings settings_;
    CommandQueue commands_;
    TripleBuffer<SimFrame> frames_;
    std::atomic<bool> quit_{false};
    /// The worlds' core-sharing flag: up while the UI draws or the recording works (either may say so
    /// from its own thread, hence the lock around the two and their union).
    std::atomic<bool> coreSharing_{false};
    std::mutex sharingMutex_;
    bool uiDrawing_ = false, recordingWorking_ = false;  ///< guarded by sharingMutex_
    void shareCores(bool& who, bool value) {
        std::lock_guard<std::mutex> lock(sharingMutex_);
        who = value;
        coreSharing_.store(uiDrawing_ || recordingWorking_, std::memory_order_relaxed);
    }
    /// Set by send() for a NewScene or Reset: a bed preparation under way stops at its next progress
    /// report (it would otherwise hold the commands back until it ends). Cleared before each drain.
    std::atomic<bool> cancelPreparation_{false};
    std::thread thread_;
};

}  // namespace furrow::app
