// furrow — the app's simulation thread: commands at step boundaries, frames through a triple buffer.
#include "sim_worker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <utility>

#include "command.h"  // PreparationProgress
#include "furrow/contact_law.h"
#include "scene_keys.h"  // sceneMessage
#include "furrow/coarse_grain.h"
#include "outputs.h"  // timeseriesColumns: the history keeps some of timeseries.csv's columns, by name

namespace furrow::app {

// ---- the blade's live motion ---------------------------------------------------------------------

double safeBladeSpeed(const Model& model) {
    const auto& s = model.scene;
    const double a = 0.5 * s.plow.diskDiameter, r = model.maxGrainRadius;
    const double kn = normalStiffness(s.material.stiffness, r * a / (r + a));
    const double m = diskMass(model.density, r);
    // The guard measures a blade contact's overlap against min(r, 4 a) (engine/src/contacts.cpp, invReference).
    const double allowedOverlap = s.numerics.maxOverlapFraction * std::min(r, 4 * a);
    return 0.5 * allowedOverlap * std::sqrt(kn / m);
}

double bladeTurnRate(const Model& model) {
    const double length = std::max(1e-9, model.scene.plow.bladeLength);
    return std::min(kMaxBladeTurnRate, safeBladeSpeed(model) / length * 180.0 / std::numbers::pi);
}

// ---- CommandQueue -------------------------------------------------------------------------------

void CommandQueue::push(Command command) {
    {
        std::lock_guard lock(mutex_);
        pending_.push_back(std::move(command));
        woken_ = true;
    }
    changed_.notify_one();
}

void CommandQueue::drain(std::vector<Command>& out) {
    out.clear();
    std::lock_guard lock(mutex_);
    out.swap(pending_);
    woken_ = false;
}

bool CommandQueue::waitFor(double seconds) {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return woken_; });
    return !pending_.empty();
}

void CommandQueue::notify() {
    {
        std::lock_guard lock(mutex_);
        woken_ = true;
    }
    changed_.notify_one();
}

// ---- SampleHistory ------------------------------------------------------------------------------

namespace {

/// The timeseries.csv columns the live plots keep, by name, and the member each fills.
struct HistoryColumn {
    const char* name;
    std::vector<double> SampleHistory::*values;
};
constexpr HistoryColumn kHistoryColumns[] = {{"time", &SampleHistory::time},
                                             {"lift_force", &SampleHistory::lift},
                                             {"drag_force", &SampleHistory::drag},
                                             {"plowed_mass_area", &SampleHistory::plowedMass},
                                             {"energy_residual", &SampleHistory::energyResidual},
                                             {"plow_tip_y", &SampleHistory::bladeHeight}};

/// kHistoryColumns resolved against timeseriesColumns() once: the file's own column functions.
struct ResolvedColumn {
    double (*value)(const Observables&);
    std::vector<double> SampleHistory::*values;
};
const std::vector<ResolvedColumn>& historyColumns() {
    static const std::vector<ResolvedColumn> resolved = [] {
        std::vector<ResolvedColumn> out;
        for (const HistoryColumn& wanted : kHistoryColumns) {
            const auto& columns = timeseriesColumns();
            const auto found = std::find_if(columns.begin(), columns.end(),
                                            [&](const TimeseriesColumn& c) { return std::string(c.name) == wanted.name; });
            if (found == columns.end()) throw std::logic_error(std::string("timeseries.csv has no column ") + wanted.name);
            out.push_back({found->value, wanted.values});
        }
        return out;
    }();
    return resolved;
}

}  // namespace

std::vector<std::string> SampleHistory::columnNames() {
    std::vector<std::string> names;
    for (const HistoryColumn& c : kHistoryColumns) names.emplace_back(c.name);
    return names;
}

