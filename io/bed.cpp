// furrow — the scene's bed (see bed.h).
#include "bed.h"

#include <cstdio>
#include <filesystem>

#include <unistd.h>

#include "bed_file.h"
#include "command.h"

namespace fs = std::filesystem;

namespace furrow {

void prepareBedFile(const Scene& sceneIn, const std::string& path, bool force, bool quiet, bool allowUnstable, int threads,
                    const volatile std::sig_atomic_t* stopRequested) {
    Scene scene = sceneIn;
    if (threads > 0) scene.params.numerics.threads = threads;
    try {
        checkScene(scene, allowUnstable);
    } catch (const SceneFileError& error) {
        throw CommandError(exitcode::badInput, error.what());
    }
    if (!scene.params.grains.explicitGrains.empty())
        throw CommandError(exitcode::badInput, scene.sourceName + ": the scene lists its grains; there is no bed to prepare");
    std::error_code ec;
    if (fs::exists(path, ec) && !force) throw CommandError(exitcode::badInput, path + " exists; pass --force to overwrite it");
    World world(scene.params);
    try {
        world.prepareBed(preparationProgress(quiet, stopRequested));
    } catch (const ParameterError& error) {
        throw CommandError(exitcode::badInput, sceneErrorText(scene, error));
    } catch (const BlowUpError& error) {
        throw CommandError(exitcode::blowUp, error.what());
    }
    if (!quiet && ::isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
    try {
        saveState(world.captureState(), path);
    } catch (const StateFileError& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    if (!quiet)
        std::fprintf(stderr, "furrow: saved a bed of %d grains (surface %.2f d, packing %.3f) to %s\n", world.state().grainCount,
                     world.state().bedSurfaceHeight, world.state().bedPackingFraction, path.c_str());
}

State loadBed(const Scene& scene) {
    State bed;
    try {
        bed = loadState(scene.run.bedFile);
    } catch (const StateFileError& error) {
        throw CommandError(exitcode::ioFailure, std::string("[bed] file: ") + error.what());
    }
    const auto& s = scene.params;
    auto refuse = [&](const std::string& why) {
        throw CommandError(exitcode::badInput, scene.run.bedFile + ": " + why + " (prepare it again with furrow prepare)");
    };
    if (!s.grains.explicitGrains.empty()) refuse("a scene with explicit grains cannot load a bed");
    if (bed.plowDiskCount != 0) refuse("this state has a plow (a checkpoint, not a bed)");
    if (bed.grainCount != s.grains.count)
        refuse("the bed has " + std::to_string(bed.grainCount) + " grains, the scene's grains.count is " +
               std::to_string(s.grains.count));
    if ((bed.floorCount > 0) != (s.domain.floor == FloorKind::frozenGrains)) refuse("the bed's floor differs from domain.floor");
    // Positions are wrapped into [0, L) when the neighbour list is built and drift by less than the
    // skin until the next build: a bed of this domain lies within the skin of [0, L).
    const double slack = s.numerics.skin + 1e-9;
    for (int b = 0; b < bed.bodyCount(); ++b)
        if (bed.x[b] < -slack || bed.x[b] > s.domain.length + slack) refuse("the bed is wider than domain.length");
    try {
        checkStateFits(bed, makeModel(s));
    } catch (const StateError& error) {
        throw CommandError(exitcode::ioFailure, "[bed] file: " + scene.run.bedFile + ": " + error.what());
    }
    return bed;
}

}  // namespace furrow
