// furrow — the command-line layer shared by `furrow run`, `render`, `gui` (and `sweep`): the error that
// ends a command with an exit code, the exit codes, and the progress line on stderr.
#pragma once

#include <chrono>
#include <csignal>
#include <stdexcept>
#include <string>

#include "furrow/world.h"

namespace furrow {

/// An error that ends a command with a given exit code and a one-line reason.
class CommandError : public std::runtime_error {
public:
    CommandError(int exitCode, const std::string& message) : std::runtime_error(message), code(exitCode) {}
    int code;
};

/// Exit codes of the furrow command line.
namespace exitcode {
inline constexpr int success = 0;
inline constexpr int badInput = 1;     ///< scene file, options, output folder refused
inline constexpr int blowUp = 2;       ///< the integration blew up (BlowUpError)
inline constexpr int ioFailure = 3;    ///< an output could not be written, a state file could not be read
inline constexpr int interrupted = 130;  ///< SIGINT/SIGTERM: checkpoint written, resumable
}  // namespace exitcode

/// A CommandError with exitcode::badInput.
CommandError badInput(const std::string& message);

/// Throws CommandError(exitcode::interrupted, "interrupted " + what) once stop is set.
void checkInterrupt(const volatile std::sig_atomic_t* stop, const std::string& what);

/// "m:ss" or "h:mm:ss"; "?" for a negative or non-finite duration (unit: seconds).
std::string duration(double seconds);

/// A progress line on stderr: rewritten in place every 0.5 s on a terminal, one line every 10 s otherwise.
class ProgressLine {
public:
    explicit ProgressLine(bool enabled);
    /// Whether a line is due now (always if force); marks it shown.
    bool due(bool force = false);
    /// Shows the line (call after due() returned true).
    void show(const std::string& line);
    /// Ends an in-place line with a newline.
    void finish();
    bool enabled() const { return enabled_; }
    bool terminal() const { return terminal_; }

private:
    bool enabled_;
    bool terminal_;
    bool printed_ = false;
    std::chrono::steady_clock::time_point last_;
};

/// " (about 12 s left)", " (about 3 min left)", or "" for a negative (unknown) time.
std::string timeLeftText(double secondsLeft);

/// A bed preparation's progress as shown to a user: it never goes back (the engine's estimate does
/// when the settling slows down), with a time left from the mean rate so far (rough: settling slows).
class PreparationProgress {
public:
    /// Takes the engine's fraction done (in [0, 1]) after elapsedSeconds of wall time; returns the shown one.
    double update(double done, double elapsedSeconds);
    double fraction() const { return fraction_; }
    /// Estimated wall seconds left; -1 until 2 % is done and half a second has passed.
    double secondsLeft() const { return secondsLeft_; }

private:
    double fraction_ = 0;
    double secondsLeft_ = -1;
};

/// The bed preparation's progress callback: a "preparing NN%" line (unless quiet) and an interrupt check.
ProgressFn preparationProgress(bool quiet, const volatile std::sig_atomic_t* stop);

}  // namespace furrow