void SampleHistory::add(const Observables& o) {
    if (taken++ % stride != 0) return;
    for (const ResolvedColumn& c : historyColumns()) (this->*c.values).push_back(c.value(o));
    atDepth.push_back(o.plowAtDepth ? 1 : 0);
    if (settings.empty()) beginSetting("initial", std::nan(""), 0.0);
    setting.push_back(static_cast<std::int32_t>(settings.size() - 1));
    if (time.size() < kCapacity) return;
    // Full: keep every other sample and take half as many from now on.
    auto halve = [](auto& v) {
        for (std::size_t i = 0; 2 * i < v.size(); ++i) v[i] = v[2 * i];
        v.resize((v.size() + 1) / 2);
    };
    for (const HistoryColumn& c : kHistoryColumns) halve(this->*c.values);
    halve(atDepth), halve(setting);
    // The last kept sample is now the one stride offers before the newest: the next one to keep comes
    // stride offers after the newest, i.e. 2 stride after the last kept one.
    taken = stride + 1;
    stride *= 2;
}

void SampleHistory::beginSetting(std::string label, double angle, double lapTime) {
    // A setting no sample ran with is replaced (several slider moves in a row make one setting).
    if (!settings.empty() && (setting.empty() || setting.back() != static_cast<std::int32_t>(settings.size() - 1))) {
        settings.back() = std::move(label);
        settingAngle.back() = angle;
        settingLapTime.back() = lapTime;
        return;
    }
    settings.push_back(std::move(label));
    settingAngle.push_back(angle);
    settingLapTime.push_back(lapTime);
}

void SampleHistory::clear() {
    for (const HistoryColumn& c : kHistoryColumns) (this->*c.values).clear();
    atDepth.clear();
    setting.clear(), settings.clear(), settingAngle.clear(), settingLapTime.clear();
    stride = 1;
    taken = 0;
}

// ---- the worker's state (worker thread only) ----------------------------------------------------

namespace {
using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// Thrown from the preparation progress callback to abandon a preparation when the app closes.
struct Abandon {};
/// What the app's user can do after a blow-up (the engine's message says what happened and which dt is stable).
constexpr const char* kBlowUpAdvice =
    " What to do: press R (Reset) to go back to the prepared bed and run again; lower dt/tau (Numerics) if it is"
    " near the limit; change the plow in smaller steps (type a value and press Enter: the blade then turns at"
    " up to 20 deg per unit time, slower for a long blade, and moves at the lowering speed).";
/// Thrown from the preparation's progress callback when a NewScene or Reset is waiting.
struct PreparationCancelled {};

/// "N frames" ("1 frame").
std::string frameCount(int frames) { return std::to_string(frames) + (frames == 1 ? " frame" : " frames"); }


}  // namespace

struct SimWorker::Simulation {
    SimWorkerSettings settings;
    TripleBuffer<SimFrame>& frames;
    std::atomic<bool>& quit;
    std::atomic<bool>& cancelPreparation;  ///< SimWorker::cancelPreparation_
    bool preparationCancelled = false;     ///< the last preparation was cancelled (by a waiting command)

    SceneParams scene;                 ///< what the world runs (live changes included; Reset starts from it)
    std::unique_ptr<World> world;
    std::optional<State> preparedBed;  ///< the bed before the plow was placed (Reset)
    SampleHistory history;
    std::optional<DemoTracker> demo;   ///< a scene without a plow: its readouts, measured at every step
    double appliedSpeedLimit = 0;      ///< the limit the throttle keeps to now (a demo's slow motion lowers it)
    SimStatus status;
    ViewRequest view;
    std::uint64_t sequence = 0;

    bool paused = false;
    bool pausedByDemo = false;         ///< paused only because a demo opened so (a plow scene loaded next runs)
    std::int64_t pendingSteps = 0;     ///< Step command: steps still to take before pausing
    double speedLimit = 0;
    int threads = 1;
    PlowControls plowTarget;           ///< the blade turns towards plowTarget.angleOfAttack in advance()

    // Throughput and throttling.
    Clock::time_point rateStart = Clock::now();
    std::int64_t rateSteps = 0;
    Clock::time_point throttleStart = Clock::now();
    double throttleSimStart = 0;
    Clock::time_point lastPublish = Clock::now() - std::chrono::hours(1);
    bool dirty = true;

