// furrow — the interactive app (see gui_app.h). Layout: controls on the left, the scene on the top
// right, the live plots below it, a status bar at the bottom. The scene is drawn by the same renderer
// as furrow render, straight into its rectangle of the window before ImGui draws the panels around
// it (the scene window has no background): with Mesa's software rasterizer every pixel shaded counts,
// and an offscreen texture shown as an image would shade the scene twice.
#include "gui_app.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <optional>
#include <filesystem>
#include <fstream>
#include <memory>
#include <span>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#if defined(__SANITIZE_ADDRESS__)
#include <dlfcn.h>
#include <link.h>
#endif

#include <SDL.h>
#include <imgui.h>
#include <imgui_impl_opengl3.h>
#include <imgui_impl_sdl.h>

#include "analysis.h"
#include "bed.h"
#include "build_info.h"
#include "command.h"  // timeLeftText
#include "furrow/analysis/spectrum.h"
#include "furrow/plot/raster.h"
#include "furrow/simd.h"
#include "image_output.h"  // rgbaBottomUpToRgb
#include "plot.h"
#include "recording.h"
#include "renderer.h"
#include "sim_worker.h"
#include "widgets.h"

namespace furrow::gui {
namespace {

using Clock = std::chrono::steady_clock;

/// Frame-rate caps (frames per second) when GuiOptions::maxFramesPerSecond is 0.
constexpr double kSoftwareFrameCap = 40;  ///< Mesa llvmpipe: responsive, and the simulation keeps its core
constexpr double kHardwareFrameCap = 60;

// ---- UI state ------------------------------------------------------------------------------------

constexpr ImU32 kLiftColor = IM_COL32(90, 170, 255, 255);
constexpr ImU32 kDragColor = IM_COL32(255, 150, 60, 255);
constexpr ImU32 kFitColor = IM_COL32(240, 240, 240, 230);

struct ViewState {
    app::ViewRequest request;
    bool follow = true;
    double zoom = 1.0;               ///< visible width / the default camera's width
    double panX = 0, panY = 0;       ///< offset from the followed camera (unit: d)
    double fixedX = 0, fixedY = 0;   ///< camera centre when not following (unit: d)
};

struct UiState {
    app::PlowControls plow;
    MaterialParams material;
    bool useEta = false;
    double etaValue = 7.0, restitution = 0.8;
    double dtOverTau = 0.01;
    int threads = 1;
    double speedLimit = 0;
    bool paused = false;
    ViewState view;
    bool initialised = false;
    char scenePath[512] = "assets/scenes/default.toml";
    char savePath[512] = "scene-saved.toml";
    char shotPath[512] = "furrow-screenshot.png";
    // Record panel.
    char recordFolder[512] = "";
    bool recordPng = true, recordMovie = true;
    int recordSize = 1;              ///< index into kRecordSizes
    double recordRate = 10;          ///< frames per unit of simulated time
    int movieRate = 30;              ///< movie frames per second
    std::string notice;
    bool showHelp = false;           ///< the help overlay (F1 or ?)
    int plotTab = 0;
    bool savePlots = false;          ///< "Save plots" was pressed: the next frame writes the plots it shows
    std::string plotsFolder = "plots";  ///< where "Save plots" writes (--save-plots names another)
    std::vector<FillRect> plotBackgrounds;  ///< this frame's plot frames, cleared with GL before ImGui draws
    std::string sceneSource;  ///< the scene shown (a path, or "default.toml (built in)")
    bool shareCores = false;  ///< software GL: the simulation steps on one thread while the window draws
    // Spectrum, recomputed a few times a second.
    Clock::time_point spectrumTime{};
    std::vector<double> spectrumFrequency, spectrumLift, spectrumDrag;
};

const char* phaseName(app::SimPhase phase) {
    switch (phase) {
        case app::SimPhase::preparing: return "preparing the bed";
        case app::SimPhase::running: return "running";
        case app::SimPhase::paused: return "paused";
        case app::SimPhase::failed: return "stopped";
    }
    return "";
}

bool sliderDouble(const char* label, double& value, double low, double high, const char* format, bool log = false) {
    float v = static_cast<float>(value);
    const bool changed = ImGui::SliderFloat(label, &v, static_cast<float>(low), static_cast<float>(high), format,
                                            log ? ImGuiSliderFlags_Logarithmic : ImGuiSliderFlags_None);
    if (changed) value = v;
    return changed;
}

void syncFromWorker(UiState& ui, const app::SimFrame& frame) {
    const auto& scene = frame.status.scene;
    ui.plow = frame.status.plow;
    ui.material = scene.material;
    ui.useEta = scene.material.eta.has_value();
    if (scene.material.eta) ui.etaValue = *scene.material.eta;
    if (scene.material.restitution) ui.restitution = *scene.material.restitution;
    ui.dtOverTau = scene.numerics.timeStepOverTau;
    ui.threads = frame.status.threads;
    ui.speedLimit = frame.status.speedLimit;
    ui.initialised = true;
}

// ---- panels --------------------------------------------------------------------------------------

struct RecordSize {
    const char* label;
    int width, height;
};
constexpr RecordSize kRecordSizes[] = {{"640x360", 640, 360}, {"1280x720", 1280, 720}, {"1920x1080", 1920, 1080}};

/// Starts a recording of what the view shows (colours, heatmap, streamlines, zoom and pan), through the
/// headless renderer; an error (no ffmpeg, an unwritable folder) is shown and nothing starts.
void startRecording(UiState& ui, app::SimWorker& worker) {
    if (ui.recordFolder[0] == '\0') std::snprintf(ui.recordFolder, sizeof ui.recordFolder, "%s", defaultRecordingFolder().c_str());
    const RecordSize& size = kRecordSizes[ui.recordSize];
    try {
        RecorderSettings settings;
        settings.folder = ui.recordFolder;
        settings.pngFrames = ui.recordPng;
        settings.movie = ui.recordMovie;
        settings.width = size.width;
        settings.height = size.height;
        settings.movieFramesPerSecond = ui.movieRate;
        // While the recording draws and encodes a frame, the simulation steps on one thread (as while the
        // window is drawn on the CPU): a recording thread would otherwise stall both of its threads.
        settings.coreSharingChanged = [&worker](bool working) { worker.setRecordingWorking(working); };
        app::RecordRequest request;
        request.recorder = startRecorder(settings);
        request.framesPerTime = ui.recordRate;
        request.aspect = static_cast<double>(size.width) / size.height;
        request.zoom = ui.view.zoom;
        request.panX = ui.view.follow ? ui.view.panX : 0.0;
        request.panY = ui.view.follow ? ui.view.panY : 0.0;
        worker.send(app::command::StartRecording{request});
        ui.notice.clear();
    } catch (const std::exception& error) {
        ui.notice = std::string("not recording: ") + error.what();
    }
}

void recordPanel(UiState& ui, app::SimWorker& worker, const app::SimFrame& frame) {
    const auto& st = frame.status;
    ImGui::BeginDisabled(st.recording);
    ImGui::InputTextWithHint("folder", "recordings/furrow-DATE-TIME", ui.recordFolder, sizeof ui.recordFolder);
    ImGui::Checkbox("PNG frames", &ui.recordPng);
    ImGui::SameLine();
    ImGui::Checkbox("movie (H.264)", &ui.recordMovie);
    const char* sizes[] = {kRecordSizes[0].label, kRecordSizes[1].label, kRecordSizes[2].label};
    ImGui::Combo("size", &ui.recordSize, sizes, 3);
    sliderDouble("frames per t", ui.recordRate, 1.0, 60.0, "%.0f per sqrt(d/g)");
    ImGui::SliderInt("movie fps", &ui.movieRate, 10, 60);
    ImGui::EndDisabled();
    if (!st.recording) {
        if (ImGui::Button("Start recording")) startRecording(ui, worker);
    } else if (ImGui::Button("Stop recording")) {
        worker.send(app::command::StopRecording{});
        ui.recordFolder[0] = '\0';  // the next recording gets a folder of its own
    }
    if (!st.recordMessage.empty()) ImGui::TextWrapped("%s", st.recordMessage.c_str());
    ImGui::TextDisabled("frames follow simulated time (none while paused), drawn\nby furrow render's renderer; the plow-following camera");
    ImGui::Separator();
    ImGui::InputText("window PNG", ui.shotPath, sizeof ui.shotPath);
    if (ImGui::Button("Save window")) ui.notice = "screenshot pending";
}

void plowPanel(UiState& ui, app::SimWorker& worker, const app::SimFrame& frame) {
    bool changed = false;
    // Drags apply live; typed values on Enter (committedSlider), so "30" typed over 45 never sends 3.
    changed |= committedSlider("speed v", ui.plow.speed, 0.0, 10.0, "%.2f sqrt(gd)");
    sceneKeyTooltip("plow.speed", "slider: 0 to 10; live");
    changed |= committedSlider("angle alpha", ui.plow.angleOfAttack, 10.0, 170.0, "%.1f deg");
    sceneKeyTooltip("plow.angle", "slider: 10 to 170; the blade turns towards it at up to 20 deg per unit time, slower for a "
                                  "long blade (its far end moves at most at the speed the overlap guard allows)");
    changed |= committedSlider("tip depth", ui.plow.tipDepth, -2.0, 8.0, "%.2f d");
    sceneKeyTooltip("plow.tip_depth", "slider: -2 to 8; reached at the lowering speed");
    changed |= committedSlider("lowering speed", ui.plow.loweringSpeed, 0.05, 2.0, "%.2f sqrt(gd)");
    sceneKeyTooltip("plow.lowering_speed", "slider: 0.05 to 2; live");
    // The mode (the scene's plow.mode) and its parameters, live; the blade height is the plots' "blade height" tab.
    const auto mode = frame.status.scene.plow.mode;
    ImGui::Text("mode: %s", mode == PlowMode::fixed ? "fixed (held at depth)" : mode == PlowMode::oscillating ? "oscillating" : "free blade");
    sceneKeyTooltip("plow.mode", "set in the scene file");
    if (mode == PlowMode::oscillating) {
        changed |= committedSlider("amplitude A", ui.plow.amplitude, 0.0, 3.0, "%.2f d");
        sceneKeyTooltip("plow.amplitude", "slider: 0 to 3; live");
        changed |= committedSlider("frequency f", ui.plow.frequency, 0.0, 2.0, "%.3f sqrt(g/d)");
        sceneKeyTooltip("plow.frequency", "slider: 0 to 2; live, the sine keeps its time origin");
    } else if (mode == PlowMode::free) {
        changed |= committedSlider("blade mass M_p", ui.plow.bladeMass, 1.0, 1000.0, "%.1f m̄", true);
        sceneKeyTooltip("plow.blade_mass", "slider: 1 to 1000 (log); live, the energy ledger restarts");
        changed |= committedSlider("spring k_p", ui.plow.springStiffness, 0.0, 200.0, "%.1f m̄ g/d");
        sceneKeyTooltip("plow.spring_stiffness", "slider: 0 to 200; live, the energy ledger restarts");
        changed |= committedSlider("damper c_p", ui.plow.springDamping, 0.0, 200.0, "%.1f m̄ sqrt(g/d)");
        sceneKeyTooltip("plow.spring_damping", "slider: 0 to 200; live, the energy ledger restarts");
        ImGui::Text("blade height %.2f d, vertical speed %.2f sqrt(gd)", frame.observables.plowTipY, frame.observables.bladeVelocityY);
    }
    if (changed) worker.send(app::command::SetPlow{ui.plow});
    ImGui::TextDisabled("applied at the next step (typed values on Enter); the blade turns at %.1f deg per unit time and "
                        "moves at most %.2f sqrt(gd) when it turns or changes depth (the overlap guard's limit)",
                        frame.status.bladeTurnRate, frame.status.safeBladeSpeed);
}

void materialPanel(UiState& ui, app::SimWorker& worker, const app::SimFrame& frame) {
    auto& m = ui.material;
    sliderDouble("friction mu", m.friction, 0.0, 1.5, "%.3f");
    sceneKeyTooltip("material.friction", "slider: 0 to 1.5; applied with Apply live or a fresh bed");
    ImGui::Checkbox("literal eta", &ui.useEta);
    if (ui.useEta) {
        sliderDouble("eta", ui.etaValue, 0.0, 60.0, "%.3f");
        sceneKeyTooltip("material.eta", "slider: 0 to 60");
    } else {
        sliderDouble("restitution e", ui.restitution, 0.05, 1.0, "%.3f");
        sceneKeyTooltip("material.restitution", "slider: 0.05 to 1");
    }
    sliderDouble("stiffness k", m.stiffness, 1e2, 1e6, "%.3g m̄ g/d", true);
    sceneKeyTooltip("material.stiffness", "slider: 100 to 1e6 (log)");
    sliderDouble("gamma_t", m.tangentialDamping, 0.0, 1000.0, "%.1f", true);
    sceneKeyTooltip("material.tangential_damping", "slider: 0 to 1000 (log)");
    int model = m.tangentialModel == TangentialModel::spring ? 1 : 0;
    if (ImGui::Combo("tangential", &model, "regularized Coulomb\0spring (Cundall-Strack)\0"))
        m.tangentialModel = model == 1 ? TangentialModel::spring : TangentialModel::regularizedCoulomb;
    sceneKeyTooltip("material.tangential_model");
    if (ui.useEta) m.eta = ui.etaValue, m.restitution.reset();
    else m.restitution = ui.restitution, m.eta.reset();
    if (ImGui::Button("Apply live")) worker.send(app::command::SetMaterial{m});
    ImGui::SameLine();
    if (ImGui::Button("Fresh bed with these")) {
        SceneParams scene = frame.status.scene;
        scene.material = m;
        worker.send(app::command::NewScene{scene, std::nullopt});
    }
    const double k0 = frame.status.scene.material.stiffness;
    if (std::fabs(m.stiffness / k0 - 1) > 0.01)
        ImGui::TextColored(ImVec4(1, 0.8f, 0.3f, 1), "the bed was settled at k = %.3g:\nlive, its overlaps change; a fresh bed settles anew", k0);
    ImGui::TextDisabled("live changes restart the energy ledger");
}

void numericsPanel(UiState& ui, app::SimWorker& worker, const app::SimFrame& frame) {
    const auto& st = frame.status;
    if (committedSlider("dt / tau", ui.dtOverTau, 0.001, 0.2, "%.4f", true))
        worker.send(app::command::SetTimeStepOverTau{ui.dtOverTau});
    sceneKeyTooltip("numerics.dt_over_tau", "slider: 0.001 to 0.2 (log); live; the line below says where it is stable");
    if (st.tau > 0) {
        const double limit = st.stability.stableTimeStep / st.tau;
        const double margin = st.stability.stableTimeStep / std::max(1e-300, st.timeStep);
        ImGui::TextColored(margin > 1.5 ? ImVec4(0.6f, 1, 0.6f, 1) : ImVec4(1, 0.5f, 0.4f, 1),
                           "stable below dt/tau = %.4f (%s): margin x%.1f", limit, st.stability.stiffestPair.c_str(), margin);
    }
    {
        const bool single = st.scene.numerics.precision == Precision::singlePrecision;
        const std::string path = st.simdPath ? " (" + pairKernelText(*st.simdPath, single) + ")" : "";
        ImGui::TextDisabled("pair kernel: %s%s", single ? "float" : "double", path.c_str());
    }
    sceneKeyTooltip("numerics.precision", "set in the scene file; furrow accuracy shows what float costs");
    if (ImGui::SliderInt("threads", &ui.threads, 1, std::max(2, static_cast<int>(std::thread::hardware_concurrency()))))
        worker.send(app::command::SetThreads{ui.threads});
    sceneKeyTooltip("numerics.threads", "live; results do not depend on the thread count");
    if (ui.shareCores && ui.threads > 1)
        ImGui::TextDisabled("software GL: 1 thread while the window draws");
    if (committedSlider("speed limit", ui.speedLimit, 0.0, 5.0, ui.speedLimit > 0 ? "%.2f t/s" : "as fast as possible"))
        worker.send(app::command::SetSpeedLimit{ui.speedLimit});
    tooltip("simulated time per wall second, 0 to 5 (unit: sqrt(d/g) per s); 0: as fast as the machine goes");
    if (frame.demo.kind != app::DemoKind::none)
        ImGui::TextDisabled(st.slowMotion ? "slow motion around the contact (the contact lasts about 2 s)"
                                          : "a demo opens paused, in slow motion; Run or Space starts it");
    const bool paused = st.phase == app::SimPhase::paused;
    if (ImGui::Button(paused ? "Run" : "Pause")) worker.send(app::command::SetPaused{!paused});
    ImGui::SameLine();
    if (ImGui::Button("Step")) worker.send(app::command::Step{1});
    ImGui::SameLine();
    if (ImGui::Button("Step 100")) worker.send(app::command::Step{100});
    ImGui::SameLine();
    if (ImGui::Button("Reset")) worker.send(app::command::Reset{});
}

void viewPanel(UiState& ui, const app::SimFrame& frame) {
    auto& v = ui.view;
    int coloring = static_cast<int>(v.request.coloring);
    ImGui::Combo("colour by", &coloring, "sand\0speed (lab)\0speed (plow frame)\0spin\0contact force\0contacts\0size\0awake\0");
    v.request.coloring = static_cast<render::GrainColoring>(coloring);
    if (!frame.status.scene.plow.enabled) {
        // Heatmaps and streamlines are sampled in the plow's frame, and there is no plow to follow: a demo
        // shows only what does something.
        v.request.field = nullptr, v.request.streamlines = false, v.follow = true;
        if (ImGui::Button("Reset view")) v.zoom = 1, v.panX = v.panY = 0;
        ImGui::TextDisabled("the view frames the grains; drag: pan, wheel: zoom, F: frame them again\n"
                            "heatmaps and streamlines are for plow scenes");
        return;
    }
    // The heatmaps of the field table, by their captions.
    if (ImGui::BeginCombo("heatmap", v.request.field ? v.request.field->label : "none")) {
        if (ImGui::Selectable("none", v.request.field == nullptr)) v.request.field = nullptr;
        for (const FieldInfo& f : fieldTable())
            if (f.heatmap() && ImGui::Selectable(f.label, v.request.field == &f)) v.request.field = &f;
        ImGui::EndCombo();
    }
    if (v.request.field) {
        // The CLI's controls (furrow render --log/--linear, --colormap, --range) for the heatmap.
        int scale = !v.request.fieldLog ? 0 : (*v.request.fieldLog ? 2 : 1);
        const std::string defaultScale = std::string("default (") + (v.request.field->logScale ? "log" : "linear") + ")";
        const char* scales[] = {defaultScale.c_str(), "linear", "log"};
        if (ImGui::Combo("scale", &scale, scales, 3))
            v.request.fieldLog = scale == 0 ? std::nullopt : std::optional<bool>(scale == 2);
        int map = v.request.fieldMap ? 1 + static_cast<int>(*v.request.fieldMap) : 0;
        const std::string defaultMap = std::string("default (") + v.request.field->colorMap + ")";
        const char* maps[] = {defaultMap.c_str(), "viridis", "magma", "inferno", "plasma", "coolwarm"};
        if (ImGui::Combo("colour map", &map, maps, 6))
            v.request.fieldMap = map == 0 ? std::nullopt : std::optional<render::ColorMap>(static_cast<render::ColorMap>(map - 1));
        // A range from each frame's values moves with every sample; held, it stays where it is now.
        bool hold = v.request.fieldLow.has_value();
        if (ImGui::Checkbox("hold colour range", &hold)) {
            if (hold && frame.snapshot.field) {
                v.request.fieldLow = frame.snapshot.field->scale.low;
                v.request.fieldHigh = frame.snapshot.field->scale.high;
            } else {
                v.request.fieldLow.reset(), v.request.fieldHigh.reset();
            }
        }
        if (hold) ImGui::TextDisabled("range %.3g to %.3g", *v.request.fieldLow, *v.request.fieldHigh);
        ImGui::TextDisabled("averaged over %lld samples, one every 250 steps (up to 12)",
                            static_cast<long long>(frame.status.fieldSamples));
    }
    ImGui::Checkbox("streamlines", &v.request.streamlines);
    if (v.request.streamlines) ImGui::SliderInt("lines", &v.request.streamlineSeeds, 2, 32);
    if (ImGui::Checkbox("follow plow", &v.follow) && !v.follow) {
        v.fixedX = frame.snapshot.camera.centerX + v.panX;
        v.fixedY = frame.snapshot.camera.centerY + v.panY;
        v.panX = v.panY = 0;
    }
    ImGui::SameLine();
    if (ImGui::Button("Reset view")) v.zoom = 1, v.panX = v.panY = 0, v.follow = true;
    ImGui::TextDisabled("drag: pan, wheel: zoom, F: back to the plow\nkeys: space run/pause, S step, R reset");
}

/// The shipped scenes: assets/scenes under the working directory, else next to the executable or in
/// its folder's parent (the source tree for build/furrow).
std::filesystem::path presetFolder() {
    namespace fs = std::filesystem;
    std::error_code ec;
    std::vector<fs::path> candidates{fs::path("assets/scenes")};
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) candidates.push_back(exe.parent_path() / "assets/scenes"), candidates.push_back(exe.parent_path().parent_path() / "assets/scenes");
    for (const auto& c : candidates)
        if (fs::is_directory(c, ec)) return c;
    return {};
}

/// Loads a scene file (and its [bed] file) into the worker; false and the reason in ui.notice if not.
bool loadScenePath(UiState& ui, app::SimWorker& worker, const std::string& path) {
    try {
        Scene scene = loadSceneFile(path);
        std::optional<State> bed;
        if (!scene.run.bedFile.empty()) bed = loadBed(scene);  // checked against the scene
        worker.send(app::command::NewScene{scene.params, bed});
        ui.initialised = false;
        ui.sceneSource = path;
        ui.notice = "loaded " + path + (bed ? "" : (scene.params.grains.explicitGrains.empty() ? " (preparing its bed)" : ""));
        return true;
    } catch (const std::exception& error) {
        ui.notice = error.what();
        return false;
    }
}

void scenesPanel(UiState& ui, app::SimWorker& worker, const app::SimFrame& frame) {
    ImGui::InputText("scene file", ui.scenePath, sizeof ui.scenePath);
    ImGui::TextDisabled("or drop a .toml file on the window");
    if (ImGui::Button("Load")) loadScenePath(ui, worker, ui.scenePath);
    ImGui::SameLine();
    if (ImGui::Button("Default scene")) {
        worker.send(app::command::NewScene{parseScene(defaultSceneText(), "default.toml (built in)").params, std::nullopt});
        ui.initialised = false;
        ui.sceneSource = "default.toml (built in)";
    }
    ImGui::InputText("save as", ui.savePath, sizeof ui.savePath);
    if (ImGui::Button("Save TOML")) {
        Scene scene = parseScene(defaultSceneText(), "default.toml (built in)");
        scene.params = frame.status.scene;
        std::ofstream out(ui.savePath);
        out << sceneToToml(scene);
        out.close();
        ui.notice = out ? std::string("saved ") + ui.savePath : std::string("could not write ") + ui.savePath + " (choose a folder you can write)";
    }
    static const std::filesystem::path presets = presetFolder();
    if (presets.empty()) return;
    ImGui::TextDisabled("presets (%s), click to load:", presets.string().c_str());
    std::error_code ec;
    std::vector<std::filesystem::path> files;
    for (const auto& entry : std::filesystem::directory_iterator(presets, ec))
        if (entry.path().extension() == ".toml") files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    const float right = ImGui::GetWindowContentRegionMax().x;
    for (std::size_t k = 0; k < files.size(); ++k) {
        const std::string name = files[k].stem().string();
        if (ImGui::SmallButton(name.c_str())) {
            std::snprintf(ui.scenePath, sizeof ui.scenePath, "%s", files[k].string().c_str());
            loadScenePath(ui, worker, files[k].string());
        }
        // Wrap the row of buttons at the panel's edge.
        if (k + 1 < files.size()) {
            const float next = ImGui::GetItemRectMax().x - ImGui::GetWindowPos().x + ImGui::GetStyle().ItemSpacing.x +
                               ImGui::CalcTextSize(files[k + 1].stem().string().c_str()).x + 2 * ImGui::GetStyle().FramePadding.x;
            if (next < right) ImGui::SameLine();
        }
    }
}

// ---- plots ---------------------------------------------------------------------------------------

void updateSpectrum(UiState& ui, const app::SimFrame& frame, std::span<const std::uint8_t> steady) {
    if (Clock::now() - ui.spectrumTime < std::chrono::milliseconds(250)) return;
    ui.spectrumTime = Clock::now();
    const auto& h = frame.history;
    std::vector<double> lift, drag;
    for (std::size_t i = 0; i < h.size(); ++i)
        if (steady[i]) lift.push_back(h.lift[i]), drag.push_back(h.drag[i]);
    ui.spectrumFrequency.clear(), ui.spectrumLift.clear(), ui.spectrumDrag.clear();
    if (lift.size() < 64 || h.size() < 2) return;
    const double spacing = h.time[1] - h.time[0];
    const auto pl = powerSpectrum(lift, spacing), pd = powerSpectrum(drag, spacing);
    for (std::size_t k = 1; k < pl.frequency.size() && k < pd.power.size(); ++k)
        if (pl.power[k] > 0 && pd.power[k] > 0) {
            ui.spectrumFrequency.push_back(std::log10(pl.frequency[k]));
            ui.spectrumLift.push_back(std::log10(pl.power[k]));
            ui.spectrumDrag.push_back(std::log10(pd.power[k]));
        }
}

/// The plots shown save as PNG (the shared figure library's CPU back end, furrow/plot/raster.h: the same
/// layout as on screen, black on white, 1280 x 860) and their data as CSV (figureCsv) into plots/, one pair
/// per plot, named after the time and the plot. Errors go to the notice.
void savePlot(UiState& ui, const char* name, const PlotOptions& options, std::span<const PlotSeries> series,
              std::span<const PlotLine> lines = {}) {
    namespace fs = std::filesystem;
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &local);
    const fs::path base = fs::path(ui.plotsFolder) / (std::string("furrow-") + stamp + "-" + name);
    try {
        std::error_code ec;
        fs::create_directories(base.parent_path(), ec);
        if (ec) throw std::runtime_error("cannot create " + base.parent_path().string() + ": " + ec.message());
        const plot::Figure figure = toFigure(options, series, lines);
        plot::writePng(base.string() + ".png", plot::render(figure, 1280, 860));
        std::ofstream csv(base.string() + ".csv");
        csv << plot::figureCsv(figure);
        csv.close();
        if (!csv) throw std::runtime_error("cannot write " + base.string() + ".csv");
        ui.notice = (ui.notice.rfind("saved plots", 0) == 0 ? ui.notice + ", " : std::string("saved plots: ")) + base.string() +
                    ".png and .csv";
    } catch (const std::exception& error) {
        ui.notice = std::string("could not save the plot: ") + error.what() + " (run furrow from a folder you can write)";
    }
}

