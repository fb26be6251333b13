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
#include "state_file_support.h"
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

// The plow modes: a free blade (its force F(n) and velocity travel in the state file) and an
// oscillating plow (the sine's time origin) resume bit-identically once at depth.
TEST_F(StateFile, FreeBladeResumeIsBitIdentical) {
    SceneParams scene = plowScene(TangentialModel::regularizedCoulomb);
    scene.plow.mode = PlowMode::free;
    scene.plow.bladeMass = 20.0;
    scene.plow.springStiffness = 10.0;
    scene.plow.springDamping = 2.0;
    expectBitIdenticalResume(scene, path("free.state"), 5000, 1500, false);
}

TEST_F(StateFile, OscillatingPlowResumeIsBitIdentical) {
    SceneParams scene = plowScene(TangentialModel::regularizedCoulomb);
    scene.plow.mode = PlowMode::oscillating;
    scene.plow.amplitude = 0.3;
    scene.plow.frequency = 1.0;
    expectBitIdenticalResume(scene, path("oscillating.state"), 5000, 1500, false);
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

namespace furrow {
namespace {

State smallPlowState() {
    World world(plowScene(TangentialModel::spring));
    world.prepareBed();
    world.placePlow();
    world.step(300);
    return world.captureState();
}

std::string refusal(const std::string& file) {
    try {
        loadState(file);
    } catch (const StateFileError& error) {
        return error.what();
    }
    return "";
}

// A state file written by version 2 (the fixed layout) reads into the same state as version 3.
TEST_F(StateFile, VersionTwoFilesStillRead) {
    const State saved = smallPlowState();
    testing::writeStateBytes(path("v2.state"), testing::wrapStatePayload(2, testing::legacyV2Payload(saved)));
    const State old = loadState(path("v2.state"));
    saveState(saved, path("v3.state"));
    const State current = loadState(path("v3.state"));
    EXPECT_EQ(stateHash(old), stateHash(saved));
    EXPECT_EQ(stateHash(current), stateHash(saved));
    EXPECT_EQ(old.contactHistory.size(), saved.contactHistory.size());
    EXPECT_EQ(current.listReferenceX, saved.listReferenceX);
    EXPECT_EQ(old.plow.targetTipY, saved.plow.targetTipY);
    EXPECT_EQ(current.plow.phase, saved.plow.phase);
    EXPECT_EQ(current.ledger.lastFrictionalPower, saved.ledger.lastFrictionalPower);
    EXPECT_EQ(current.plowedSurfaceHeight, saved.plowedSurfaceHeight);
}

// Version 4: the Gear integrator's history (gear_history) is in the file, so a Gear run resumed from a
// saved state continues bit-identically; a file without it (version 3, or another integrator's) restarts
// Gear's history from the forces, and a history of the wrong length is refused with its name.
TEST_F(StateFile, GearHistoryRoundTripsAndResumesExactly) {
    SceneParams scene = plowScene(TangentialModel::regularizedCoulomb);
    scene.numerics.integrator = Integrator::gear;
    scene.numerics.timeStepOverTau = 0.005;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    world.step(200);
    const State saved = world.captureState();
    ASSERT_FALSE(saved.gearHistory.empty());
    saveState(saved, path("gear.state"));
    const State loaded = loadState(path("gear.state"));
    EXPECT_EQ(loaded.gearHistory, saved.gearHistory);
    world.step(200);
    World resumed(scene);
    resumed.restoreState(loaded);
    resumed.step(200);
    EXPECT_EQ(stateHash(resumed.state()), stateHash(world.state()));

    State wrong = saved;
    wrong.gearHistory.pop_back();
    saveState(wrong, path("wrong.state"));
    EXPECT_NE(refusal(path("wrong.state")).find("gear_history"), std::string::npos) << refusal(path("wrong.state"));
}

// A newer version is refused with its number; a file that lacks a field of its version or has one this
// furrow does not know is refused naming the field (never read shifted). A field added in version 5
// (quiet_steps) may be missing from a version-4 file: it is read with the field's default.
TEST_F(StateFile, OtherVersionsAndFieldsAreNamed) {
    const State saved = smallPlowState();
    std::vector<char> file = stateFileBytes(saved);
    std::vector<char> payload(file.begin() + 20, file.end() - 8);
    // A version newer than this furrow's.
    const std::uint32_t newer = kStateFileVersion + 1;
    testing::writeStateBytes(path("newer.state"), testing::wrapStatePayload(newer, payload));
    EXPECT_NE(refusal(path("newer.state")).find("version " + std::to_string(newer)), std::string::npos)
        << refusal(path("newer.state"));
    // The last four records are version 6's scalars (the plow modes): 1 + name bytes, kind, count, a double.
    const std::vector<std::string> versionSix = {"plow.hold_start_time", "plow.blade_force_y",
                                                 "ledger.blade_damping_dissipation", "ledger.last_blade_damping_power"};
    size_t sixBytes = 0;
    for (const auto& name : versionSix) sixBytes += 1 + name.size() + 1 + 8 + 8;
    std::vector<char> fivePayload(payload.begin(), payload.end() - static_cast<std::ptrdiff_t>(sixBytes));
    std::vector<char> sixLacking(payload.begin(), payload.end() - (1 + 31 + 1 + 8 + 8));
    testing::writeStateBytes(path("v6-lacking.state"), testing::wrapStatePayload(6, sixLacking));
    EXPECT_NE(refusal(path("v6-lacking.state")).find("lacks the field 'ledger.last_blade_damping_power'"), std::string::npos)
        << refusal(path("v6-lacking.state"));
    testing::writeStateBytes(path("v5.state"), testing::wrapStatePayload(5, fivePayload));
    EXPECT_EQ(refusal(path("v5.state")), "");
    EXPECT_EQ(stateHash(loadState(path("v5.state"))), stateHash(saved));  // a fixed plow: the v6 fields are 0
    // Before them, quiet_steps (version 5; empty here): 1 + 11 name bytes, kind, count.
    ASSERT_TRUE(saved.quietSteps.empty());
    std::vector<char> withoutQuiet(fivePayload.begin(), fivePayload.end() - (1 + 11 + 1 + 8));
    testing::writeStateBytes(path("v5-lacking.state"), testing::wrapStatePayload(5, withoutQuiet));
    EXPECT_NE(refusal(path("v5-lacking.state")).find("lacks the field 'quiet_steps'"), std::string::npos)
        << refusal(path("v5-lacking.state"));
    testing::writeStateBytes(path("v4.state"), testing::wrapStatePayload(4, withoutQuiet));
    EXPECT_EQ(refusal(path("v4.state")), "");
    EXPECT_EQ(stateHash(loadState(path("v4.state"))), stateHash(saved));
    // Before it, avalanche_angle: 1 + 15 name bytes, kind, count, one double.
    std::vector<char> lacking(withoutQuiet.begin(), withoutQuiet.end() - (1 + 15 + 1 + 8 + 8));
    testing::writeStateBytes(path("lacking.state"), testing::wrapStatePayload(3, lacking));
    EXPECT_NE(refusal(path("lacking.state")).find("lacks the field 'avalanche_angle'"), std::string::npos)
        << refusal(path("lacking.state"));
    std::vector<char> extra = payload;
    const char record[] = {5, 'o', 'm', 'e', 'g', 'a', 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    extra.insert(extra.end(), record, record + sizeof record);
    testing::writeStateBytes(path("extra.state"), testing::wrapStatePayload(3, extra));
    EXPECT_NE(refusal(path("extra.state")).find("'omega'"), std::string::npos) << refusal(path("extra.state"));
}

// Issue 15, item 2: a valid checksum is not enough. Each defect, in a version-2 file (what furrow read
// before, where each of these crashed the engine) and in a version-3 file, is refused by loadState
// with a message naming it.
TEST_F(StateFile, ValidChecksumButBadContentIsRefused) {
    const State good = smallPlowState();
    for (const auto& defect : testing::stateDefects()) {
        State bad = good;
        defect.apply(bad);
        for (int version : {2, 3}) {
            const auto bytes = version == 2 ? testing::wrapStatePayload(2, testing::legacyV2Payload(bad)) : stateFileBytes(bad);
            testing::writeStateBytes(path("bad.state"), bytes);
            const std::string message = refusal(path("bad.state"));
            EXPECT_NE(message.find(defect.named), std::string::npos)
                << defect.what << " (version " << version << "): " << (message.empty() ? "accepted" : message);
        }
    }
}

// A header that declares more bytes than the file has (16 GiB here) is refused before allocating.
TEST_F(StateFile, DeclaredSizeIsCheckedAgainstTheFile) {
    std::vector<char> file = stateFileBytes(smallPlowState());
    const std::vector<char> payload(file.begin() + 20, file.end() - 8);
    testing::writeStateBytes(path("huge.state"), testing::wrapStatePayload(3, payload, std::uint64_t{1} << 34));
    EXPECT_NE(refusal(path("huge.state")).find("declares 17179869184 bytes"), std::string::npos) << refusal(path("huge.state"));
    // The same in a record: a count larger than the bytes left.
    std::vector<char> record = payload;
    const std::uint64_t count = std::uint64_t{1} << 61;
    std::memcpy(record.data() + 1 + 11 + 1, &count, sizeof count);  // the count of grain_count
    testing::writeStateBytes(path("count.state"), testing::wrapStatePayload(3, record));
    EXPECT_NE(refusal(path("count.state")).find("more than the file holds"), std::string::npos) << refusal(path("count.state"));
}

// What fits the file but not the scene is refused by restoreState, which leaves the world as it was.
TEST_F(StateFile, StateOutsideTheSceneIsRefusedByRestore) {
    const SceneParams scene = plowScene(TangentialModel::spring);
    const State good = smallPlowState();
    World world(scene);
    world.restoreState(good);
    const std::uint64_t before = stateHash(world.state());
    struct Case {
        const char* named;
        void (*apply)(State&);
    };
    const Case cases[] = {
        {"outside the domain", [](State& s) { s.x[3] = 1e3; }},
        {"outside the scene's grain radii", [](State& s) { s.radius[2] = 3.0; }},
        {"not on the blade", [](State& s) { s.plowDiskArc.back() = 1e3; }},
        {"array x", [](State& s) { s.x.pop_back(); }},
    };
    for (const auto& c : cases) {
        State bad = good;
        c.apply(bad);
        try {
            world.restoreState(bad);
            ADD_FAILURE() << c.named << ": accepted";
        } catch (const StateError& error) {
            EXPECT_NE(std::string(error.what()).find(c.named), std::string::npos) << error.what();
        }
        EXPECT_EQ(stateHash(world.state()), before);
    }
    SceneParams noPlow = scene;
    noPlow.plow.enabled = false;
    World plain(noPlow);
    EXPECT_THROW(plain.restoreState(good), StateError);
}

}  // namespace
}  // namespace furrow