    // Fields for the heatmap and streamlines (plow frame), averaged over a few samples.
    std::optional<CoarseGrainer> grainer;
    std::optional<CoarseGrainFields> fields;
    static constexpr std::int64_t kFieldInterval = 250;  ///< steps between field samples
    static constexpr std::int64_t kFieldSamples = 12;     ///< samples per averaged field
    std::int64_t lastFieldStep = -1;                      ///< step of the last field sample (-1: none yet)

    // The recording (StartRecording): frame k at the step nearest startTime + k / framesPerTime, so the
    // frame rate holds over a long recording (no rounding carried from frame to frame).
    struct Recording {
        RecordRequest request;
        std::string destination;  ///< the recorder's, for messages
        double startTime = 0;     ///< simulated time of frame 0 (unit: sqrt(d / g))
    };
    std::optional<Recording> recording;

    const std::atomic<bool>& coreSharing;  ///< the worlds' core-sharing flag (SimWorker::setUiDrawing, setRecordingWorking)

    Simulation(SimWorkerSettings s, TripleBuffer<SimFrame>& f, std::atomic<bool>& q, std::atomic<bool>& cancel,
               const std::atomic<bool>& sharing)
        : settings(std::move(s)), frames(f), quit(q), cancelPreparation(cancel), coreSharing(sharing) {
        pausedByDemo = !settings.startPaused && settings.demosOpenPaused && demoKindOf(settings.scene) != DemoKind::none;
        paused = settings.startPaused || pausedByDemo;
        view = settings.view;
        threads = settings.threads > 0 ? settings.threads : settings.scene.numerics.threads;
    }
    /// Shutdown finishes the recording, so the movie is closed properly.
    ~Simulation() { stopRecording(); }
    Simulation(const Simulation&) = delete;
    Simulation& operator=(const Simulation&) = delete;

    // ---- building worlds ----

    void startScene(const SceneParams& newScene, const std::optional<State>& bed) {
        stopRecording();  // a recording shows one run: Reset and a new scene end it
        scene = newScene;
        world.reset();
        preparedBed.reset();
        history.clear();
        grainer.reset(), fields.reset();
        demo.reset();
        lastFieldStep = -1;
        pendingSteps = 0;  // a Step still under way does not carry over to the new world
        status.message.clear();
        status.phase = SimPhase::preparing;
        status.progress = 0;
        status.preparationSecondsLeft = -1;
        preparationCancelled = false;
        plowTarget = {scene.plow.speed,     scene.plow.angleOfAttack, scene.plow.tipDepth,        scene.plow.loweringSpeed,
                      scene.plow.amplitude, scene.plow.frequency,     scene.plow.bladeMass,       scene.plow.springStiffness,
                      scene.plow.springDamping};
        history.beginSetting(settingLabel(), plowTarget.angleOfAttack, settingLapTime());
        try {
            auto fresh = std::make_unique<World>(scene);
            fresh->setThreads(threads);
            fresh->setCoreSharingFlag(&coreSharing);
            if (bed) {
                fresh->restoreState(*bed);
            } else {
                World* preparing = fresh.get();
                const auto started = Clock::now();
                PreparationProgress shown;  // monotone, with a time left
                fresh->prepareBed([&](double done, const std::string& what) {
                    if (quit.load(std::memory_order_relaxed)) throw Abandon{};
                    if (cancelPreparation.load(std::memory_order_relaxed)) throw PreparationCancelled{};
                    status.progress = shown.update(done, secondsSince(started));
                    status.preparationSecondsLeft = shown.secondsLeft();
                    status.message = what;
                    publishIfDue(false, preparing);
                });
                status.message.clear();
            }
            preparedBed = fresh->captureState();
            fresh->placePlow();
            if (demoKindOf(scene) != DemoKind::none) demo.emplace(*fresh);
            world = std::move(fresh);
            status.phase = paused ? SimPhase::paused : SimPhase::running;
        } catch (const Abandon&) {
            throw;
        } catch (const BlowUpError& error) {
            status.phase = SimPhase::failed;
            status.message = std::string(error.what()) +
                             ". It happened while the bed was prepared: lower dt/tau (numerics.dt_over_tau) or raise "
                             "numerics.max_overlap_fraction in the scene file and load it again (R prepares it again as it is).";
        } catch (const PreparationCancelled&) {
            status.phase = SimPhase::failed;
            status.message = "bed preparation cancelled (R prepares this scene's bed again)";
            preparationCancelled = true;
        } catch (const std::exception& error) {
            status.phase = SimPhase::failed;
            status.message = error.what();
        }
        resetThrottle();
        dirty = true;
    }

