// furrow — exact binary save and load of a State (prepared beds and checkpoints).
//
// Layout: "FURROWST", u32 format version, u64 payload size, payload, u64 FNV-1a checksum of the payload.
// Version 3 (written now): the payload is a list of named records (name, element type, count, values),
// one per field of State, the plow and the energy ledger field by field. A field added later names
// the version it came with; older files are read with its default, newer versions are refused with
// their number. Versions 1 and 2 (one fixed layout) are still read.
// Doubles are stored bit for bit, so a reloaded state continues bit-identically.
// A file is checked before use: the declared size against the file's, every record's count against
// the bytes left (before allocating), the checksum, then checkStateArrays (lengths, finiteness, radii,
// ids); World::restoreState adds the scene checks (checkStateFits).
// Files are written to NAME.partial and renamed, so a crash never leaves a complete-looking bad file.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "furrow/state.h"

namespace furrow {

/// A state file that cannot be read, with the path and the reason.
class StateFileError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The format version saveState writes.
inline constexpr std::uint32_t kStateFileVersion = 6;  // 4: Gear history; 5: adaptive activity (quiet_steps, ledger.sleep_dissipation); 6: plow modes (hold start, free blade's force, damper ledger)
/// Largest state file loadState reads (unit: bytes); kMaxStateBodies bodies fit well below it.
inline constexpr std::uint64_t kMaxStateFileBytes = std::uint64_t{1} << 32;

/// Whether bytes begin as a furrow state file does (its magic): for the message of a tool given a state
/// where it wants a scene.
bool hasStateFileMagic(const std::string& bytes);
/// The bytes of a state file (header, records, checksum) for the state.
std::vector<char> stateFileBytes(const State& state);
/// Parses the bytes of a state file (any version this furrow reads) and checks it with
/// checkStateArrays; path is used in messages. Throws StateFileError naming the problem.
State parseStateFile(const std::vector<char>& file, const std::string& path);

/// Writes the state atomically; throws StateFileError if the folder is not writable.
void saveState(const State& state, const std::string& path);
/// Reads a state written by saveState; throws StateFileError on a missing, truncated or corrupt file.
State loadState(const std::string& path);

}  // namespace furrow
