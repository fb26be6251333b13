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

/// The ffmpeg executable: the given path if it is executable, else "ffmpeg" on PATH; empty if none.
std::string findFfmpeg(const std::string& given);

/// An ffmpeg process encoding raw RGB frames from a pipe into H.264 (yuv420p, so common players
/// open it). ffmpeg runs in its own process group: a Ctrl-C reaches furrow only, which then closes
/// the pipe so that ffmpeg finishes the file properly.
class MoviePipe {
public:
    /// Starts ffmpeg; width and height must be even (yuv420p). logPath receives ffmpeg's messages.
    MoviePipe(const std::string& ffmpeg, const std::string& path, int width, int height, double framesPerSecond,
              const std::string& logPath);
    ~MoviePipe();
    MoviePipe(const MoviePipe&) = delete;
    MoviePipe& operator=(const MoviePipe&) = delete;

    /// Sends one frame (width * height * 3 bytes, top row first); throws OutputError if ffmpeg died.
    void write(const std::vector<std::uint8_t>& rgb);
    /// Closes the pipe and waits for ffmpeg; throws OutputError if it failed. Called by the destructor too.
    void finish();
    int frames() const { return frames_; }

private:
    std::string path_, logPath_;
    int width_, height_;
    int fd_ = -1;
    int pid_ = -1;
    int frames_ = 0;
};

}  // namespace furrow::headless
