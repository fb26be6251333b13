// furrow — frames out: PNG files (stb_image_write) and an H.264 movie through an ffmpeg pipe.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace furrow::headless {

/// An image or movie that could not be written (the message says which and why).
class OutputError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Writes width x height RGB8 pixels (top row first) as a PNG; throws OutputError.
void writePng(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb);

/// Converts width x height RGB8 pixels (top row first; width and height even) to yuv420p (planes Y, U, V)
/// with BT.601 limited-range colours, as swscale does by default; yuv holds width * height * 3 / 2 bytes.
void rgbToYuv420(const std::uint8_t* rgb, int width, int height, std::uint8_t* yuv);
/// The same from RGBA8 pixels bottom row first, as glReadPixels gives them (the alpha byte ignored): the
/// same bytes as rgbToYuv420 of those pixels flipped and without alpha, with no RGB copy in between.
void rgbaBottomUpToYuv420(const std::uint8_t* rgba, int width, int height, std::uint8_t* yuv);
/// RGBA8 pixels bottom row first, as glReadPixels gives them, to RGB8 top row first (the alpha byte
/// dropped), as writePng takes them; rgb holds width * height * 3 bytes.
void rgbaBottomUpToRgb(const std::uint8_t* rgba, int width, int height, std::uint8_t* rgb);

/// The ffmpeg executable: the given path if it is executable, else "ffmpeg" on PATH; empty if none.
std::string findFfmpeg(const std::string& given);

/// How ffmpeg's libx264 encodes a movie.
struct MovieEncoding {
    /// x264 preset, ultrafast ... veryslow: faster ones spend less CPU for a larger file. ultrafast at the same
    /// crf: 6.5 ms of CPU a 1280x720 frame of the paper scene instead of 14 ms (veryfast), for a file 2.1 times
    /// larger (12 Mbit/s at 30 frames/s) at the same quality (PSNR 42.8 dB against 41.7, SSIM 0.976 against 0.977,
    /// against the frames in yuv420p; bench/RESULTS.md, "Simulation slowdown when recording").
    std::string preset = "ultrafast";
    int crf = 20;                     ///< constant rate factor, 0 (lossless) ... 51: lower is better and larger
    /// x264's threads; 0: x264's choice (1.5 per core, frame-parallel). One thread spends the least CPU per
    /// frame (measured in bench/RESULTS.md, "Simulation slowdown when recording") and leaves the cores to the
    /// simulation; a movie frame arrives only every few hundred steps, so one thread keeps up.
    int threads = 1;
    /// x264's zerolatency tuning: no B-frames and no lookahead, so each frame is encoded as it arrives (no
    /// burst when the movie ends) for 23 % less CPU and an 11 % larger file at the same quality (PSNR
    /// 44.1 dB against 44.0 on the paper scene's frames, veryfast). false: B-frames and lookahead.
    bool lowLatency = true;

    /// The small movie (furrow render --movie-compact): veryfast with B-frames and lookahead, 2.5 times
    /// smaller than the default (830 kB against 2.05 MB for 40 frames, PSNR 41.2 dB) for 2.7 times its
    /// encoding CPU (18 ms a frame against 6.5).
    static MovieEncoding compact() {
        MovieEncoding encoding;
        encoding.preset = "veryfast";
        encoding.lowLatency = false;
        return encoding;
    }
};

/// An ffmpeg process encoding raw frames from a pipe into H.264 (yuv420p, so common players open it;
/// the frames are converted from RGB before they go down the pipe). ffmpeg runs in its own process group: a Ctrl-C reaches furrow only, which then closes
/// the pipe so that ffmpeg finishes the file properly. ffmpeg inherits the scheduling niceness of
/// the thread that constructs the pipe (FrameWorker lowers its own first).
class MoviePipe {
public:
    /// Starts ffmpeg; width and height must be even (yuv420p). logPath receives ffmpeg's messages.
    MoviePipe(const std::string& ffmpeg, const std::string& path, int width, int height, double framesPerSecond,
              const std::string& logPath, const MovieEncoding& encoding = {});
    ~MoviePipe();
    MoviePipe(const MoviePipe&) = delete;
    MoviePipe& operator=(const MoviePipe&) = delete;

    /// Sends one frame, width * height * 4 bytes of RGBA, bottom row first (glReadPixels' order); throws
    /// OutputError if ffmpeg died.
    void writeRgbaBottomUp(const std::vector<std::uint8_t>& rgba);
    /// Closes the pipe and waits for ffmpeg; throws OutputError if it failed. Called by the destructor too.
    void finish();
    int frames() const { return frames_; }
    /// ffmpeg's process id while it runs (-1 before the start and after finish()).
    int processId() const { return pid_; }
    /// CPU time (user + system, seconds) ffmpeg used, known once finish() has waited for it; 0 before.
    double cpuSeconds() const { return cpuSeconds_; }
    /// Whether ffmpeg has taken every byte sent and sleeps waiting for more, so it has started up and
    /// encoded every frame sent (x264 with zerolatency encodes a frame as it arrives): no unread byte in
    /// the pipe (FIONREAD) and ffmpeg not running (its state in /proc/PID/stat neither R nor D). True
    /// when it has exited or /proc cannot be read.
    bool encoderIdle() const;
    /// Waits until encoderIdle(), looking every 0.25 ms, for at most `limit` seconds.
    void waitUntilEncoderIdle(double limit = 2.0) const;

private:
    std::string path_, logPath_;
    int width_, height_;
    int fd_ = -1;
    int pid_ = -1;
    int statFd_ = -1;  ///< /proc/PID/stat of ffmpeg, for encoderIdle
    int frames_ = 0;
    double cpuSeconds_ = 0;
    std::vector<std::uint8_t> yuv_;  ///< the frame in yuv420p, as it goes down the pipe
    void sendYuv();
};

}  // namespace furrow::headless