/// The "Save plots" button (the plots shown, as PNG and CSV, next frame) with its tooltip.
void savePlotsButton(UiState& ui) {
    if (ImGui::SmallButton("Save plots")) ui.savePlots = true, ui.notice.clear();
    tooltip("each plot shown as a PNG (1280 x 860) and its data as CSV, in plots/ under the working folder");
}

/// A "quantity | measured | analytic" row of a demo's readout table (a NaN shows as "-").
void readoutRow(const char* quantity, double measured, double analytic, const char* format, const char* unit) {
    ImGui::TableNextRow();
    ImGui::TableSetColumnIndex(0);
    ImGui::TextUnformatted(quantity);
    char text[64];
    for (int column = 1; column <= 2; ++column) {
        const double value = column == 1 ? measured : analytic;
        ImGui::TableSetColumnIndex(column);
        if (std::isnan(value)) std::snprintf(text, sizeof text, "-");
        else std::snprintf(text, sizeof text, format, value);
        ImGui::Text("%s %s", text, std::isnan(value) ? "" : unit);
    }
}

/// A teaching demo's plots and readouts instead of the plow's (app/demo.h): the measured numbers beside the
/// engine's analytic ones.
void demoPlots(UiState& ui, const app::SimFrame& frame, ImVec2 size) {
    const app::DemoReadout& d = frame.demo;
    const float half = (size.x - ImGui::GetStyle().ItemSpacing.x) / 2;
    using Style = PlotSeries::Style;
    const double t0 = d.time.empty() ? 0.0 : d.time.front(), t1 = d.time.empty() ? 1.0 : d.time.back();
    std::vector<PlotSeries> series;
    std::vector<PlotLine> lines;
    PlotOptions options;
    options.backgrounds = &ui.plotBackgrounds;
    char label[96];
    if (d.kind == app::DemoKind::collision) {
        series.push_back({"relative normal speed v_n (< 0: closing)", d.time.data(), d.first.data(), d.time.size(), kLiftColor});
        if (!std::isnan(d.approachSpeed)) {
            lines.push_back({"approach: -v_in", 0, -d.approachSpeed, t0, t1, IM_COL32(160, 160, 160, 200)});
            std::snprintf(label, sizeof label, "analytic e v_in = %.3f", d.analyticRestitution * d.approachSpeed);
            lines.push_back({label, 0, d.analyticRestitution * d.approachSpeed, t0, t1, kFitColor});
        }
        options.title = "Collision: normal speed";
        options.yLabel = "v_n [sqrt(gd)]";
        options.includeZeroY = true;
    } else if (d.kind == app::DemoKind::rolling) {
        series.push_back({"speed v", d.time.data(), d.first.data(), d.time.size(), kLiftColor});
        series.push_back({"rim speed -omega r", d.time.data(), d.second.data(), d.time.size(), kDragColor});
        std::snprintf(label, sizeof label, "predicted rolling speed %.4f", d.predictedRollingSpeed);
        lines.push_back({label, 0, d.predictedRollingSpeed, t0, t1, kFitColor});
        options.title = "Sliding to rolling";
        options.yLabel = "speed [sqrt(gd)]";
        options.includeZeroY = true;
    } else {
        series.push_back({"top height", d.time.data(), d.first.data(), d.time.size(), kLiftColor});
        if (!std::isnan(d.initialWidth)) series.push_back({"base width", d.time.data(), d.second.data(), d.time.size(), kDragColor});
        options.title = "Pile";
        options.yLabel = "length [d]";
        options.includeZeroY = true;
    }
    options.xLabel = "time t [sqrt(d/g)]";
    for (auto& one : series) one.style = Style::line;
    if (std::exchange(ui.savePlots, false)) savePlot(ui, "demo", options, series, lines);
    plot("##demo", ImVec2(half, size.y), options, series, lines);
    ImGui::SameLine();
    ImGui::BeginChild("demo readouts", ImVec2(half, size.y));
    ImGui::PushTextWrapPos(0.0f);
    ImGui::Text("Teaching demo: %s", app::demoTitle(d.kind));
    ImGui::SameLine();
    savePlotsButton(ui);
    const auto table = [](const char* id, const char* reference = "analytic") {
        if (!ImGui::BeginTable(id, 3, ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV)) return false;
        ImGui::TableSetupColumn("");
        ImGui::TableSetupColumn("measured");
        ImGui::TableSetupColumn(reference);
        ImGui::TableHeadersRow();
        return true;
    };
    if (d.kind == app::DemoKind::collision) {
        if (table("collision")) {
            readoutRow("restitution e", d.measuredRestitution, d.analyticRestitution, "%.4f", "");
            readoutRow("contact time", d.measuredContactTime, d.analyticContactTime, "%.5f", "sqrt(d/g)");
            readoutRow("approach speed", d.approachSpeed, std::nan(""), "%.4f", "sqrt(gd)");
            readoutRow("separation speed", d.separationSpeed, d.analyticRestitution * d.approachSpeed, "%.4f", "sqrt(gd)");
            ImGui::EndTable();
        }
        if (d.inContact) ImGui::TextColored(ImVec4(1, 0.8f, 0.3f, 1), "in contact: overlap %.3g d", d.overlap);
        if (frame.status.slowMotion) ImGui::TextColored(ImVec4(0.6f, 0.9f, 1, 1), "slow motion around the contact");
        ImGui::TextDisabled("analytic: the engine's spring-dashpot pair for these radii and masses (analyzeCollision), the "
                            "force clipped at zero; e = separation / approach speed; contact time: overlap > 0");
    } else if (d.kind == app::DemoKind::rolling) {
        if (table("rolling")) {
            readoutRow("speed v", d.speed, d.predictedRollingSpeed, "%.4f", "sqrt(gd)");
            readoutRow("rim speed -omega r", d.rimSpeed, d.predictedRollingSpeed, "%.4f", "sqrt(gd)");
            readoutRow("initial speed v0", d.initialSpeed, std::nan(""), "%.4f", "sqrt(gd)");
            readoutRow("rolling from t", d.rollingTime, std::nan(""), "%.3f", "sqrt(d/g)");
            ImGui::EndTable();
        }
        ImGui::TextDisabled("analytic: angular momentum about the contact point is conserved, so a disk (I = m r^2/2) "
                            "thrown without spin rolls at 2/3 v0 (rollingSpeed); the disk rolls once v = -omega r");
    } else {
        if (table("pile", "at the start")) {
            readoutRow("top height", d.height, d.initialHeight, "%.4f", "d");
            if (!std::isnan(d.initialWidth)) readoutRow("base width", d.width, d.initialWidth, "%.4f", "d");
            readoutRow("kinetic energy", d.kineticEnergy, std::nan(""), "%.3g", "m̄ g d");
            ImGui::EndTable();
        }
        if (!std::isnan(d.initialWidth))
            ImGui::Text("spread by %.4f d, sunk by %.4f d since the start", d.width - d.initialWidth, d.initialHeight - d.height);
        ImGui::TextDisabled("under regularized Coulomb friction a contact creeps at "
                            "F_t / gamma_t, so a pile spreads; the tangential spring holds it (MODEL.md, Known limits)");
    }
    ImGui::PopTextWrapPos();
    ImGui::EndChild();
}