    /// Back to the prepared bed. Without one: a Reset that cancelled a preparation stops there; any
    /// other (a failed or cancelled preparation) prepares the scene's bed again.
    void reset() {
        if (!preparedBed) {
            if (preparationCancelled) preparationCancelled = false;
            else if (!world) startScene(scene, std::nullopt);
            return;
        }
        auto bed = std::move(preparedBed);
        SceneParams original = scene;
        startScene(original, bed);
    }

    /// Applies a live change to the world (World's setters, which validate and leave everything as it
    /// was when they refuse a value) and keeps `scene` in step with the world's model. A refusal goes
    /// into status.message; false then, or without a world.
    template <class Change>
    bool changeLive(Change change) {
        if (!world) return false;
        dirty = true;
        try {
            change(*world);
        } catch (const std::exception& error) {
            status.message = error.what();
            return false;
        }
        scene = world->model().scene;
        return true;
    }

    // ---- commands ----

    void apply(Command& command) {
        std::visit([&](auto& c) { on(c); }, command);
        dirty = true;
    }

    void on(command::SetPlow& c) {
        PlowControls requested = c.plow;
        // Depth changes move the whole blade at the lowering speed: held to the speed the guard allows.
        if (world && requested.loweringSpeed > safeBladeSpeed(world->model())) {
            requested.loweringSpeed = safeBladeSpeed(world->model());
            status.message = "lowering speed held at " + std::to_string(requested.loweringSpeed).substr(0, 5) +
                             " sqrt(gd): faster, the blade would press grains past the overlap guard";
        }
        if (!world) {
            plowTarget = requested;
            return;
        }
        // Check the whole request first, so a refused value changes nothing (the angle is only set later,
        // a little per chunk, and would be refused only then).
        SceneParams next = scene;
        next.plow.speed = requested.speed;
        next.plow.tipDepth = requested.tipDepth;
        next.plow.angleOfAttack = requested.angleOfAttack;
        next.plow.loweringSpeed = requested.loweringSpeed;
        next.plow.amplitude = requested.amplitude;
        next.plow.frequency = requested.frequency;
        next.plow.bladeMass = requested.bladeMass;
        next.plow.springStiffness = requested.springStiffness;
        next.plow.springDamping = requested.springDamping;
        try {
            validateScene(next);
        } catch (const ParameterError& error) {
            status.message = sceneMessage(error, next);
            return;
        }
        const bool steadyStateChanges = requested.speed != plowTarget.speed || requested.tipDepth != plowTarget.tipDepth ||
                                        requested.angleOfAttack != plowTarget.angleOfAttack;
        plowTarget = requested;
        if (steadyStateChanges) history.beginSetting(settingLabel(), plowTarget.angleOfAttack, settingLapTime());
        changeLive([&](World& w) {
            if (requested.speed != scene.plow.speed) w.setPlowSpeed(requested.speed);
            if (requested.loweringSpeed != scene.plow.loweringSpeed) w.setLoweringSpeed(requested.loweringSpeed);
            // Moves the tip to the new depth at the lowering speed (up for a shallower one) and holds it there.
            if (requested.tipDepth != scene.plow.tipDepth) w.setTipDepth(requested.tipDepth);
            // The mode's parameters (an oscillating plow's sine, a free blade's mass, spring and damper).
            const auto& p = w.model().scene.plow;
            if (requested.amplitude != p.amplitude || requested.frequency != p.frequency || requested.bladeMass != p.bladeMass ||
                requested.springStiffness != p.springStiffness || requested.springDamping != p.springDamping)
                w.setPlowMotion(requested.amplitude, requested.frequency, requested.bladeMass, requested.springStiffness,
                                requested.springDamping);
        });
        // The angle follows in advance(), a little per chunk.
    }

