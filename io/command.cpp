// furrow — the command-line layer (see command.h).
#include "command.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include <unistd.h>

namespace furrow {

CommandError badInput(const std::string& message) { return CommandError(exitcode::badInput, message); }

void checkInterrupt(const volatile std::sig_atomic_t* stop, const std::string& what) {
    if (stop && *stop) throw CommandError(exitcode::interrupted, "interrupted " + what);
}

std::string duration(double seconds) {
    char buffer[32];
    if (!std::isfinite(seconds) || seconds < 0) return "?";
    const auto s = static_cast<long long>(std::llround(seconds));
    if (s >= 3600) std::snprintf(buffer, sizeof buffer, "%lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
    else std::snprintf(buffer, sizeof buffer, "%lld:%02lld", s / 60, s % 60);
    return buffer;
}

ProgressLine::ProgressLine(bool enabled)
    : enabled_(enabled), terminal_(::isatty(STDERR_FILENO) != 0), last_(std::chrono::steady_clock::now()) {}

bool ProgressLine::due(bool force) {
    if (!enabled_) return false;
    const auto now = std::chrono::steady_clock::now();
    if (!force && std::chrono::duration<double>(now - last_).count() < (terminal_ ? 0.5 : 10.0)) return false;
    last_ = now;
    return true;
}

void ProgressLine::show(const std::string& line) {
    if (!enabled_) return;
    std::fprintf(stderr, terminal_ ? "\r%-100s" : "%s\n", line.c_str());
    std::fflush(stderr);
    printed_ = true;
}

void ProgressLine::finish() {
    if (enabled_ && terminal_ && printed_) std::fprintf(stderr, "\n");
    printed_ = false;
}

double PreparationProgress::update(double done, double elapsedSeconds) {
    fraction_ = std::max(fraction_, std::clamp(done, 0.0, 1.0));
    if (fraction_ >= 0.02 && elapsedSeconds > 0.5) secondsLeft_ = elapsedSeconds * (1 - fraction_) / fraction_;
    return fraction_;
}

std::string timeLeftText(double secondsLeft) {
    if (secondsLeft < 0) return "";
    char text[48];
    if (secondsLeft < 90) std::snprintf(text, sizeof text, " (about %.0f s left)", std::max(1.0, secondsLeft));
    else std::snprintf(text, sizeof text, " (about %.0f min left)", secondsLeft / 60);
    return text;
}

ProgressFn preparationProgress(bool quiet, const volatile std::sig_atomic_t* stop) {
    const auto start = std::chrono::steady_clock::now();
    auto last = std::make_shared<std::chrono::steady_clock::time_point>(start);
    auto shown = std::make_shared<PreparationProgress>();
    const bool terminal = ::isatty(STDERR_FILENO) != 0;
    return [=](double done, const std::string& status) {
        checkInterrupt(stop, "while preparing the bed (nothing written)");
        const auto now = std::chrono::steady_clock::now();
        shown->update(done, std::chrono::duration<double>(now - start).count());
        if (quiet) return;
        if (std::chrono::duration<double>(now - *last).count() < (terminal ? 0.5 : 10.0)) return;
        *last = now;
        const std::string left = timeLeftText(shown->secondsLeft());
        std::fprintf(stderr, terminal ? "\rpreparing %3.0f%%%s  %-80s" : "preparing %3.0f%%%s  %s\n", 100 * shown->fraction(),
                     left.c_str(), status.c_str());
        std::fflush(stderr);
    };
}

}  // namespace furrow
