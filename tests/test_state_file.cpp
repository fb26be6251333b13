// furrow tests — state files: exact save/load, bit-identical resume, corrupt files refused.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

#include "bed_file.h"
#include "test_support.h"

namespace furrow {
namespace {

namespace fs = std::filesystem;

/// A file in the test's own temporary folder (ctest may run tests in parallel).
class StateFile : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        folder_ = fs::temp_directory_path() /
                  ("furrow-test-" + std::string(info->test_suite_name()) + "-" + info->name() + "-" +
                   std::to_string(static_cast<long>(::getpid())));
        fs::create_directories(folder_);
    }
    void TearDown() override {
        std::error_code ignored;
        fs::remove_all(folder_, ignored);
    }
    std::string path(const std::string& name) const { return (folder_ / name).string(); }

    fs::path folder_;
};

SceneParams plowScene(TangentialModel model) {
    SceneParams scene = testing::smallPlowScene(300, 20.0, 5.0, 1.0);
    scene.material.tangentialModel = model;
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    return scene;
}

std::vector<char> readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeBytes(const std::string& path, const std::vector<char>& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST_F(StateFile, RoundTripKeepsHash) {
    World world(plowScene(TangentialModel::regularizedCoulomb));
    world.prepareBed();
    world.placePlow();
    world.step(1000);
    const State saved = world.captureState();
    saveState(saved, path("run.state"));
    EXPECT_FALSE(fs::exists(path("run.state.partial")));
    const State loaded = loadState(path("run.state"));
    EXPECT_EQ(stateHash(loaded), stateHash(saved));
    // Fields outside the hash come back too.
    EXPECT_EQ(loaded.plowDiskArc, saved.plowDiskArc);
    EXPECT_EQ(loaded.bedSurfaceHeight, saved.bedSurfaceHeight);
    EXPECT_EQ(loaded.ledger.initialEnergy, saved.ledger.initialEnergy);
    EXPECT_EQ(loaded.plow.phase, saved.plow.phase);
}

/// Runs `first` steps, checkpoints through a file, and compares `second` more steps of the restored
/// world with the uninterrupted one. world.h: a state from captureState continues bit-identically (the
/// neighbour list is rebuilt as it was). With freshList the saved list references are dropped (as in a
/// state from elsewhere): then the restored world builds a fresh, sorted list at its next step, which
/// the uninterrupted run matches by calling requestRebuild() at the checkpoint.
void expectBitIdenticalResume(const SceneParams& scene, const std::string& file, std::int64_t first,
                              std::int64_t second, bool freshList) {
    World original(scene);
    original.prepareBed();
    original.placePlow();
    original.step(first);
    State checkpoint = original.captureState();
    if (freshList) {
        checkpoint.listReferenceX.clear();
        checkpoint.listReferenceY.clear();
        checkpoint.listBuilds = 0;
        original.requestRebuild();
    }
    saveState(checkpoint, file);
    original.step(second);

    World resumed(scene);
    resumed.restoreState(loadState(file));
    resumed.step(second);
    EXPECT_EQ(resumed.state().step, original.state().step);
    EXPECT_EQ(stateHash(resumed.state()), stateHash(original.state()));
    EXPECT_EQ(resumed.observables().dragForce, original.observables().dragForce);
    EXPECT_EQ(resumed.observables().energyResidual, original.observables().energyResidual);
    EXPECT_GT(original.observables().injectedWork, 0.0) << "the plow never touched the bed";
}

TEST_F(StateFile, ResumeIsBitIdentical) {
    expectBitIdenticalResume(plowScene(TangentialModel::regularizedCoulomb), path("resume.state"), 1500, 1500, false);
}

TEST_F(StateFile, ResumeWithFreshListMatchesRequestRebuild) {
    expectBitIdenticalResume(plowScene(TangentialModel::regularizedCoulomb), path("fresh.state"), 1500, 1500, true);
}

// The same with the tangential spring model, whose contact histories travel in the state file.
// (Until 393df19 requestRebuild() dropped every spring stretch, so this failed.)
TEST_F(StateFile, SpringModelResumeIsBitIdentical) {
    expectBitIdenticalResume(plowScene(TangentialModel::spring), path("spring.state"), 1500, 1500, false);
}

TEST_F(StateFile, SpringModelResumeWithFreshListMatchesRequestRebuild) {
    expectBitIdenticalResume(plowScene(TangentialModel::spring), path("spring-fresh.state"), 1500, 1500, true);
}

// Only the rebuild: a spring-model run with requestRebuild() must follow the run without it to rounding
// of the neighbour order at most; dropping the spring stretches changes the forces at once. The check
// compares the total tangential elastic energy just after the rebuild, which the springs carry.
TEST(SpringHistory, RequestRebuildKeepsSpringStretch) {
    SceneParams scene = plowScene(TangentialModel::spring);
    scene.plow.enabled = false;
    World world(scene);
    world.prepareBed();
    world.step(200);
    const double elasticBefore = world.observables().elastic;
    World control(scene);
    control.prepareBed();
    control.step(201);
    world.requestRebuild();
    world.step(1);
    // Positions are the same in both runs, so the normal part is the same; the spring part must be too.
    // 1e-9 relative allows only for the summation order after the sort.
    EXPECT_GT(elasticBefore, 0.0);
    EXPECT_NEAR(world.observables().elastic, control.observables().elastic, 1e-9 * control.observables().elastic);
}

// Placing the plow takes no time, so it must not touch the grain-grain spring stretches.
// (Until 393df19 placePlow -> resizeBodies invalidated the list, the rebuild in computeForces() dropped
// every history, and contactForces() advanced each stretch by slip dt although no step was taken.)
TEST(SpringHistory, PlacePlowKeepsGrainSpringStretch) {
    SceneParams scene = plowScene(TangentialModel::spring);
    World world(scene);
    world.prepareBed();
    world.step(100);
    const State before = world.captureState();
    ASSERT_FALSE(before.contactHistory.empty());
    world.placePlow();
    const State after = world.captureState();
    auto key = [](const ContactHistory& h) { return std::pair{std::min(h.idA, h.idB), std::max(h.idA, h.idB)}; };
    std::map<std::pair<std::int32_t, std::int32_t>, double> stretchAfter;
    for (const auto& h : after.contactHistory) stretchAfter[key(h)] = h.springStretch;
    int kept = 0, present = 0, total = 0;
    for (const auto& h : before.contactHistory) {
        if (h.idA < 0 || h.idB < 0) continue;  // grain-grain only
        ++total;
        const auto found = stretchAfter.find(key(h));
        if (found == stretchAfter.end()) continue;
        ++present;
        if (found->second == h.springStretch) ++kept;
    }
    EXPECT_EQ(kept, total) << kept << " of " << total << " grain-grain spring stretches unchanged by placePlow() ("
                           << present << " still present at all)";
}

TEST_F(StateFile, TruncatedFileThrows) {
    World world(plowScene(TangentialModel::regularizedCoulomb));
    world.prepareBed();
    saveState(world.captureState(), path("bed.state"));
    std::vector<char> bytes = readBytes(path("bed.state"));
    ASSERT_GT(bytes.size(), 100u);
    for (size_t keep : {bytes.size() - 1, bytes.size() / 2, size_t{30}, size_t{10}, size_t{0}}) {
        writeBytes(path("truncated.state"), std::vector<char>(bytes.begin(), bytes.begin() + static_cast<long>(keep)));
        EXPECT_THROW(loadState(path("truncated.state")), StateFileError) << "kept " << keep << " bytes";
    }
}

TEST_F(StateFile, CorruptFileThrows) {
    World world(plowScene(TangentialModel::regularizedCoulomb));
    world.prepareBed();
    saveState(world.captureState(), path("bed.state"));
    const std::vector<char> bytes = readBytes(path("bed.state"));
    // A flipped bit in the payload (checksum), in the magic, and in the version.
    for (size_t at : {bytes.size() / 2, size_t{0}, size_t{8}}) {
        std::vector<char> corrupt = bytes;
        corrupt[at] = static_cast<char>(corrupt[at] ^ 0x10);
        writeBytes(path("corrupt.state"), corrupt);
        EXPECT_THROW(loadState(path("corrupt.state")), StateFileError) << "flipped byte " << at;
    }
    EXPECT_THROW(loadState(path("missing.state")), StateFileError);
    EXPECT_THROW(saveState(world.captureState(), path("no-such-folder/bed.state")), StateFileError);
}

}  // namespace
}  // namespace furrow