    void on(command::SetMaterial& c) {
        // The ledger restarts: the new contact law changes the elastic energy of the contacts it keeps.
        if (changeLive([&](World& w) { w.setMaterial(c.material); })) {
            world->resetLedger();
            history.beginSetting(settingLabel(), plowTarget.angleOfAttack, settingLapTime());
        }
    }

    void on(command::SetTimeStepOverTau& c) {
        if (changeLive([&](World& w) { w.setTimeStepOverTau(c.value); })) history.beginSetting(settingLabel(), plowTarget.angleOfAttack, settingLapTime());
    }

    /// One lap of the bed at the requested speed, L / |v|: the steady window waits this long after depth.
    double settingLapTime() const {
        return plowTarget.speed != 0 ? scene.domain.length / std::fabs(plowTarget.speed) : 0.0;
    }

    /// The settings a steady state depends on, for the plot of steady points ("v 4.00, alpha 45, depth 2.00, mu 0.30").
    std::string settingLabel() const {
        char label[128];
        std::snprintf(label, sizeof label, "v %.2f, alpha %.0f, depth %.2f, mu %.2f", plowTarget.speed, plowTarget.angleOfAttack,
                      plowTarget.tipDepth, scene.material.friction);
        return label;
    }

    void on(command::SetThreads& c) {
        threads = std::clamp(c.threads, 1, 64);
        if (world) world->setThreads(threads);
    }

    void on(command::SetPaused& c) {
        paused = c.paused;
        pausedByDemo = false;  // the user's choice from now on
        pendingSteps = 0;
        resetThrottle();
    }

    void on(command::Step& c) {
        paused = true;
        pendingSteps += std::max<std::int64_t>(0, c.steps);
    }

    void on(command::SetSpeedLimit& c) {
        speedLimit = std::max(0.0, c.simTimePerSecond);
        resetThrottle();
    }

    void on(command::SetView& c) {
        const bool wantFields = c.view.field || c.view.streamlines;
        if (!wantFields || c.view.aspect != view.aspect) grainer.reset(), fields.reset();
        view = c.view;
        if (world) world->setContactRecording(view.field && view.field->needsContacts);
    }

    void on(command::Reset&) { reset(); }

    /// Scenes without a plow are the teaching demos (a collision, a sliding disk, a pyramid): a few grains
    /// that would run thousands of time units a second; they play in slow motion (demoSpeedLimit). Plow
    /// scenes run as fast as they can. The Numerics panel changes it.
    static double defaultSpeedLimit(const SceneParams& s) { return demoSpeedLimit(demoKindOf(s)); }

    void on(command::NewScene& c) {
        speedLimit = defaultSpeedLimit(c.scene);
        // A demo opens paused, to be started when the user looks; a plow scene loaded after it runs again
        // unless the user paused it (then it stays as the user left it).
        if (demoKindOf(c.scene) != DemoKind::none && settings.demosOpenPaused) {
            pausedByDemo = pausedByDemo || !paused;
            paused = true;
        } else if (pausedByDemo) {
            paused = pausedByDemo = false;
        }
        threads = c.scene.numerics.threads;
        startScene(c.scene, c.bed);
    }

    void on(command::StartRecording& c) {
        stopRecording();
        startRecording(std::move(c.request));
    }

    void on(command::StopRecording&) { stopRecording(); }

    // ---- recording ----

    void startRecording(RecordRequest request) {
        const auto positive = [](double value) { return std::isfinite(value) && value > 0; };
        std::string refusal;
        if (!request.recorder)
            refusal = "no recorder";
        else if (!positive(request.framesPerTime) || !positive(request.aspect) || !positive(request.zoom) ||
                 !std::isfinite(request.panX) || !std::isfinite(request.panY))
            refusal = "frames per time, aspect and zoom must be > 0, the pan finite";
        else if (!world || status.phase == SimPhase::failed)
            refusal = "no running simulation to record (Reset, or load a scene)";
        std::string destination;
        if (refusal.empty()) {
            try {
                destination = request.recorder->destination();
            } catch (const std::exception& error) {
                refusal = error.what();
            }
        }
        dirty = true;
        if (!refusal.empty()) {
            status.recordMessage = "not recording: " + refusal;
            return;
        }
        recording = Recording{std::move(request), destination, world->state().time};
        status.recording = true;
        status.recordedFrames = 0;
        recordFrame();  // frame 0, at the current step
    }