void plotsPanel(UiState& ui, const app::SimFrame& frame, ImVec2 size) {
    if (frame.demo.kind != app::DemoKind::none) {
        demoPlots(ui, frame, size);
        return;
    }
    const auto& h = frame.history;
    const float half = (size.x - ImGui::GetStyle().ItemSpacing.x) / 2;
    const bool saving = std::exchange(ui.savePlots, false);
    using Style = PlotSeries::Style;
    PlotSeries vsTime[] = {{"lift F_L", h.time.data(), h.lift.data(), h.size(), kLiftColor},
                           {"drag F_D", h.time.data(), h.drag.data(), h.size(), kDragColor}};
    PlotOptions timeOptions{"Forces on the plow", "time t [sqrt(d/g)]", "F [m̄ g]"};
    timeOptions.backgrounds = &ui.plotBackgrounds;
    if (saving) savePlot(ui, "forces", timeOptions, vsTime);
    plot("##time", ImVec2(half, size.y), timeOptions, vsTime);
    ImGui::SameLine();
    ImGui::BeginGroup();
    // One steady analysis per frame, by the library summary.json uses: the window per setting, block errors.
    const double g = frame.status.scene.domain.gravity;
    const HistoryAnalysis analysis = analyzeHistory({h.time, h.lift, h.drag, h.plowedMass, h.atDepth, h.setting, h.settingAngle,
                                                     h.settingLapTime},
                                                    g);
    const auto& steady = analysis.steady;
    const char* tabs[] = {"vs plowed mass", "mu_eff", "spectrum", "blade height"};
    for (int t = 0; t < 4; ++t) {
        if (t) ImGui::SameLine();
        if (ImGui::RadioButton(tabs[t], ui.plotTab == t)) ui.plotTab = t;
    }
    ImGui::SameLine();
    savePlotsButton(ui);
    const ImVec2 plotSize(half, size.y - ImGui::GetFrameHeightWithSpacing());
    if (ui.plotTab == 0) {
        // The paper's Figs. 6 and 7 from the settings visited: one steady point (block average over the
        // setting's steady window, with its block error) per setting, a line per angle of attack, and the
        // current setting's samples behind them (steady ones brighter).
        const auto& points = analysis.points;
        const auto groups = groupByAngle(points);
        const std::int32_t current = h.setting.empty() ? -1 : h.setting.back();
        std::vector<double> nowMass, nowLift, nowDrag, steadyMass, steadyLift, steadyDrag;
        for (std::size_t i = 0; i < h.size(); ++i) {
            if (h.setting[i] != current || !h.atDepth[i] || !(h.plowedMass[i] > 0)) continue;
            auto& m = steady[i] ? steadyMass : nowMass;
            auto& l = steady[i] ? steadyLift : nowLift;
            auto& d = steady[i] ? steadyDrag : nowDrag;
            m.push_back(h.plowedMass[i]), l.push_back(h.lift[i]), d.push_back(h.drag[i]);
        }
        // Samples outside the steady window faint, inside it in the full colour (the points bigger).
        constexpr ImU32 kLiftFaint = IM_COL32(90, 170, 255, 90), kDragFaint = IM_COL32(255, 150, 60, 90);
        constexpr ImU32 kLiftSteady = kLiftColor, kDragSteady = kDragColor;
        // Per group: the points' means and errors (kept alive for the plot call).
        struct GroupData {
            std::vector<double> mass, massError, lift, liftError, drag, dragError;
        };
        std::vector<GroupData> data(groups.size());
        std::vector<PlotSeries> series = {
            {"lift, this setting (not steady)", nowMass.data(), nowLift.data(), nowMass.size(), kLiftFaint, Style::points, 1.0f},
            {"drag, this setting (not steady)", nowMass.data(), nowDrag.data(), nowMass.size(), kDragFaint, Style::points, 1.0f},
            {"lift, steady samples", steadyMass.data(), steadyLift.data(), steadyMass.size(), kLiftSteady, Style::points, 1.0f},
            {"drag, steady samples", steadyMass.data(), steadyDrag.data(), steadyMass.size(), kDragSteady, Style::points, 1.0f}};
        std::vector<PlotLine> lines;
        char label[96];
        for (std::size_t k = 0; k < groups.size(); ++k) {
            const auto& group = groups[k];
            auto& d = data[k];
            for (std::size_t i : group.points) {
                const auto& p = points[i];
                d.mass.push_back(p.mass.mean), d.massError.push_back(p.mass.error);
                d.lift.push_back(p.lift.mean), d.liftError.push_back(p.lift.error);
                d.drag.push_back(p.drag.mean), d.dragError.push_back(p.drag.error);
            }
            // Groups differ in marker size; the angle is in the legend.
            const float pointSize = 3.0f + static_cast<float>(k % 3);
            std::snprintf(label, sizeof label, "lift, alpha %.0f", group.angle);
            PlotSeries lift{label, d.mass.data(), d.lift.data(), d.mass.size(), kLiftColor, Style::points, pointSize};
            lift.xError = d.massError.data(), lift.yError = d.liftError.data();
            std::snprintf(label, sizeof label, "drag, alpha %.0f", group.angle);
            PlotSeries drag{label, d.mass.data(), d.drag.data(), d.mass.size(), kDragColor, Style::points, pointSize};
            drag.xError = d.massError.data(), drag.yError = d.dragError.data();
            series.push_back(lift), series.push_back(drag);
            if (group.lift.valid) {
                std::snprintf(label, sizeof label, "alpha %.0f: F_L = %.3f M %+.1f", group.angle, group.lift.slope, group.lift.intercept);
                lines.push_back({label, group.lift.slope, group.lift.intercept, group.lift.xLow, group.lift.xHigh,
                                 IM_COL32(160, 210, 255, 255)});
            }
            if (group.drag.valid) {
                std::snprintf(label, sizeof label, "alpha %.0f: F_D = %.3f M %+.1f", group.angle, group.drag.slope, group.drag.intercept);
                lines.push_back({label, group.drag.slope, group.drag.intercept, group.drag.xLow, group.drag.xHigh,
                                 IM_COL32(255, 200, 140, 255)});
            }
        }
        std::size_t fitted = 0;
        for (const auto& group : groups) fitted += group.points.size() >= 2 ? 1 : 0;
        char title[128];
        std::snprintf(title, sizeof title, "Figs. 6-7: %zu steady setting%s%s", points.size(), points.size() == 1 ? "" : "s",
                      fitted == 0 ? "; vary depth/speed for a line" : "");  // short: the title is not wrapped
        PlotOptions options{title, "plowed mass M [m̄] (area method)", "F [m̄ g]"};
        options.backgrounds = &ui.plotBackgrounds;
        if (saving) savePlot(ui, "forces-vs-mass", options, series, lines);
        plot("##mass", plotSize, options, series, lines);
    } else if (ui.plotTab == 1) {
        // Two named estimators: the slope through the origin over the steady samples (the line), and the
        // ratio of means with its block error per steady setting (summary.json's number).
        std::vector<double> load, drag;
        for (std::size_t i = 0; i < h.size(); ++i)
            if (steady[i] && h.plowedMass[i] > 0) load.push_back(h.lift[i] + h.plowedMass[i] * g), drag.push_back(h.drag[i]);
        PlotSeries series[] = {{"steady samples", load.data(), drag.data(), load.size(), kDragColor, Style::points, 1.5f}};
        std::vector<PlotLine> lines;
        const auto fit = frictionThroughOrigin(load, drag);
        if (fit.valid) {
            char label[96];
            std::snprintf(label, sizeof label, "through the origin: mu_eff = %.3f +- %.3f", fit.value, fit.error);
            double high = 0;
            for (double v : load) high = std::max(high, v);
            lines.push_back({label, fit.value, 0, 0, high, kFitColor});
        }
        char title[128] = "Drag vs lift + M g";
        if (!analysis.points.empty()) {
            const auto& last = analysis.points.back().friction;
            std::snprintf(title, sizeof title, "Drag vs lift + M g; ratio of means %.3f +- %.3f (last steady setting)", last.value,
                          last.error);
        }
        PlotOptions options{title, "F_L + M g [m̄ g]", "F_D [m̄ g]"};
        options.backgrounds = &ui.plotBackgrounds;
        options.includeZeroY = true;
        if (saving) savePlot(ui, "mu-eff", options, series, lines);
        plot("##mu", plotSize, options, series, lines);
    } else if (ui.plotTab == 3) {
        // The blade's tip height against time (the oscillating plow's sine, the free blade's bounces).
        PlotSeries series[] = {{"tip height", h.time.data(), h.bladeHeight.data(), h.size(), kLiftColor}};
        PlotOptions options{"Blade height", "time t [sqrt(d/g)]", "tip height y [d]"};
        options.backgrounds = &ui.plotBackgrounds;
        if (saving) savePlot(ui, "blade-height", options, series);
        plot("##blade", plotSize, options, series);
    } else {
        updateSpectrum(ui, frame, steady);
        PlotSeries series[] = {{"lift", ui.spectrumFrequency.data(), ui.spectrumLift.data(), ui.spectrumFrequency.size(), kLiftColor},
                               {"drag", ui.spectrumFrequency.data(), ui.spectrumDrag.data(), ui.spectrumFrequency.size(), kDragColor}};
        PlotOptions options{"Power spectrum (Welch, steady samples)", "frequency f [sqrt(g/d)]", "PSD"};
        options.backgrounds = &ui.plotBackgrounds;
        options.logX = options.logY = true;
        if (saving) savePlot(ui, "spectrum", options, series);
        plot("##psd", plotSize, options, series);
    }
    ImGui::EndGroup();
}

