// furrow — PNG frames and the ffmpeg pipe (see image_output.h).
#include "image_output.h"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <spawn.h>
#include <sys/ioctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "furrow/plot/raster.h"  // the one PNG encoder

extern char** environ;

namespace furrow::headless {

void writePng(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
    if (rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3)
        throw OutputError("cannot write " + path + ": the frame is not " + std::to_string(width) + "x" + std::to_string(height) + " RGB");
    try {
        plot::writePng(path, width, height, 3, rgb.data());
    } catch (const plot::PlotError& error) {
        throw OutputError(error.what());
    }
}

namespace {

/// rgbToYuv420 for pixels of bytesPerPixel bytes (R, G, B first), the image's top row at `top` and each
/// row rowStride bytes after the one above it (negative for bottom-up rows).
template <int bytesPerPixel>
void toYuv420(const std::uint8_t* top, std::ptrdiff_t rowStride, int width, int height, std::uint8_t* yuv) {
    // BT.601, limited range (16-235, 16-240), in 8-bit fixed point: swscale's default for rgb24 -> yuv420p,
    // which the movie used before (64.9 dB PSNR between the two on the paper scene's frames).
    constexpr std::size_t n = bytesPerPixel;
    const auto w = static_cast<std::size_t>(width), h = static_cast<std::size_t>(height);
    const auto rowAt = [&](std::size_t row) { return top + static_cast<std::ptrdiff_t>(row) * rowStride; };
    std::uint8_t* luma = yuv;
    for (std::size_t row = 0; row < h; ++row) {
        const std::uint8_t* p = rowAt(row);
        std::uint8_t* y = luma + row * w;
        for (std::size_t x = 0; x < w; ++x) {
            const int r = p[n * x], g = p[n * x + 1], b = p[n * x + 2];
            y[x] = static_cast<std::uint8_t>((66 * r + 129 * g + 25 * b + 128 + (16 << 8)) >> 8);
        }
    }
    // Chroma of each 2x2 block from its sums (x4, hence >> 10); the added 128 << 10 keeps the sum positive.
    std::uint8_t* u = yuv + w * h;
    std::uint8_t* v = u + (w / 2) * (h / 2);
    for (std::size_t row = 0; row < h / 2; ++row) {
        const std::uint8_t* a = rowAt(2 * row);
        const std::uint8_t* b = rowAt(2 * row + 1);
        std::uint8_t* uRow = u + row * (w / 2);
        std::uint8_t* vRow = v + row * (w / 2);
        for (std::size_t x = 0; x < w / 2; ++x) {
            const std::size_t k = 2 * n * x;
            const int r = a[k] + a[k + n] + b[k] + b[k + n];
            const int g = a[k + 1] + a[k + n + 1] + b[k + 1] + b[k + n + 1];
            const int bl = a[k + 2] + a[k + n + 2] + b[k + 2] + b[k + n + 2];
            uRow[x] = static_cast<std::uint8_t>((-38 * r - 74 * g + 112 * bl + 512 + (128 << 10)) >> 10);
            vRow[x] = static_cast<std::uint8_t>((112 * r - 94 * g - 18 * bl + 512 + (128 << 10)) >> 10);
        }
    }
}

}  // namespace

void rgbToYuv420(const std::uint8_t* rgb, int width, int height, std::uint8_t* yuv) {
    toYuv420<3>(rgb, static_cast<std::ptrdiff_t>(width) * 3, width, height, yuv);
}

void rgbaBottomUpToYuv420(const std::uint8_t* rgba, int width, int height, std::uint8_t* yuv) {
    const auto row = static_cast<std::ptrdiff_t>(width) * 4;
    toYuv420<4>(rgba + (height - 1) * row, -row, width, height, yuv);
}

void rgbaBottomUpToRgb(const std::uint8_t* rgba, int width, int height, std::uint8_t* rgb) {
    const auto w = static_cast<std::size_t>(width), h = static_cast<std::size_t>(height);
    for (std::size_t row = 0; row < h; ++row) {
        const std::uint8_t* from = rgba + (h - 1 - row) * w * 4;
        std::uint8_t* to = rgb + row * w * 3;
        for (std::size_t p = 0; p < w; ++p) {  // the compiler's shuffles: 0.15-0.2 ms a 1280x720 frame
            to[3 * p + 0] = from[4 * p + 0];
            to[3 * p + 1] = from[4 * p + 1];
            to[3 * p + 2] = from[4 * p + 2];
        }
    }
}

std::string findFfmpeg(const std::string& given) {
    auto executable = [](const std::string& p) {
        struct stat info {};
        return ::stat(p.c_str(), &info) == 0 && S_ISREG(info.st_mode) && ::access(p.c_str(), X_OK) == 0;
    };
    if (!given.empty()) return executable(given) ? given : std::string();
    const char* path = std::getenv("PATH");
    std::stringstream folders(path ? path : "");
    std::string folder;
    while (std::getline(folders, folder, ':')) {
        if (folder.empty()) continue;
        const std::string candidate = folder + "/ffmpeg";
        if (executable(candidate)) return candidate;
    }
    return {};
}

MoviePipe::MoviePipe(const std::string& ffmpeg, const std::string& path, int width, int height, double framesPerSecond,
                     const std::string& logPath, const MovieEncoding& encoding)
    : path_(path), logPath_(logPath), width_(width), height_(height) {
    if (width % 2 || height % 2)
        throw OutputError("a movie needs an even width and height (yuv420p), not " + std::to_string(width) + "x" +
                          std::to_string(height));
    // A dead ffmpeg must surface as EPIPE from write(), not kill furrow.
    std::signal(SIGPIPE, SIG_IGN);
    int fds[2];
    if (::pipe(fds) != 0) throw OutputError(std::string("cannot create a pipe to ffmpeg: ") + std::strerror(errno));
    ::fcntl(fds[1], F_SETFD, FD_CLOEXEC);
    // A pipe of 1 MiB (Linux's default limit for an unprivileged process) instead of 64 KiB: a 1280x720
    // frame (1.4 MB in yuv420p) goes down in two writes instead of twenty-two, each a wake-up of ffmpeg and a
    // switch back. If it is refused the pipe keeps its size.
    ::fcntl(fds[1], F_SETPIPE_SZ, 1 << 20);
    char size[32], rate[32];
    std::snprintf(size, sizeof size, "%dx%d", width, height);
    std::snprintf(rate, sizeof rate, "%.6g", framesPerSecond);
    // The frames go down the pipe as yuv420p (converted here: half the bytes, and 1 ms here against 2.5 in
    // ffmpeg's swscale).
    std::vector<std::string> args = {ffmpeg, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "yuv420p",
                                     "-s", size, "-framerate", rate, "-i", "-", "-an", "-c:v", "libx264", "-preset", encoding.preset,
                                     "-crf", std::to_string(encoding.crf), "-threads", std::to_string(encoding.threads),
                                     "-pix_fmt", "yuv420p", "-movflags", "+faststart"};
    if (encoding.lowLatency) args.insert(args.end(), {"-tune", "zerolatency"});
    args.push_back(path);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    posix_spawnattr_setpgroup(&attributes, 0);
    sigset_t defaults;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGPIPE);
    sigaddset(&defaults, SIGINT);
    sigaddset(&defaults, SIGTERM);
    posix_spawnattr_setsigdefault(&attributes, &defaults);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF);
    pid_t pid = -1;
    const int status = ::posix_spawn(&pid, ffmpeg.c_str(), &actions, &attributes, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    ::close(fds[0]);
    if (status != 0) {
        ::close(fds[1]);
        throw OutputError("cannot start " + ffmpeg + ": " + std::strerror(status));
    }
    pid_ = pid;
    fd_ = fds[1];
    statFd_ = ::open(("/proc/" + std::to_string(pid) + "/stat").c_str(), O_RDONLY | O_CLOEXEC);  // -1: encoderIdle says idle
}