    /// The step of the next frame: the one nearest the frame's time, counted from the current step with
    /// the current dt (a live change holds from here on); the next step if that time has passed.
    std::int64_t nextFrameStep() const {
        const State& s = world->state();
        const double frameTime = recording->startTime + status.recordedFrames / recording->request.framesPerTime;
        const auto steps = std::llround((frameTime - s.time) / world->model().timeStep);
        return s.step + std::max<std::int64_t>(1, steps);
    }

    /// Hands the current step to the recorder as the next frame; a failure ends the recording.
    void recordFrame() {
        const RecordRequest& request = recording->request;
        // The window's camera logic, for the recording's aspect, then its own zoom and pan.
        render::Camera camera = render::defaultCamera(*world, request.aspect);
        camera.width *= request.zoom;
        camera.centerX += request.panX;
        camera.centerY += request.panY;
        try {
            request.recorder->submit(snapshotOf(*world, camera), status.recordedFrames);
        } catch (const std::exception& error) {
            stopRecording(error.what());
            return;
        }
        ++status.recordedFrames;
        status.recordMessage = "recording to " + recording->destination + ": " + frameCount(status.recordedFrames);
        dirty = true;
    }

    /// Ends the recording, if any: the recorder's finish() writes what is pending and closes the files.
    /// A failed recording is finished too (its files closed); the first error is the one reported. The
    /// simulation goes on either way.
    void stopRecording(const std::string& failure = {}) {
        if (!recording) return;
        const auto recorder = std::move(recording->request.recorder);
        const std::string destination = recording->destination;
        recording.reset();
        status.recording = false;
        std::string error = failure;
        try {
            recorder->finish();
        } catch (const std::exception& finishing) {
            if (error.empty()) error = finishing.what();
        }
        status.recordMessage = error.empty()
                                   ? "recorded " + frameCount(status.recordedFrames) + " to " + destination
                                   : "recording stopped after " + frameCount(status.recordedFrames) + ": " + error;
        dirty = true;
    }

    // ---- stepping ----

    bool wantsToStep() const {
        return world && status.phase != SimPhase::failed && (!paused || pendingSteps > 0);
    }

    void resetThrottle() {
        throttleStart = Clock::now();
        throttleSimStart = world ? world->state().time : 0.0;
        appliedSpeedLimit = wantedSpeedLimit();
    }

    /// The speed limit, lowered by a demo's slow motion (a collision's contact); 0: none.
    double wantedSpeedLimit() const {
        if (speedLimit <= 0 || !demo) return speedLimit;
        return std::min(speedLimit, demo->slowMotionLimit());
    }

    /// Seconds to wait before the next chunk to keep to the speed limit (0: step now).
    double throttleWait() const {
        if (appliedSpeedLimit <= 0 || pendingSteps > 0 || !world) return 0;
        const double ahead = (world->state().time - throttleSimStart) / appliedSpeedLimit - secondsSince(throttleStart);
        return std::max(0.0, ahead);
    }