/// " (about 12 s left)" for a preparation, "" until an estimate exists.
std::string timeLeft(const app::SimStatus& st) { return timeLeftText(st.preparationSecondsLeft); }

/// The status bar's words: preparation's own progress, or the run's readouts.
std::string statusText(const app::SimFrame& frame, double uiFramesPerSecond) {
    const auto& st = frame.status;
    char text[512];
    if (st.phase == app::SimPhase::preparing) {  // the readouts of a run mean nothing yet
        std::snprintf(text, sizeof text, "preparing the bed | %.0f %%%s | %.0f frames/s", 100 * st.progress, timeLeft(st).c_str(),
                      uiFramesPerSecond);
        return text;
    }
    const auto& o = frame.observables;
    const double relative = st.energyScale > 0 ? o.energyResidual / st.energyScale : 0.0;
    std::snprintf(text, sizeof text,
                  "%s | %.0f frames/s | %.0f steps/s | %.2e particle-steps/s | t = %.2f | dt/tau = %.4f | energy residual %.2e "
                  "(%.1e of W_i) | %d grains",
                  phaseName(st.phase), uiFramesPerSecond, st.stepsPerSecond, st.particleStepsPerSecond, frame.snapshot.time,
                  st.tau > 0 ? st.timeStep / st.tau : 0.0, o.energyResidual, relative, st.grainCount);
    std::string line = text;
    if (st.scene.numerics.activity == ActivityMode::adaptive) {  // adaptive activity: what is integrated
        std::snprintf(text, sizeof text, " | %.1f %% awake", 100 * o.awakeFraction);
        line += text;
    }
    return line;
}

