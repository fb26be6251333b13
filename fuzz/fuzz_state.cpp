// libFuzzer target: the state reader (beds and checkpoints, io/bed_file.h). A state file either is
// refused with a StateFileError or loads into something the engine can restore and step: nothing may
// crash, read out of bounds or allocate without bound.
//
// Input: byte 0 picks the mode. Even: the rest is a state file as is (header, payload, checksum). Odd:
// the rest is a payload, wrapped here in a valid header and checksum (version from bits 1-2), so that
// mutations get past the checksum to the record-by-record reader. A state that loads is restored into the world of a small plow
// scene (the scene the seeds come from; fuzz/corpus/state) and stepped.
// Build and run: cmake --preset fuzz && cmake --build build-fuzz && bash scripts/fuzz.sh (README "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bed_file.h"
#include "furrow/world.h"
#include "scene_file.h"

namespace {

/// The scene of the seeds: 100 grains over a frozen floor, L = 12 d, a short blade.
const char* kScene =
    "name = \"fuzz\"\n[grains]\ncount = 100\n[domain]\nlength = 12.0\n[numerics]\nthreads = 1\nmax_overlap_fraction = 1.0\n"
    "[plow]\nlength = 3.0\ntip_depth = 1.0\nlowering_speed = 1.0\nstart_clearance = 0.5\n";

/// The state file layout of io/bed_file.h: "FURROWST", u32 version, u64 payload size, payload,
/// u64 FNV-1a of the payload.
std::vector<char> wrap(std::uint32_t version, const std::uint8_t* payload, std::size_t size) {
    std::uint64_t sum = 1469598103934665603ull;
    for (std::size_t k = 0; k < size; ++k) {
        sum ^= payload[k];
        sum *= 1099511628211ull;
    }
    std::vector<char> out = {'F', 'U', 'R', 'R', 'O', 'W', 'S', 'T'};
    const std::uint64_t length = size;
    auto append = [&](const void* bytes, std::size_t count) {
        const char* p = static_cast<const char*>(bytes);
        out.insert(out.end(), p, p + count);
    };
    append(&version, sizeof version);
    append(&length, sizeof length);
    append(payload, size);
    append(&sum, sizeof sum);
    return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    static const furrow::Scene scene = furrow::parseScene(kScene, "fuzz.toml");
    // Odd: wrap the payload as a file of version 1, 2 or 3 (bits 1-2 of byte 0; 0 is the current one).
    const std::uint32_t version = (data[0] >> 1) % 4 == 0 ? furrow::kStateFileVersion : (data[0] >> 1) % 4;
    const std::vector<char> file = data[0] % 2 == 0 ? std::vector<char>(data + 1, data + size) : wrap(version, data + 1, size - 1);
    furrow::State state;
    try {
        state = furrow::parseStateFile(file, "fuzz.state");
    } catch (const furrow::StateFileError&) {
        return 0;  // refused with a message: fine
    }
    try {
        furrow::World world(scene.params);
        world.restoreState(state);
        if (state.plowDiskCount == 0 && scene.params.plow.enabled) world.placePlow();  // a bed, as furrow run uses it
        world.step(20);
        (void)furrow::stateHash(world.state());
    } catch (const furrow::ParameterError&) {
    } catch (const furrow::BlowUpError&) {
    } catch (const furrow::StateFileError&) {
    } catch (const furrow::StateError&) {  // the state does not fit the scene (checkStateFits)
    }
    return 0;
}
