// furrow — exact binary save and load of a State (prepared beds and checkpoints).
//
// Layout: "FURROWST", format version, payload size, payload, FNV-1a checksum of the payload.
// Doubles are stored bit for bit, so a reloaded state continues bit-identically.
// Files are written to NAME.partial and renamed, so a crash never leaves a complete-looking bad file.
#pragma once

#include <stdexcept>
#include <string>

#include "furrow/state.h"

namespace furrow {

/// A state file that cannot be read, with the path and the reason.
class StateFileError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Writes the state atomically; throws StateFileError if the folder is not writable.
void saveState(const State& state, const std::string& path);
/// Reads a state written by saveState; throws StateFileError on a missing, truncated or corrupt file.
State loadState(const std::string& path);

}  // namespace furrow