/// "REC N" while recording (where the eye goes, with the frame count); "" otherwise.
std::string recordMark(const app::SimStatus& st) { return st.recording ? "REC " + std::to_string(st.recordedFrames) : std::string(); }

/// The status bar's height for a window width: its words wrap instead of running off the edge.
float statusBarHeight(const app::SimFrame& frame, double uiFramesPerSecond, float width) {
    const ImGuiStyle& style = ImGui::GetStyle();
    const std::string mark = recordMark(frame.status);
    float wrap = width - 2 * style.WindowPadding.x;
    if (!mark.empty()) wrap -= ImGui::CalcTextSize(mark.c_str()).x + style.ItemSpacing.x;
    if (frame.status.phase == app::SimPhase::preparing) wrap -= 200 + style.ItemSpacing.x;  // the progress bar
    const float text = ImGui::CalcTextSize(statusText(frame, uiFramesPerSecond).c_str(), nullptr, false, std::max(50.f, wrap)).y;
    return std::max(text, ImGui::GetFrameHeight()) + 2 * style.WindowPadding.y;
}

void statusBar(const app::SimFrame& frame, double uiFramesPerSecond) {
    const auto& st = frame.status;
    if (const std::string mark = recordMark(st); !mark.empty()) {
        ImGui::TextColored(ImVec4(1, 0.3f, 0.3f, 1), "%s", mark.c_str());
        ImGui::SameLine();
    }
    if (st.phase == app::SimPhase::preparing) {
        ImGui::ProgressBar(static_cast<float>(st.progress), ImVec2(200, 0));
        ImGui::SameLine();
    }
    ImGui::PushTextWrapPos(0.0f);  // wrap at the window's edge
    ImGui::TextUnformatted(statusText(frame, uiFramesPerSecond).c_str());
    ImGui::PopTextWrapPos();
}

/// The keys and mouse actions, as MuJoCo's simulate and Box2D's samples list theirs.
constexpr const char* kHelpRows[][2] = {
    {"Space", "run / pause"},
    {"S", "one step (held: repeats)"},
    {"R", "reset to the prepared bed; during a preparation: cancel it"},
    {"F", "back to the plow (follow it, zoom 1)"},
    {"F1 or ?", "this help"},
    {"drag on the scene", "pan"},
    {"wheel on the scene", "zoom about the cursor"},
    {"drop a .toml file on the window", "load that scene"},
    {"drag a slider", "change it live"},
    {"Ctrl+click / double-click a slider", "type a value; it applies on Enter or when you click elsewhere"},
    {"Esc (typing)", "leave the field without applying"},
};

/// The help overlay: a window centred on the display, closed with its button, F1 or ?.
void helpOverlay(UiState& ui) {
    if (!ui.showHelp) return;
    const ImVec2 display = ImGui::GetIO().DisplaySize;
    ImGui::SetNextWindowPos(ImVec2(display.x / 2, display.y / 2), ImGuiCond_Always, ImVec2(0.5f, 0.5f));
    ImGui::SetNextWindowBgAlpha(0.95f);
    ImGui::Begin("Help: keys and mouse", &ui.showHelp, ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoCollapse |
                                                             ImGuiWindowFlags_NoSavedSettings);
    if (ImGui::BeginTable("keys", 2, ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV)) {
        for (const auto& row : kHelpRows) {
            ImGui::TableNextRow();
            ImGui::TableSetColumnIndex(0);
            ImGui::TextUnformatted(row[0]);
            ImGui::TableSetColumnIndex(1);
            ImGui::TextUnformatted(row[1]);
        }
        ImGui::EndTable();
    }
    ImGui::TextDisabled("keys act when no text field has the keyboard");
    ImGui::End();
}

/// Writes the window's back buffer as a PNG (top row first).
bool saveWindowPng(const std::string& path, int width, int height) {
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(width) * height * 4);
    gl::PixelStorei(GL_PACK_ALIGNMENT, 1);
    gl::ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(width) * height * 3);
    headless::rgbaBottomUpToRgb(rgba.data(), width, height, rgb.data());
    try {
        plot::writePng(path, width, height, 3, rgb.data());
        return true;
    } catch (const plot::PlotError&) {
        return false;
    }
}

void* getProcAddress(const char* name) { return SDL_GL_GetProcAddress(name); }

/// Dear ImGui's default font (ProggyClean: ASCII and Latin-1) and one glyph more, U+0304, the combining
/// macron, drawn as a bar over the letter before it (no advance): "m̄", the mean grain mass (MODEL.md's
/// unit, also in the scene schema's units the tooltips show), then reads as m̄ and not as metres "m".
void addDefaultFontWithMacron() {
    ImGuiIO& io = ImGui::GetIO();
    ImFont* font = io.Fonts->AddFontDefault();
    // ProggyClean at 13 px: letters 7 px apart, the x-height from row 5; the bar spans an "m" on row 3.
    const int bar = io.Fonts->AddCustomRectFontGlyph(font, 0x0304, 5, 1, 0.0f, ImVec2(-6.0f, 3.0f));
    unsigned char* pixels = nullptr;
    int width = 0, height = 0;
    io.Fonts->GetTexDataAsRGBA32(&pixels, &width, &height);  // builds the atlas; the backend uploads it later
    if (const ImFontAtlasCustomRect* rect = io.Fonts->GetCustomRectByIndex(bar); rect && rect->IsPacked())
        for (int y = 0; y < rect->Height; ++y)
            for (int x = 0; x < rect->Width; ++x)
                reinterpret_cast<ImU32*>(pixels)[(rect->Y + y) * width + rect->X + x] = IM_COL32_WHITE;
}