    /// One chunk: up to the next sample boundary (or the remaining single steps, or the next recorded
    /// frame), then the live adjustment that must follow the motion (blade turning), the history, the
    /// fields and the frame.
    void advance() {
        const std::int64_t interval = std::max<std::int64_t>(1, settings.sampleInterval);
        const std::int64_t step = world->state().step;
        std::int64_t n = interval - step % interval;
        if (pendingSteps > 0) n = std::min(n, pendingSteps);
        // Under a speed limit, a chunk is at most one published frame's worth of simulated time, so a slow
        // motion moves smoothly instead of in jumps of a sample interval.
        if (appliedSpeedLimit > 0) {
            const double perFrame = appliedSpeedLimit / std::max(1.0, settings.publishRate) / world->model().timeStep;
            n = std::clamp<std::int64_t>(static_cast<std::int64_t>(perFrame), 1, n);
        }
        // End the chunk on the next frame's step.
        const std::int64_t frameStep = recording ? nextFrameStep() : 0;
        if (recording) n = std::min(n, frameStep - step);
        const auto start = Clock::now();
        try {
            if (demo) {
                // A demo measures at every step (a collision's contact lasts about 100 steps); a few grains.
                for (std::int64_t k = 0; k < n; ++k) {
                    world->step(1);
                    demo->observe(*world, k + 1 == n);
                }
            } else {
                world->step(n);
            }
        } catch (const BlowUpError& error) {
            status.phase = SimPhase::failed;
            status.message = std::string(error.what()) + "." + kBlowUpAdvice;
            dirty = true;
            return;
        }
        status.stepSeconds += secondsSince(start);
        status.stepsTaken += n;
        rateSteps += n;
        if (pendingSteps > 0) pendingSteps -= n;

        const State& s = world->state();
        if (s.step % interval == 0) history.add(world->observables());

        // Turn the blade towards the requested angle (World::setAngleOfAttack turns it at once).
        const double angle = scene.plow.angleOfAttack;
        if (angle != plowTarget.angleOfAttack && world->state().plowDiskCount > 0) {
            const double most = bladeTurnRate(world->model()) * n * world->model().timeStep;
            const double next = angle + std::clamp(plowTarget.angleOfAttack - angle, -most, most);
            if (!changeLive([&](World& w) { w.setAngleOfAttack(next); })) plowTarget.angleOfAttack = angle;
        }
        sampleFields();
        if (recording && world->state().step >= frameStep) recordFrame();
        if (demo && wantedSpeedLimit() != appliedSpeedLimit) resetThrottle();  // into or out of a slow motion
        dirty = true;
    }

    void sampleFields() {
        const bool wantFields = view.field || view.streamlines;
        // Chunks end on sample (and recording) steps, not on multiples of kFieldInterval: sample once
        // kFieldInterval steps have passed since the last field sample.
        if (!wantFields || world->state().plowDiskCount == 0) return;
        if (lastFieldStep >= 0 && world->state().step - lastFieldStep < kFieldInterval) return;
        lastFieldStep = world->state().step;
        try {
            if (!grainer) {
                const auto camera = render::defaultCamera(*world, view.aspect);
                grainer.emplace(render::fieldGridFor(*world, camera, view.aspect, 0.5, 1.0));
            }
            grainer->sample(*world);
            fields = grainer->fields();
            status.fieldSamples = fields->samples;
            if (grainer->sampleCount() >= kFieldSamples) grainer->reset();
        } catch (const std::exception& error) {
            status.message = error.what();
            grainer.reset(), fields.reset();
            status.fieldSamples = 0;
            view.field = nullptr;
            view.streamlines = false;
        }
    }

    // ---- publishing ----

    void updateStatus(const World& w) {
        const double elapsed = secondsSince(rateStart);
        if (elapsed >= 0.5) {
            status.stepsPerSecond = rateSteps / elapsed;
            rateSteps = 0;
            rateStart = Clock::now();
        }
        if (paused && pendingSteps == 0) status.stepsPerSecond = 0;
        status.grainCount = w.state().grainCount;
        status.particleStepsPerSecond = status.stepsPerSecond * status.grainCount;
        status.timeStep = w.model().timeStep;
        status.tau = w.model().tau;
        status.stability = w.model().stability;
        status.simdPath = w.simdPath();
        status.energyScale = std::fabs(w.observables().injectedWork);
        status.plowAtDepth = w.observables().plowAtDepth;
        status.scene = w.model().scene;  // the live values, as World's setters keep them
        status.plow = plowTarget;
        status.speedLimit = speedLimit;
        status.slowMotion = appliedSpeedLimit > 0 && appliedSpeedLimit < speedLimit;
        status.bladeTurnRate = w.model().scene.plow.enabled ? bladeTurnRate(w.model()) : 0.0;
        status.safeBladeSpeed = w.model().scene.plow.enabled ? safeBladeSpeed(w.model()) : 0.0;
        status.threads = threads;
        if (status.phase != SimPhase::failed && status.phase != SimPhase::preparing)
            status.phase = (paused && pendingSteps == 0) ? SimPhase::paused : SimPhase::running;
    }

