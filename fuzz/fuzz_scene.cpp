// libFuzzer target: the scene parser. Parse the text (with --set overrides), check it, write it back,
// parse that again and compare: every scene furrow accepts must be written as a scene that reads back
// the same (sceneToToml(parseScene(sceneToToml(s))) == sceneToToml(s)), and nothing may crash.
//
// Input: scene text, optionally followed by a line "#--set" and one KEY=VALUE override per line.
// Build and run: cmake --preset fuzz && cmake --build build-fuzz && bash scripts/fuzz.sh (README "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "scene_file.h"

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
    std::fprintf(stderr, "fuzz_scene: %s\n%s\n", what, detail.c_str());
    std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string input(reinterpret_cast<const char*>(data), size);
    std::string text = input;
    std::vector<std::string> overrides;
    const std::string marker = "\n#--set\n";
    if (const auto cut = input.find(marker); cut != std::string::npos) {
        text = input.substr(0, cut + 1);
        std::string rest = input.substr(cut + marker.size());
        for (std::size_t at = 0; at < rest.size();) {
            const auto end = rest.find('\n', at);
            const std::string line = rest.substr(at, end == std::string::npos ? std::string::npos : end - at);
            if (!line.empty()) overrides.push_back(line);
            if (end == std::string::npos) break;
            at = end + 1;
        }
    }
    furrow::Scene scene;
    try {
        scene = furrow::parseScene(text, "fuzz.toml", "/nonexistent", overrides);
    } catch (const furrow::SceneFileError&) {
        return 0;  // refused with a message: fine
    }
    try {
        furrow::checkScene(scene, true);
    } catch (const furrow::SceneFileError&) {
        // refused with a message: fine; the written form must still read back
    }
    const std::string written = furrow::sceneToToml(scene);
    furrow::Scene again;
    try {
        again = furrow::parseScene(written, "written.toml", "/nonexistent");
    } catch (const furrow::SceneFileError& error) {
        fail("an accepted scene was written as text that does not parse", std::string(error.what()) + "\n" + written);
    }
    const std::string rewritten = furrow::sceneToToml(again);
    if (rewritten != written) fail("the written scene reads back different", written + "\n----- read back as -----\n" + rewritten);
    return 0;
}