/// CPU time of the calling thread (seconds): what the UI costs, apart from Mesa's raster threads.
double threadCpuSeconds() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// Starts SDL's video; false (and why) without a real display. SDL falls back to its "offscreen" or
/// "dummy" driver when there is none: those count as no display unless SDL_VIDEODRIVER asks for them.
bool startVideo(std::string& why) {
    if (SDL_Init(SDL_INIT_VIDEO) != 0) {
        why = SDL_GetError();
        return false;
    }
    const char* driver = SDL_GetCurrentVideoDriver();
    const std::string name = driver ? driver : "";
    if ((name == "offscreen" || name == "dummy") && !std::getenv("SDL_VIDEODRIVER")) {
        why = "no X11 or Wayland display (DISPLAY and WAYLAND_DISPLAY unset)";
        SDL_Quit();
        return false;
    }
    return true;
}

#if defined(__SANITIZE_ADDRESS__)
/// Under AddressSanitizer only: marks the GL driver SDL loaded (Mesa's dri/*_dri.so; swrast_dri.so under
/// Xvfb) as never unloaded. The driver keeps two 56-byte blocks to the end that only its own data points
/// at; SDL_Quit unloads it, so at exit LeakSanitizer finds the blocks unreachable, held by an
/// "<unknown module>" that no suppression can name. Kept loaded, its data still points at them and they
/// are not leaks (measured: the GUI tests pass under the asan preset with no suppression for the driver).
void keepGlDriverLoaded() {
    dl_iterate_phdr(
        [](dl_phdr_info* info, size_t, void*) {
            const std::string name = info->dlpi_name ? info->dlpi_name : "";
            if (name.find("/dri/") != std::string::npos) dlopen(name.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
            return 0;
        },
        nullptr);
}
#else
void keepGlDriverLoaded() {}
#endif

/// The window: SDL's video, an SDL window with an OpenGL 3.3 core context, and Dear ImGui with its
/// SDL2 and OpenGL3 backends. The constructor sets them up in the order of the Dear ImGui examples
/// (example_sdl_opengl3/main.cpp: SDL, GL attributes, window, context, swap interval, ImGui context,
/// style, backends); the destructor tears them down in reverse. Knows nothing of furrow.
class Window {
public:
    /// Throws NoDisplayError without a display or an OpenGL 3.3 core context. vsync: wait for the
    /// display's refresh at each present.
    Window(const std::string& title, int width, int height, bool vsync) {
        if (std::string why; !startVideo(why)) throw NoDisplayError(why);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_PROFILE_MASK, SDL_GL_CONTEXT_PROFILE_CORE);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 3);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_FLAGS, SDL_GL_CONTEXT_FORWARD_COMPATIBLE_FLAG);
        SDL_GL_SetAttribute(SDL_GL_DOUBLEBUFFER, 1);
        SDL_GL_SetAttribute(SDL_GL_DEPTH_SIZE, 0);
        window_ = SDL_CreateWindow(title.c_str(), SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED, width, height,
                                   SDL_WINDOW_OPENGL | SDL_WINDOW_RESIZABLE | SDL_WINDOW_ALLOW_HIGHDPI);
        if (!window_) fail("no window: ");
        context_ = SDL_GL_CreateContext(window_);
        if (!context_) fail("no OpenGL 3.3 core context: ");
        keepGlDriverLoaded();
        SDL_GL_MakeCurrent(window_, context_);
        SDL_GL_SetSwapInterval(vsync ? 1 : 0);

        IMGUI_CHECKVERSION();
        ImGui::CreateContext();
        ImGui::GetIO().IniFilename = nullptr;
        addDefaultFontWithMacron();
        ImGui::StyleColorsDark();
        ImGui_ImplSDL2_InitForOpenGL(window_, context_);
        ImGui_ImplOpenGL3_Init("#version 330 core");
        imgui_ = true;
    }
    ~Window() { release(); }
    Window(const Window&) = delete;
    Window& operator=(const Window&) = delete;

    /// Hands the pending events to ImGui; false once the window was asked to close.
    bool pollEvents() {
        bool open = true;
        SDL_Event event;
        while (SDL_PollEvent(&event)) {
            ImGui_ImplSDL2_ProcessEvent(&event);
            if (event.type == SDL_QUIT) open = false;
            if (event.type == SDL_DROPFILE && event.drop.file) {  // a file dropped on the window
                dropped_.emplace_back(event.drop.file);
                SDL_free(event.drop.file);
            }
            if (event.type == SDL_WINDOWEVENT && event.window.event == SDL_WINDOWEVENT_CLOSE &&
                event.window.windowID == SDL_GetWindowID(window_))
                open = false;
        }
        return open;
    }
    /// The files dropped on the window since the last call (paths), oldest first.
    std::vector<std::string> takeDroppedFiles() { return std::exchange(dropped_, {}); }
    /// Starts an ImGui frame (backends first, as the examples do).
    void newFrame() {
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplSDL2_NewFrame();
        ImGui::NewFrame();
    }
    /// The framebuffer's size (pixels; larger than the window's on a high-DPI display).
    void drawableSize(int& width, int& height) const { SDL_GL_GetDrawableSize(window_, &width, &height); }
    /// Draws ImGui's draw data (after ImGui::Render) over what GL drew before.
    void drawImGui() { ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData()); }
    /// Shows the back buffer.
    void present() { SDL_GL_SwapWindow(window_); }

private:
    [[noreturn]] void fail(const char* what) {
        const std::string why = what + std::string(SDL_GetError());
        release();
        throw NoDisplayError(why);
    }
    void release() {
        if (imgui_) {
            ImGui_ImplOpenGL3_Shutdown();
            ImGui_ImplSDL2_Shutdown();
            ImGui::DestroyContext();
            imgui_ = false;
        }
        if (context_) SDL_GL_DeleteContext(context_), context_ = nullptr;
        if (window_) SDL_DestroyWindow(window_), window_ = nullptr;
        SDL_Quit();
    }

    SDL_Window* window_ = nullptr;
    SDL_GLContext context_ = nullptr;
    bool imgui_ = false;
    std::vector<std::string> dropped_;
};

/// Where the scene goes in this frame: the picture (none before the first frame) and its rectangle.
struct SceneDraw {
    std::optional<render::RenderSnapshot> snapshot;
    ImVec2 origin;             ///< top-left corner (ImGui units)
    int pixelW = 0, pixelH = 0;
};

/// The app: the window, the renderer, the simulation worker and the UI state. frame() is one turn of
/// the Dear ImGui examples' main loop: events, a new frame, the panels, render, present.
class GuiApp {
public:
    explicit GuiApp(const GuiOptions& options)
        : options_(options),
          window_("furrow — " + options.sceneSource, options.width, options.height, options.frames == 0 && options.untilTime == 0),
          renderer_(getProcAddress),
          softwareGl_(isSoftwareGl(renderer_.glDescription())),
          maxFramesPerSecond_(options.maxFramesPerSecond > 0 ? options.maxFramesPerSecond
                                                             : (softwareGl_ ? kSoftwareFrameCap : kHardwareFrameCap)),
          worker_(workerSettings(options)) {
        // The panels' backgrounds come from the window clear (a tile clear in llvmpipe), not from ImGui's
        // blended full-panel rectangles: the same picture, a full window of fill less per frame.
        ImGuiStyle& style = ImGui::GetStyle();
        panelBackground_ = style.Colors[ImGuiCol_WindowBg];
        style.Colors[ImGuiCol_WindowBg].w = 0;
        style.WindowRounding = 0;
        // Software GL (Mesa llvmpipe) pays per vertex: no anti-aliased fill fringes (lines keep theirs).
        style.AntiAliasedFill = false;
        // On a software renderer the window is drawn on the CPU: while it draws, the simulation runs each
        // stage on one thread and leaves the other cores to Mesa (SimWorker::setUiDrawing); two threads
        // sharing their cores with the rasterizer would wait on each other at every stage (bench/RESULTS.md).
        ui_.shareCores = softwareGl_;
        ui_.view.request = options.view;
        ui_.sceneSource = options.sceneSource;
        ui_.showHelp = options.showHelp;
        sentView_ = options.view;
    }

    /// One frame; false when the app should close (the window closed, a signal, --frames or
    /// --until-time reached, or --record refused).
    bool frame() {
        const auto frameStart = Clock::now();
        if (ui_.shareCores) worker_.setUiDrawing(true);
        const bool open = window_.pollEvents();
        if (!open || (options_.stopRequested && *options_.stopRequested)) return false;  // SIGINT / SIGTERM
        // A scene file dropped on the window loads as the Scenes panel's Load does (the last one wins).
        for (const std::string& path : window_.takeDroppedFiles()) {
            std::snprintf(ui_.scenePath, sizeof ui_.scenePath, "%s", path.c_str());
            loadScenePath(ui_, worker_, path);
        }
        worker_.fetch();
        const app::SimFrame& frame = worker_.frame();
        reportFailure(frame);
        if (!ui_.initialised && frame.sequence > 0 && frame.status.phase != app::SimPhase::preparing) {
            syncFromWorker(ui_, frame);
            if (!startRequestedRecording()) return false;
        }

        window_.newFrame();
        const SceneDraw scene = layOut(frame);
        handleKeys(frame);
        sendViewChanges();
        ImGui::Render();
        int drawableW = 0, drawableH = 0;
        window_.drawableSize(drawableW, drawableH);
        draw(scene, drawableW, drawableH);

        bool last = countFrame(frame);
        if (last && !options_.savePlotsFolder.empty() && !plotsRequested_) {
            // --save-plots: the plots are written while they are drawn, so ask for them and draw one frame more.
            plotsRequested_ = true;
            ui_.plotsFolder = options_.savePlotsFolder;
            ui_.savePlots = true;
            last = false;
        }
        if (last && plotsRequested_ && ui_.notice.rfind("saved plots", 0) != 0) {
            std::fprintf(stderr, "furrow: --save-plots: %s\n", ui_.notice.c_str());
            exitCode_ = 3;
        }
        saveScreenshots(last, drawableW, drawableH);
        window_.present();
        if (ui_.shareCores) worker_.setUiDrawing(false);  // the cap's sleep leaves all cores to the simulation
        measureFrameRate();
        capFrameRate(frameStart);
        return !last;
    }