    /// A snapshot drawn as the view asks (colouring, field, streamlines; the fields if sampled) through camera.
    render::RenderSnapshot snapshotOf(const World& w, const render::Camera& camera) const {
        render::SnapshotSettings snap;
        snap.coloring = view.coloring;
        snap.field = fields ? view.field : nullptr;
        snap.streamlines = fields && view.streamlines;
        snap.streamlineSeeds = view.streamlineSeeds;
        snap.fieldLog = view.fieldLog;
        snap.fieldMap = view.fieldMap;
        snap.fieldLow = view.fieldLow;
        snap.fieldHigh = view.fieldHigh;
        snap.caption = scene.name;
        return render::makeSnapshot(w, snap, camera, fields ? &*fields : nullptr);
    }

    /// Publishes a frame if one is due (at most publishRate per second; idle: when something changed).
    void publishIfDue(bool force, const World* preparing = nullptr) {
        const World* w = preparing ? preparing : world.get();
        const double since = secondsSince(lastPublish);
        if (!force && since < 1.0 / std::max(1.0, settings.publishRate)) return;
        if (!force && !dirty && since < 0.25) return;
        SimFrame& frame = frames.back();
        frame.sequence = ++sequence;
        if (w) {
            updateStatus(*w);
            frame.snapshot = snapshotOf(*w, render::defaultCamera(*w, view.aspect));
            frame.observables = w->observables();
        } else {
            frame.snapshot = {};
            frame.observables = {};
        }
        if (preparing) status.phase = SimPhase::preparing;
        frame.history = history;
        frame.demo = demo ? demo->readout() : DemoReadout{};
        frame.status = status;
        frames.publish();
        lastPublish = Clock::now();
        dirty = false;
    }
};

// ---- SimWorker ----------------------------------------------------------------------------------

SimWorker::SimWorker(SimWorkerSettings settings) : settings_(std::move(settings)) {
    thread_ = std::thread([this] { run(); });
}

SimWorker::~SimWorker() { stop(); }

void SimWorker::send(Command command) {
    // Flag first, push second: the worker clears the flag before it drains, so a cancelling command is
    // either drained with the flag cleared or leaves the flag set for the preparation it must stop.
    if (std::holds_alternative<command::NewScene>(command) || std::holds_alternative<command::Reset>(command))
        cancelPreparation_.store(true);
    commands_.push(std::move(command));
}

void SimWorker::stop() {
    quit_.store(true);
    commands_.notify();
    if (thread_.joinable()) thread_.join();
}

void SimWorker::run() {
    Simulation simulation(settings_, frames_, quit_, cancelPreparation_, coreSharing_);
    simulation.speedLimit = Simulation::defaultSpeedLimit(settings_.scene);
    std::vector<Command> batch;
    try {
        simulation.startScene(settings_.scene, settings_.bed);
        simulation.publishIfDue(true);
        while (!quit_.load()) {
            cancelPreparation_.store(false);
            commands_.drain(batch);
            for (auto& command : batch) simulation.apply(command);
            if (quit_.load()) break;
            const double wait = simulation.wantsToStep() ? simulation.throttleWait() : 0.02;
            if (wait > 0) {
                simulation.publishIfDue(false);
                commands_.waitFor(std::min(wait, 0.02));
                continue;
            }
            simulation.advance();
            simulation.publishIfDue(false);
        }
        // Closing: finish a recording and publish its last word (the UI may read it after stop()).
        simulation.stopRecording();
        simulation.publishIfDue(true);
    } catch (const Abandon&) {
        // The app closed during preparation.
    }
}

}  // namespace furrow::app
