// furrow — the Record panel's recorder (see recording.h).
#include "recording.h"

#include <ctime>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "image_output.h"

namespace fs = std::filesystem;

namespace furrow::gui {

HeadlessRecorder::HeadlessRecorder(const RecorderSettings& settings) : settings_(settings) {
    if (!settings_.pngFrames && !settings_.movie)
        throw std::runtime_error("nothing to record: tick PNG frames, movie, or both");
    if (settings_.width < 16 || settings_.height < 16 || settings_.width > 8192 || settings_.height > 8192)
        throw std::runtime_error("recording size " + std::to_string(settings_.width) + "x" + std::to_string(settings_.height) +
                                 " is out of range: 16 to 8192 pixels a side");
    if (settings_.movie && (settings_.width % 2 || settings_.height % 2))
        throw std::runtime_error("a movie needs an even width and height (H.264, yuv420p)");
    std::error_code ec;
    const fs::path folder(settings_.folder.empty() ? defaultRecordingFolder() : settings_.folder);
    fs::create_directories(folder, ec);
    if (ec || !fs::is_directory(folder))
        throw std::runtime_error("cannot create the recording folder " + folder.string() + ": " + ec.message() +
                                 " (choose a folder you can write)");
    csv_ = std::fopen((folder / "frames.csv").c_str(), "w");
    if (!csv_) throw std::runtime_error("cannot write " + (folder / "frames.csv").string() + " (choose a folder you can write)");
    std::fprintf(csv_, "frame,step,time,plow_tip_x,plow_tip_y,camera_x,camera_y,camera_width,image_width,image_height\n");

    headless::FrameWorkerSettings frames;
    frames.coreSharingChanged = settings_.coreSharingChanged;
    frames.width = settings_.width;
    frames.height = settings_.height;
    if (settings_.pngFrames) frames.pngFolder = folder.string();
    if (settings_.movie) {
        frames.ffmpeg = headless::findFfmpeg("");
        if (frames.ffmpeg.empty()) {
            std::fclose(csv_);
            csv_ = nullptr;
            throw std::runtime_error("no ffmpeg on PATH for the movie (install ffmpeg, or record PNG frames only)");
        }
        frames.moviePath = (folder / "movie.mp4").string();
        frames.ffmpegLog = (folder / "ffmpeg.log").string();
        frames.movieFramesPerSecond = settings_.movieFramesPerSecond;
    }
    try {
        frames_ = std::make_unique<headless::FrameWorker>(frames);
    } catch (...) {
        std::fclose(csv_);
        csv_ = nullptr;
        throw;
    }
    destination_ = folder.string() + (settings_.pngFrames ? "/frame_*.png" : "") + (settings_.movie ? (settings_.pngFrames ? " and movie.mp4" : "/movie.mp4") : "");
}

HeadlessRecorder::~HeadlessRecorder() {
    try {
        finish();
    } catch (...) {
    }
}

void HeadlessRecorder::submit(render::RenderSnapshot snapshot, int index) {
    if (!frames_) throw std::runtime_error("the recording is finished");
    const auto& c = snapshot.camera;
    std::fprintf(csv_, "%d,%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%d\n", index, static_cast<long long>(snapshot.step), snapshot.time,
                 snapshot.plowTipX, snapshot.plowTipY, c.centerX, c.centerY, c.width, settings_.width, settings_.height);
    std::fflush(csv_);  // a crash keeps the rows of the frames written so far
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d.png", index);
    frames_->submit(std::move(snapshot), name, settings_.movie);
}

void HeadlessRecorder::finish() {
    if (csv_) std::fclose(csv_), csv_ = nullptr;
    if (!frames_) return;
    auto frames = std::move(frames_);
    frames->finish();  // draws what is pending, closes the movie; rethrows a failure
}

std::shared_ptr<HeadlessRecorder> startRecorder(const RecorderSettings& settings) {
    return std::make_shared<HeadlessRecorder>(settings);
}

std::string defaultRecordingFolder() {
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    char name[64];
    std::strftime(name, sizeof name, "recordings/furrow-%Y%m%d-%H%M%S", &local);
    return name;
}

}  // namespace furrow::gui