    /// Prints the --frames / --until-time report, stops the worker (finishing a recording); returns the exit code.
    int finish() {
        if (testing() && framesAfterStart_ > 0) printReport();
        worker_.stop();  // finishes a recording
        worker_.fetch();
        if (testing() && !worker_.frame().status.recordMessage.empty())
            std::printf("furrow gui: %s\n", worker_.frame().status.recordMessage.c_str());
        return exitCode_;
    }

private:
    /// --frames or --until-time: a run that closes by itself and reports.
    bool testing() const { return options_.frames > 0 || options_.untilTime > 0; }

    static bool isSoftwareGl(const std::string& glName) {
        return glName.find("llvmpipe") != std::string::npos || glName.find("softpipe") != std::string::npos;
    }

    static app::SimWorkerSettings workerSettings(const GuiOptions& options) {
        app::SimWorkerSettings settings;
        settings.scene = options.scene.params;
        settings.bed = options.bed;
        settings.threads = options.threads;  // the scene's (or -j)
        settings.startPaused = options.startPaused;
        settings.demosOpenPaused = !(options.frames > 0 || options.untilTime > 0);  // a test run must run
        settings.sampleInterval = options.scene.run.sampleInterval;
        settings.view = options.view;
        return settings;
    }

    /// A stop (a blow-up, a refused scene, a cancelled preparation) is printed to the terminal too, once.
    void reportFailure(const app::SimFrame& frame) {
        if (frame.status.phase != app::SimPhase::failed) {
            reported_.clear();
            return;
        }
        if (frame.status.message.empty() || frame.status.message == reported_) return;
        reported_ = frame.status.message;
        std::fprintf(stderr, "furrow gui: %s\n", reported_.c_str());
    }

    /// --record: starts recording at the first frame; false (exit code 3) if it cannot.
    bool startRequestedRecording() {
        if (options_.recordFolder.empty() || recordRequested_) return true;
        recordRequested_ = true;
        std::snprintf(ui_.recordFolder, sizeof ui_.recordFolder, "%s", options_.recordFolder.c_str());
        startRecording(ui_, worker_);
        if (ui_.notice.empty()) return true;
        std::fprintf(stderr, "furrow: %s\n", ui_.notice.c_str());
        exitCode_ = 3;
        return false;
    }

    /// The panels: controls on the left, the scene on the top right, the plots below it, the status bar.
    SceneDraw layOut(const app::SimFrame& frame) {
        ImGuiIO& io = ImGui::GetIO();
        const ImVec2 display = io.DisplaySize;
        // The controls panel: 30 % of the window (at most 360 px) at first, then as wide as its right edge is
        // dragged (between 240 px and 60 % of the window).
        if (panelWidth_ <= 0) panelWidth_ = std::min(360.f, display.x * 0.3f);
        float panelWidth = std::clamp(panelWidth_, std::min(240.f, display.x * 0.3f), display.x * 0.6f);
        const float statusHeight = statusBarHeight(frame, framesPerSecond_, display.x);
        const float plotsHeight = std::max(200.f, (display.y - statusHeight) * 0.36f);
        const ImGuiWindowFlags fixed = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse |
                                       ImGuiWindowFlags_NoSavedSettings;

        // Controls: resizable by their right edge only (the constraints hold the height to the window's).
        ImGui::SetNextWindowPos(ImVec2(0, 0));
        ImGui::SetNextWindowSize(ImVec2(panelWidth, display.y - statusHeight), ImGuiCond_Appearing);
        ImGui::SetNextWindowSizeConstraints(ImVec2(std::min(240.f, display.x * 0.3f), display.y - statusHeight),
                                            ImVec2(display.x * 0.6f, display.y - statusHeight));
        ImGui::Begin("furrow", nullptr, fixed & ~ImGuiWindowFlags_NoResize);
        panelWidth = panelWidth_ = ImGui::GetWindowWidth();  // as the user left it
        ImGui::PushTextWrapPos(0.0f);  // every hint and readout wraps at the panel's edge, none is cut
        ImGui::PushItemWidth(-(ImGui::CalcTextSize("lowering speed").x + ImGui::GetStyle().ItemInnerSpacing.x));
        if (ImGui::SmallButton("? help (F1)")) ui_.showHelp = !ui_.showHelp;
        ImGui::TextWrapped("%s", ui_.sceneSource.c_str());
        if (ImGui::CollapsingHeader("Plow", ImGuiTreeNodeFlags_DefaultOpen)) {
            if (frame.status.scene.plow.enabled) plowPanel(ui_, worker_, frame);
            else ImGui::TextDisabled("this scene has no plow (a teaching demo; Scenes loads another)");
        }
        if (ImGui::CollapsingHeader("Numerics", ImGuiTreeNodeFlags_DefaultOpen)) numericsPanel(ui_, worker_, frame);
        if (ImGui::CollapsingHeader("View", ImGuiTreeNodeFlags_DefaultOpen)) viewPanel(ui_, frame);
        if (ImGui::CollapsingHeader("Material")) materialPanel(ui_, worker_, frame);
        if (ImGui::CollapsingHeader("Scenes", ImGuiTreeNodeFlags_DefaultOpen)) scenesPanel(ui_, worker_, frame);
        if (ImGui::CollapsingHeader("Record", options_.recordFolder.empty() ? 0 : ImGuiTreeNodeFlags_DefaultOpen))
            recordPanel(ui_, worker_, frame);
        if (!ui_.notice.empty()) ImGui::TextWrapped("%s", ui_.notice.c_str());
        ImGui::PopItemWidth();
        ImGui::PopTextWrapPos();
        ImGui::End();

        // The scene.
        const ImVec2 scenePos(panelWidth, 0);
        const ImVec2 sceneSize(display.x - panelWidth, display.y - statusHeight - plotsHeight);
        ImGui::SetNextWindowPos(scenePos);
        ImGui::SetNextWindowSize(sceneSize);
        ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(0, 0));
        ImGui::Begin("scene", nullptr, fixed | ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoScrollbar |
                                           ImGuiWindowFlags_NoScrollWithMouse |
                                           (frame.snapshot.grainX.empty() ? 0 : ImGuiWindowFlags_NoBackground));
        const SceneDraw scene = sceneView(frame);
        ImGui::End();
        ImGui::PopStyleVar();

        // Plots.
        ImGui::SetNextWindowPos(ImVec2(panelWidth, display.y - statusHeight - plotsHeight));
        ImGui::SetNextWindowSize(ImVec2(display.x - panelWidth, plotsHeight));
        ImGui::Begin("plots", nullptr, fixed | ImGuiWindowFlags_NoTitleBar);
        plotsPanel(ui_, frame, ImGui::GetContentRegionAvail());
        ImGui::End();

