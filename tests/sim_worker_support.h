// furrow tests — driving the app's SimWorker from a test thread that plays the UI.
#pragma once

#include <chrono>
#include <thread>

#include "sim_worker.h"

namespace furrow::testing {

/// Waits (the test thread is the UI) until pred holds for a fetched frame; false after the timeout, a
/// bound for a hung worker only (the tests wait for conditions, not for durations).
template <class Pred>
bool waitForFrame(app::SimWorker& worker, Pred pred, std::chrono::seconds timeout = std::chrono::seconds(120)) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
        if (worker.fetch() && pred(worker.frame())) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
}

}  // namespace furrow::testing