MoviePipe::~MoviePipe() {
    try {
        finish();
    } catch (...) {
    }
}

void MoviePipe::writeRgbaBottomUp(const std::vector<std::uint8_t>& rgba) {
    if (fd_ < 0) throw OutputError("the movie " + path_ + " is already finished");
    const size_t pixels = static_cast<size_t>(width_) * static_cast<size_t>(height_);
    if (rgba.size() != pixels * 4)
        throw OutputError("cannot write a frame of " + std::to_string(rgba.size()) + " bytes to " + path_ + ": it is " +
                          std::to_string(width_) + "x" + std::to_string(height_) + " RGBA");
    yuv_.resize(pixels * 3 / 2);
    rgbaBottomUpToYuv420(rgba.data(), width_, height_, yuv_.data());
    sendYuv();
}

void MoviePipe::sendYuv() {
    const size_t bytes = yuv_.size();
    size_t done = 0;
    while (done < bytes) {
        const ssize_t n = ::write(fd_, yuv_.data() + done, bytes - done);
        if (n < 0 && errno == EINTR) continue;  // a signal (SIGINT) arrived: keep the frame whole
        if (n <= 0) throw OutputError("ffmpeg stopped while writing " + path_ + " (see " + logPath_ + ")");
        done += static_cast<size_t>(n);
    }
    ++frames_;
}

bool MoviePipe::encoderIdle() const {
    if (fd_ < 0 || statFd_ < 0) return true;
    int unread = 0;
    if (::ioctl(fd_, FIONREAD, &unread) == 0 && unread > 0) return false;
    char text[512];
    const ssize_t n = ::pread(statFd_, text, sizeof text - 1, 0);
    if (n <= 0) return true;  // ffmpeg has gone
    text[n] = 0;
    // "PID (COMMAND) STATE ...": the command may hold spaces and parentheses, the state follows the last ')'.
    const char* end = std::strrchr(text, ')');
    if (!end || end[1] != ' ') return true;
    return end[2] != 'R' && end[2] != 'D';
}

void MoviePipe::waitUntilEncoderIdle(double limit) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit);
    while (!encoderIdle() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::microseconds(250));
}

void MoviePipe::finish() {
    if (fd_ < 0) return;
    if (statFd_ >= 0) ::close(statFd_), statFd_ = -1;
    ::close(fd_);
    fd_ = -1;
    int status = 0;
    struct rusage usage {};
    while (::wait4(pid_, &status, 0, &usage) < 0 && errno == EINTR) {
    }
    pid_ = -1;
    cpuSeconds_ = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                  1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::ifstream log(logPath_);
        std::string first;
        std::getline(log, first);
        throw OutputError("ffmpeg failed writing " + path_ + (first.empty() ? "" : ": " + first) + " (see " + logPath_ + ")");
    }
}

}  // namespace furrow::headless