        // Status bar.
        ImGui::SetNextWindowPos(ImVec2(0, display.y - statusHeight));
        ImGui::SetNextWindowSize(ImVec2(display.x, statusHeight));
        ImGui::Begin("status", nullptr, fixed | ImGuiWindowFlags_NoTitleBar);
        statusBar(frame, framesPerSecond_);
        ImGui::End();
        helpOverlay(ui_);
        return scene;
    }

    /// Inside the scene window: the UI's camera over the worker's picture (drawn after ImGui::Render,
    /// below the panels), pan with a drag and zoom with the wheel; the preparation's progress before.
    SceneDraw sceneView(const app::SimFrame& frame) {
        ImGuiIO& io = ImGui::GetIO();
        SceneDraw scene;
        const ImVec2 imageSize = ImGui::GetContentRegionAvail();
        scene.origin = ImGui::GetCursorScreenPos();
        const ImVec2 scale = io.DisplayFramebufferScale;
        scene.pixelW = std::max(16, static_cast<int>(imageSize.x * scale.x));
        scene.pixelH = std::max(16, static_cast<int>(imageSize.y * scale.y));
        ui_.view.request.aspect = static_cast<double>(scene.pixelW) / scene.pixelH;
        if (frame.sequence == 0 || frame.snapshot.grainX.empty()) {
            ImGui::SetCursorPos(ImVec2(20, 20));
            ImGui::PushTextWrapPos(ImGui::GetWindowContentRegionMax().x - 20);
            const auto& st = frame.status;
            if (st.phase == app::SimPhase::preparing)
                ImGui::TextWrapped("preparing the bed: %.0f %%%s\n%s", 100 * st.progress, timeLeft(st).c_str(), st.message.c_str());
            else
                ImGui::TextWrapped("%s: %s", phaseName(st.phase), st.message.c_str());
            ImGui::PopTextWrapPos();
            return scene;
        }
        scene.snapshot = frame.snapshot;
        auto& camera = scene.snapshot->camera;
        if (!ui_.view.follow) camera.centerX = ui_.view.fixedX, camera.centerY = ui_.view.fixedY;
        camera.width *= ui_.view.zoom;
        camera.centerX += ui_.view.panX;
        camera.centerY += ui_.view.panY;
        ImGui::InvisibleButton("scene view", imageSize);  // takes the mouse
        if (frame.demo.kind != app::DemoKind::none && frame.status.phase == app::SimPhase::paused) {
            ImGui::SetCursorPos(ImVec2(16, imageSize.y - 2 * ImGui::GetTextLineHeightWithSpacing()));
            ImGui::TextColored(ImVec4(0.6f, 0.9f, 1, 1), "paused: Space (or Run) starts the %s, in slow motion", app::demoTitle(frame.demo.kind));
        }
        if (!frame.status.message.empty()) {
            // The whole message (a blow-up, a refused value), wrapped, over the scene: the status bar
            // has room for one line only.
            ImGui::SetCursorPos(ImVec2(16, 28));
            ImGui::PushTextWrapPos(ImGui::GetWindowContentRegionMax().x - 16);
            ImGui::TextColored(ImVec4(1, 0.75f, 0.3f, 1), "%s", frame.status.message.c_str());
            ImGui::PopTextWrapPos();
        }
        // Pan with a drag, zoom with the wheel about the point under the cursor (it stays where it is).
        if (ImGui::IsItemHovered() || ImGui::IsItemActive()) {
            const double unitsPerPixel = camera.width / imageSize.x;
            if (ImGui::IsItemActive() && ImGui::IsMouseDragging(ImGuiMouseButton_Left)) {
                ui_.view.panX -= io.MouseDelta.x * unitsPerPixel;
                ui_.view.panY += io.MouseDelta.y * unitsPerPixel;
            }
            if (io.MouseWheel != 0) {
                const double zoom = std::clamp(ui_.view.zoom * std::pow(0.85, io.MouseWheel), 0.05, 20.0);
                const double newUnitsPerPixel = unitsPerPixel * zoom / ui_.view.zoom;
                const double dx = io.MousePos.x - (scene.origin.x + imageSize.x / 2);
                const double dy = io.MousePos.y - (scene.origin.y + imageSize.y / 2);
                ui_.view.panX += dx * (unitsPerPixel - newUnitsPerPixel);
                ui_.view.panY -= dy * (unitsPerPixel - newUnitsPerPixel);
                ui_.view.zoom = zoom;
            }
        }
        return scene;
    }

    /// Keys (when no text field has them): space runs or pauses, S steps once, R resets, F follows the plow.
    void handleKeys(const app::SimFrame& frame) {
        const ImGuiIO& io = ImGui::GetIO();
        if (io.WantTextInput) return;
        bool question = false;
        for (int k = 0; k < io.InputQueueCharacters.Size; ++k) question = question || io.InputQueueCharacters[k] == '?';
        if (question || ImGui::IsKeyPressed(SDL_SCANCODE_F1, false)) ui_.showHelp = !ui_.showHelp;
        if (frame.sequence == 0) return;
        if (ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Space), false))
            worker_.send(app::command::SetPaused{frame.status.phase != app::SimPhase::paused});
        if (ImGui::IsKeyPressed(SDL_SCANCODE_S, true)) worker_.send(app::command::Step{1});
        if (ImGui::IsKeyPressed(SDL_SCANCODE_R, false)) worker_.send(app::command::Reset{});
        if (ImGui::IsKeyPressed(SDL_SCANCODE_F, false)) ui_.view.zoom = 1, ui_.view.panX = ui_.view.panY = 0, ui_.view.follow = true;
    }

    /// View changes go to the worker (it builds the snapshot's colours, fields and camera).
    void sendViewChanges() {
        const auto& want = ui_.view.request;
        if (want.coloring != sentView_.coloring || want.field != sentView_.field || want.streamlines != sentView_.streamlines ||
            want.fieldLog != sentView_.fieldLog || want.fieldMap != sentView_.fieldMap || want.fieldLow != sentView_.fieldLow ||
            want.fieldHigh != sentView_.fieldHigh || want.streamlineSeeds != sentView_.streamlineSeeds ||
            std::fabs(want.aspect / sentView_.aspect - 1) > 1e-3) {
            worker_.send(app::command::SetView{want});
            sentView_ = want;
        }
    }

    /// The window clear (the panels' colour), the plot frames' backgrounds, the scene, then ImGui.
    void draw(const SceneDraw& scene, int drawableW, int drawableH) {
        const ImVec2 scale = ImGui::GetIO().DisplayFramebufferScale;
        const ImVec4 back = panelBackground_;
        gl::Viewport(0, 0, drawableW, drawableH);
        gl::ClearColor(back.x, back.y, back.z, 1);
        gl::Clear(GL_COLOR_BUFFER_BIT);
        // The plot frames' backgrounds, as ImGui would have blended them over the panel colour.
        gl::Enable(GL_SCISSOR_TEST);
        for (const FillRect& r : ui_.plotBackgrounds) {
            const int x0 = static_cast<int>(r.min.x * scale.x), x1 = static_cast<int>(r.max.x * scale.x);
            const int y0 = drawableH - static_cast<int>(r.max.y * scale.y), y1 = drawableH - static_cast<int>(r.min.y * scale.y);
            if (x1 <= x0 || y1 <= y0) continue;
            const float a = r.color.w;
            gl::Scissor(x0, y0, x1 - x0, y1 - y0);
            gl::ClearColor(r.color.x * a + back.x * (1 - a), r.color.y * a + back.y * (1 - a), r.color.z * a + back.z * (1 - a), 1);
            gl::Clear(GL_COLOR_BUFFER_BIT);
        }
        gl::Disable(GL_SCISSOR_TEST);
        ui_.plotBackgrounds.clear();
        if (scene.snapshot) {  // GL's rows count from the bottom
            const int x = static_cast<int>(scene.origin.x * scale.x);
            const int y = drawableH - static_cast<int>(scene.origin.y * scale.y) - scene.pixelH;
            renderer_.draw(*scene.snapshot, x, y, scene.pixelW, scene.pixelH);
        }
        window_.drawImGui();
    }

    /// Counts the frames once the plow is placed; true at the last one: --frames drawn, or the frame
    /// shows --until-time (or the simulation stopped before it: exit code 2).
    bool countFrame(const app::SimFrame& frame) {
        const bool started = frame.sequence > 0 && frame.status.phase != app::SimPhase::preparing;
        if (started && framesAfterStart_ == 0)
            startTime_ = Clock::now(), startStep_ = frame.snapshot.step, uiCpuStart_ = threadCpuSeconds();
        if (started) ++framesAfterStart_;
        if (options_.frames > 0 && framesAfterStart_ >= options_.frames) return true;
        if (options_.untilTime > 0 && started) {
            if (frame.snapshot.time >= options_.untilTime) return true;
            if (frame.status.phase == app::SimPhase::failed) {
                std::fprintf(stderr, "furrow: the simulation stopped at t = %.3f, before --until-time %g: %s\n",
                             frame.snapshot.time, options_.untilTime, frame.status.message.c_str());
                exitCode_ = 2;
                return true;
            }
        }
        return false;
    }

    /// The Record panel's "Save window", and --screenshot at the last frame (before the swap).
    void saveScreenshots(bool last, int drawableW, int drawableH) {
        if (ui_.notice == "screenshot pending") {
            ui_.notice = saveWindowPng(ui_.shotPath, drawableW, drawableH) ? std::string("saved ") + ui_.shotPath
                                                                            : std::string("could not write ") + ui_.shotPath;
        }
        if (last && !options_.screenshot.empty() && !saveWindowPng(options_.screenshot, drawableW, drawableH)) {
            std::fprintf(stderr, "furrow: could not write %s\n", options_.screenshot.c_str());
            exitCode_ = 3;
        }
    }

    void measureFrameRate() {
        ++fpsFrames_;
        const double elapsed = std::chrono::duration<double>(Clock::now() - fpsStart_).count();
        if (elapsed >= 0.5) {
            framesPerSecond_ = fpsFrames_ / elapsed;
            fpsFrames_ = 0;
            fpsStart_ = Clock::now();
        }
    }

    /// Leaves the cores to the simulation: no more than maxFramesPerSecond.
    void capFrameRate(Clock::time_point frameStart) const {
        const auto budget = std::chrono::duration<double>(1.0 / maxFramesPerSecond_);
        const auto spent = Clock::now() - frameStart;
        if (spent < budget) std::this_thread::sleep_for(budget - spent);
    }

    void printReport() {
        const auto& st = worker_.frame().status;
        const double wall = std::chrono::duration<double>(Clock::now() - startTime_).count();
        const double steps = static_cast<double>(worker_.frame().snapshot.step - startStep_);
        std::printf("furrow gui: %.0f steps in %.2f s with the window open: %.0f steps/s, %.3g particle-steps/s, %.1f frames/s\n",
                    steps, wall, steps / wall, steps * st.grainCount / wall, framesAfterStart_ / wall);
        std::printf("furrow gui: %d frames, %.1f frames/s, %.0f steps/s (%.3g particle-steps/s), t = %.2f\n", framesAfterStart_,
                    framesPerSecond_, st.stepsPerSecond, st.particleStepsPerSecond, worker_.frame().snapshot.time);
        std::printf("furrow gui: simulation %lld steps in %.2f s of stepping: %.3g particle-steps/s; UI thread %.1f ms CPU per frame\n",
                    static_cast<long long>(st.stepsTaken), st.stepSeconds,
                    st.stepSeconds > 0 ? st.stepsTaken * static_cast<double>(st.grainCount) / st.stepSeconds : 0.0,
                    1e3 * (threadCpuSeconds() - uiCpuStart_) / std::max(1, framesAfterStart_));
    }

    // Destroyed in reverse: the worker's thread first, then the renderer's GL objects, then the window.
    const GuiOptions& options_;
    Window window_;
    render::Renderer renderer_;
    const bool softwareGl_;
    const double maxFramesPerSecond_;
    app::SimWorker worker_;
    UiState ui_;
    ImVec4 panelBackground_;
    app::ViewRequest sentView_;
    int exitCode_ = 0;
    bool recordRequested_ = false;
    std::string reported_;  ///< the failure last printed to the terminal
    float panelWidth_ = 0;  ///< the controls panel's width (0: not laid out yet); its right edge resizes it
    // Frame rate and the --frames report.
    double framesPerSecond_ = 0;
    Clock::time_point fpsStart_ = Clock::now();
    int fpsFrames_ = 0;
    int framesAfterStart_ = 0;
    bool plotsRequested_ = false;  ///< --save-plots asked for at the last frame (drawn one frame later)
    Clock::time_point startTime_ = Clock::now();
    std::int64_t startStep_ = 0;
    double uiCpuStart_ = 0;  ///< the UI thread's CPU seconds when the plow was placed
};

}  // namespace

bool displayAvailable(std::string& why) {
    if (!startVideo(why)) return false;
    SDL_Quit();
    return true;
}

int runGui(const GuiOptions& options) {
    // Mesa's software rasterizer (llvmpipe) starts one raster thread per core by default; they would
    // take the simulation's cores. One is enough for the app's views (measured in bench/RESULTS.md).
    // Ignored by hardware drivers; a value set by the user wins.
    setenv("LP_NUM_THREADS", "1", 0);
    GuiApp app(options);
    while (app.frame()) {
    }
    return app.finish();
}

}  // namespace furrow::gui
