// furrow — the app's Record panel backend: frames recorded by the simulation worker (app::FrameRecorder)
// drawn by the headless path's FrameWorker (its own offscreen OSMesa context and the same renderer as
// furrow render), written as PNG frames and/or an H.264 movie, with a frames.csv like furrow render's.
//
//   auto recorder = furrow::gui::startRecorder({.folder = "recordings/run1", .movie = true});
//   worker.send(furrow::app::command::StartRecording{{recorder, 10.0, 1280.0 / 720.0}});
#pragma once

#include <cstdio>
#include <functional>
#include <memory>
#include <string>

#include "frame_worker.h"
#include "sim_worker.h"

namespace furrow::gui {

struct RecorderSettings {
    std::string folder;        ///< created if needed; frame_NNNNNN.png, movie.mp4, frames.csv go here
    bool pngFrames = true;
    bool movie = true;
    int width = 1280, height = 720;
    double movieFramesPerSecond = 30;
    /// Told when the recording starts and stops working on a frame (headless::FrameWorkerSettings::
    /// coreSharingChanged): the app hands it to SimWorker::setRecordingWorking.
    std::function<void(bool)> coreSharingChanged;
};

/// A FrameRecorder that draws with headless::FrameWorker. Constructed on the UI thread (errors: no
/// ffmpeg, an unwritable folder, odd movie size are thrown here, before the recording starts); used on
/// the simulation worker's thread.
class HeadlessRecorder : public app::FrameRecorder {
public:
    explicit HeadlessRecorder(const RecorderSettings& settings);
    ~HeadlessRecorder() override;
    void submit(render::RenderSnapshot snapshot, int index) override;
    void finish() override;
    std::string destination() const override { return destination_; }

private:
    RecorderSettings settings_;
    std::string destination_;
    std::unique_ptr<headless::FrameWorker> frames_;
    std::FILE* csv_ = nullptr;
};

/// Checks the settings and starts a recorder; throws std::runtime_error (or OutputError) with the fix.
std::shared_ptr<HeadlessRecorder> startRecorder(const RecorderSettings& settings);

/// A folder name for a new recording: recordings/furrow-YYYYMMDD-HHMMSS.
std::string defaultRecordingFolder();

}  // namespace furrow::gui
