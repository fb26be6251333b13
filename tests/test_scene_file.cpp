// Scene files: parsing, every kind of bad input (with its line), round trips, the shipped scenes;
// and the output helpers (FFT, spectra, block averages, VTP) against analytic results.
#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include <toml++/toml.h>

#include "vti_reader.h"
#include "bed_file.h"
#include "build_info.h"
#include "furrow/analysis/spectrum.h"
#include "furrow/analysis/statistics.h"
#include "outputs.h"
#include "scene_file.h"
#include "scene_keys.h"

namespace furrow {
namespace {

/// The message of the SceneFileError that parsing (and checking) text raises; "" if none.
std::string errorOf(const std::string& text, bool check = true, bool allowUnstable = false) {
    try {
        const Scene scene = parseScene(text, "test.toml");
        if (check) checkScene(scene, allowUnstable);
    } catch (const SceneFileError& error) {
        return error.what();
    }
    return "";
}

std::string readText(const std::filesystem::path& path) {
    std::ifstream in(path);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

TEST(SceneFile, MalformedTomlNamesTheLine) {
    const auto message = errorOf("name = \"x\"\n[grains]\ncount = = 3\n");
    EXPECT_NE(message.find("test.toml:3:"), std::string::npos) << message;
    EXPECT_NE(message.find("malformed TOML"), std::string::npos) << message;
}

/// The message of the SceneFileError that loading the file raises; "" if none.
std::string loadErrorOf(const std::filesystem::path& path) {
    try {
        loadSceneFile(path.string());
    } catch (const SceneFileError& error) {
        return error.what();
    }
    return "";
}

TEST(SceneFile, AStateOrBinaryFileGivenForASceneSaysWhatItIs) {
    // A prepared bed or checkpoint passed where a scene goes (`furrow info bed.state`): named as a state
    // file, with where a state does go, not as the TOML parser's complaint about its first byte.
    const auto dir = std::filesystem::temp_directory_path() / "furrow_scene_not_text";
    std::filesystem::create_directories(dir);
    const auto statePath = dir / "bed.state";
    const std::vector<char> bytes = stateFileBytes(State{});
    std::ofstream(statePath, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    auto message = loadErrorOf(statePath);
    EXPECT_NE(message.find("bed.state: this is a furrow state file"), std::string::npos) << message;
    EXPECT_NE(message.find("bed.file ="), std::string::npos) << message;
    EXPECT_NE(message.find("--resume"), std::string::npos) << message;
    const auto binaryPath = dir / "picture.png";
    std::ofstream(binaryPath, std::ios::binary).write("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
    message = loadErrorOf(binaryPath);
    EXPECT_NE(message.find("picture.png: not a text file"), std::string::npos) << message;
    std::filesystem::remove_all(dir);
}

TEST(SceneFile, UnknownKeySuggestsTheNearest) {
    auto message = errorOf("[plow]\nspeed = 4\nangel = 30\n");
    EXPECT_NE(message.find("test.toml:3:"), std::string::npos) << message;
    EXPECT_NE(message.find("unknown key plow.angel; did you mean plow.angle?"), std::string::npos) << message;
    message = errorOf("[plwo]\nangle = 30\n");
    EXPECT_NE(message.find("did you mean plow?"), std::string::npos) << message;
    message = errorOf("[material]\nstifness = 1e4\n");
    EXPECT_NE(message.find("did you mean material.stiffness?"), std::string::npos) << message;
    message = errorOf("[[grains.list]]\nx = 1\nrdius = 0.5\n");
    EXPECT_NE(message.find("did you mean grains.list[0].radius?"), std::string::npos) << message;
}

TEST(SceneFile, WrongTypes) {
    auto message = errorOf("[material]\nstiffness = \"hard\"\n");
    EXPECT_NE(message.find("test.toml:2: material.stiffness must be a number, not a string"), std::string::npos) << message;
    message = errorOf("[grains]\ncount = 1.5\n");
    EXPECT_NE(message.find("test.toml:2: grains.count must be an integer"), std::string::npos) << message;
    message = errorOf("[plow]\nenabled = 1\n");
    EXPECT_NE(message.find("plow.enabled must be true or false"), std::string::npos) << message;
    message = errorOf("plow = 3\n");
    EXPECT_NE(message.find("plow must be a table"), std::string::npos) << message;
    message = errorOf("[domain]\nfloor = \"flat\"\n");
    EXPECT_NE(message.find("did you mean \"flat_wall\"?"), std::string::npos) << message;
}

TEST(SceneFile, OutOfRangeValuesNameFieldAndLine) {
    struct Case {
        const char* text;
        const char* expected;
    };
    const Case cases[] = {
        {"[material]\n\nstiffness = -1\n", "test.toml:3: material.stiffness = -1"},
        {"[material]\nfriction = -0.1\n", "test.toml:2: material.friction = -0.1"},
        {"[plow]\nangle = 0\n", "test.toml:2: plow.angle = 0"},
        {"[plow]\nangle = 180\n", "test.toml:2: plow.angle = 180"},
        {"[plow]\nangle = -30\n", "test.toml:2: plow.angle = -30"},
        {"[grains]\ncount = 0\n", "test.toml:2: grains.count = 0"},
        {"[grains]\npolydispersity = 2\n", "test.toml:2: grains.polydispersity = 2"},
        {"[grains]\npolydispersity = 1.0\n", "test.toml:2: grains.polydispersity = 1"},
        {"[domain]\nlength = -5\n", "test.toml:2: domain.length = -5"},
    };
    for (const auto& c : cases) {
        const auto message = errorOf(c.text);
        EXPECT_NE(message.find(c.expected), std::string::npos) << c.text << " -> " << message;
    }
}

TEST(SceneFile, EtaAndRestitutionTogetherAreRefused) {
    const auto message = errorOf("[material]\nrestitution = 0.8\neta = 7.085\n", false);
    EXPECT_NE(message.find("test.toml:3:"), std::string::npos) << message;
    EXPECT_NE(message.find("both given"), std::string::npos) << message;
}

TEST(SceneFile, UnstableTimeStepIsRefusedUnlessAllowed) {
    const std::string text = "[numerics]\ndt_over_tau = 0.5\n";
    const auto message = errorOf(text);
    EXPECT_NE(message.find("test.toml:2: numerics.dt_over_tau = 0.5 is past the velocity-Verlet stability limit"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("--allow-unstable"), std::string::npos);
    EXPECT_EQ(errorOf(text, true, true), "");
}

TEST(SceneFile, OverlappingExplicitGrainsAreRefused) {
    const auto message = errorOf("[domain]\nfloor = \"none\"\n[[grains.list]]\nx = 1\ny = 1\n[[grains.list]]\nx = 1.5\ny = 1\n");
    EXPECT_NE(message.find("test.toml:3: grains.list[0] and grains.list[1] (line 6) overlap by 0.5 d"), std::string::npos)
        << message;
    // Across the periodic boundary too.
    const auto wrapped = errorOf("[domain]\nlength = 10\n[[grains.list]]\nx = 0.2\n[[grains.list]]\nx = 9.6\n");
    EXPECT_NE(wrapped.find("overlap"), std::string::npos) << wrapped;
}

// Issue 14, item 16: a listed grain overlapping the flat wall is refused with the grain and the overlap
// (it used to start with a kinetic energy of 212, or blame dt).
TEST(SceneFile, ListedGrainOverlappingTheFlatWallIsRefused) {
    const std::string wall = "[domain]\nfloor = \"flat_wall\"\n[plow]\nenabled = false\n";
    const auto message = errorOf(wall + "[[grains.list]]\nx = 1\ny = 2\n[[grains.list]]\nx = 3\ny = 0.35\n");
    EXPECT_NE(message.find("test.toml:8: grains.list[1].y = 0.35: the grain overlaps the flat wall by 0.15 d"), std::string::npos)
        << message;
    EXPECT_EQ(errorOf(wall + "[[grains.list]]\nx = 1\ny = 0.5\n"), "");  // touching is fine
    // The engine refuses it too (for scenes built without a file).
    Scene scene = parseScene(wall + "[[grains.list]]\nx = 1\ny = 0.5\n", "t.toml");
    scene.params.grains.explicitGrains[0].y = 0.2;
    World world(scene.params);
    try {
        world.prepareBed();
        ADD_FAILURE() << "the engine accepted a grain 0.3 d into the wall";
    } catch (const ParameterError& error) {
        EXPECT_NE(std::string(error.what()).find("overlaps the flat wall by 0.3 d"), std::string::npos) << error.what();
    }
}

TEST(SceneFile, ParsesEveryParameter) {
    const Scene scene = parseScene(R"(
name = "all"
[grains]
count = 321
polydispersity = 0.1
[material]
stiffness = 2e4
eta = 7.085
friction = 0.4
tangential_damping = 50
tangential_model = "spring"
tangential_stiffness_ratio = 0.3
[domain]
length = 40
gravity = 0.5
floor = "flat_wall"
[numerics]
dt_over_tau = 0.02
skin = 0.2
sort_interval = 5
threads = 3
max_overlap_fraction = 0.7
[preparation]
seed = 42
drop_packing_fraction = 0.4
drop_speed = 0.3
settled_kinetic_energy = 1e-3
max_settle_time = 50
[plow]
enabled = true
length = 8
angle = 60
disk_diameter = 0.2
disk_spacing = 0.4
speed = 3
tip_depth = 2
start_clearance = 0.5
lowering_speed = 0.5
start_x = 3
hold_time = 20
[measurement]
profile_bin_width = 0.5
profile_interval = 10
avalanche_angle = 30
contact_gap_tolerance = 1.5
[run]
total_time = 25
sample_interval = 7
checkpoint_interval = 1000
snapshot_interval = 500
steady_state_start = 5
steady_state_end = 20
error_blocks = 8
[bed]
file = "beds/b.state"
)",
                                   "all.toml", "/data");
    const auto& s = scene.params;
    EXPECT_EQ(s.name, "all");
    EXPECT_EQ(s.grains.count, 321);
    EXPECT_EQ(s.grains.polydispersity, 0.1);
    EXPECT_EQ(s.material.stiffness, 2e4);
    EXPECT_EQ(*s.material.eta, 7.085);
    EXPECT_FALSE(s.material.restitution);
    EXPECT_EQ(s.material.friction, 0.4);
    EXPECT_EQ(s.material.tangentialDamping, 50);
    EXPECT_EQ(s.material.tangentialModel, TangentialModel::spring);
    EXPECT_EQ(s.material.tangentialStiffnessRatio, 0.3);
    EXPECT_EQ(s.domain.length, 40);
    EXPECT_EQ(s.domain.gravity, 0.5);
    EXPECT_EQ(s.domain.floor, FloorKind::flatWall);
    EXPECT_EQ(s.numerics.timeStepOverTau, 0.02);
    EXPECT_EQ(s.numerics.skin, 0.2);
    EXPECT_EQ(s.numerics.sortInterval, 5);
    EXPECT_EQ(s.numerics.threads, 3);
    EXPECT_EQ(s.numerics.maxOverlapFraction, 0.7);
    EXPECT_EQ(s.preparation.seed, 42u);
    EXPECT_EQ(s.preparation.dropPackingFraction, 0.4);
    EXPECT_EQ(s.preparation.dropSpeed, 0.3);
    EXPECT_EQ(s.preparation.settledKineticEnergy, 1e-3);
    EXPECT_EQ(s.preparation.maxSettleTime, 50);
    EXPECT_TRUE(s.plow.enabled);
    EXPECT_EQ(s.plow.bladeLength, 8);
    EXPECT_EQ(s.plow.angleOfAttack, 60);
    EXPECT_EQ(s.plow.diskDiameter, 0.2);
    EXPECT_EQ(s.plow.diskSpacingFraction, 0.4);
    EXPECT_EQ(s.plow.speed, 3);
    EXPECT_EQ(s.plow.tipDepth, 2);
    EXPECT_EQ(s.plow.startClearance, 0.5);
    EXPECT_EQ(s.plow.loweringSpeed, 0.5);
    EXPECT_EQ(s.plow.startX, 3);
    EXPECT_EQ(s.measurement.profileBinWidth, 0.5);
    EXPECT_EQ(s.measurement.profileInterval, 10);
    EXPECT_EQ(s.measurement.defaultAvalancheAngle, 30);
    EXPECT_EQ(s.measurement.contactGapTolerance, 1.5);
    const auto& r = scene.run;
    EXPECT_EQ(*r.holdTime, 20);
    EXPECT_EQ(r.totalTime, 25);
    EXPECT_EQ(r.sampleInterval, 7);
    EXPECT_EQ(r.checkpointInterval, 1000);
    EXPECT_EQ(r.snapshotInterval, 500);
    EXPECT_EQ(*r.steadyStateStart, 5);
    EXPECT_EQ(*r.steadyStateEnd, 20);
    EXPECT_EQ(r.errorBlocks, 8);
    EXPECT_EQ(r.bedFile, "/data/beds/b.state");
    EXPECT_EQ(scene.keyLines.at("plow.angle"), 32);

    // Round trip: written out and read back, the same scene and the same text.
    const std::string once = sceneToToml(scene);
    const Scene again = parseScene(once, "again.toml");
    EXPECT_EQ(sceneToToml(again), once);
    EXPECT_EQ(again.params.plow.angleOfAttack, 60);
    EXPECT_EQ(*again.params.material.eta, 7.085);
    EXPECT_EQ(again.params.material.tangentialModel, TangentialModel::spring);
    EXPECT_EQ(again.run.bedFile, "/data/beds/b.state");
    EXPECT_EQ(*again.run.steadyStateStart, 5);
}

TEST(SceneFile, ExplicitGrainsRoundTrip) {
    const Scene scene = parseScene("[[grains.list]]\nx = 1.25\ny = 2\nradius = 0.4\nvx = 0.1\nvy = -0.2\nspin = 3\n"
                                   "[[grains.list]]\nx = 3\ny = 2\n",
                                   "g.toml");
    ASSERT_EQ(scene.params.grains.explicitGrains.size(), 2u);
    const Scene again = parseScene(sceneToToml(scene), "again.toml");
    ASSERT_EQ(again.params.grains.explicitGrains.size(), 2u);
    const auto& g = again.params.grains.explicitGrains[0];
    EXPECT_EQ(g.x, 1.25);
    EXPECT_EQ(g.y, 2);
    EXPECT_EQ(g.radius, 0.4);
    EXPECT_EQ(g.vx, 0.1);
    EXPECT_EQ(g.vy, -0.2);
    EXPECT_EQ(g.spin, 3);
    EXPECT_EQ(again.params.grains.explicitGrains[1].radius, 0.5);
    EXPECT_FALSE(again.run.steadyStateStart);  // "auto" survives
}

// Issue 15, item 6: strings come back exactly, whatever they hold (newlines, quotes of both kinds,
// three single quotes, backslashes, tabs, control characters, non-ASCII), in the name and the bed file.
TEST(SceneFile, NastyStringsRoundTripExactly) {
    const std::vector<std::string> nasty = {"\nx",        "a'''b\nc",      "'''",           "\"\"\"",  "x\"\"\"\n'''y",
                                            "back\\slash", "tab\there",     "cr\r\nlf",      "\x01\x1f\x7f",
                                            "trailing\\",  "caf\xc3\xa9 \xe2\x88\x9a", " lead and trail ", "#not a comment",
                                            "[grains]\ncount = 5"};
    for (const auto& text : nasty) {
        Scene scene;
        scene.params.name = text;
        scene.run.bedFile = "/beds/" + text + ".state";
        const std::string toml = sceneToToml(scene);
        Scene again;
        try {
            again = parseScene(toml, "again.toml");
        } catch (const SceneFileError& error) {
            ADD_FAILURE() << "cannot read back the scene named " << ::testing::PrintToString(text) << ": " << error.what() << "\n" << toml;
            continue;
        }
        EXPECT_EQ(again.params.name, text) << toml;
        EXPECT_EQ(again.run.bedFile, scene.run.bedFile) << toml;
        EXPECT_EQ(again.params.grains.count, scene.params.grains.count) << toml;
        EXPECT_EQ(sceneToToml(again), toml);
    }
}

// A --set value cannot carry TOML of its own: a newline (or any control character) is refused.
TEST(SceneFile, OverridesWithControlCharactersAreRefused) {
    for (const std::string& item : std::vector<std::string>{"run.total_time=1\n[grains]\ncount=5", "name=a\rb", std::string("name=a\0b", 8), "name=\x1b[31m"}) {
        try {
            const Scene scene = parseScene("", "s.toml", ".", {item});
            ADD_FAILURE() << ::testing::PrintToString(item) << " accepted (grains.count " << scene.params.grains.count << ")";
        } catch (const SceneFileError& error) {
            EXPECT_NE(std::string(error.what()).find("control character"), std::string::npos) << error.what();
        }
    }
    EXPECT_EQ(parseScene("", "s.toml", ".", {"run.total_time =\t5"}).run.totalTime, 5.0);
}

// Issue 15, item 5: values that ran 0 steps, made a 1x1 grid, died in bad_alloc or overflowed an int
// are refused with the bound and the key's line; an empty grains.list is refused, not a default bed.
TEST(SceneFile, ValuesBeyondWhatTheMachineHoldsAreRefused) {
    struct Case {
        const char* text;
        const char* expected;
    };
    const Case cases[] = {
        {"[run]\ntotal_time = 1e300\n", "test.toml:2: run.total_time = 1e+300 is"},
        {"[plow]\nhold_time = 1e200\n", "test.toml:2: plow.hold_time = 1e+200 is"},
        {"[fields]\ncell_size = 1e-300\n", "test.toml:2: fields.cell_size = 1e-300 makes a grid of"},
        {"[fields]\ncell_size = 2.3e-9\n", "test.toml:2: fields.cell_size = 2.3e-09 makes a grid of"},
        {"[grains]\ncount = 2147483647\n", "test.toml:2: grains.count = 2147483647: must be in [1, 8388608]"},
        {"[grains]\ncount = 1000000000\n", "test.toml:2: grains.count = 1000000000: must be in [1, 8388608]"},
        {"[domain]\nlength = 1e300\n", "test.toml:2: domain.length = 1e+300"},
        {"[grains]\nlist = []\n", "test.toml:2: grains.list is empty"},
    };
    for (const auto& c : cases) {
        const auto message = errorOf(c.text);
        EXPECT_NE(message.find(c.expected), std::string::npos) << c.text << " -> " << message;
    }
    EXPECT_EQ(errorOf("[run]\ntotal_time = 1e6\n"), "");  // 4.5e10 steps: long, but a run
}

// The memory estimate: a scene that needs more than the machine has is refused with the estimate.
TEST(SceneFile, SceneLargerThanTheMachineIsRefusedWithTheEstimate) {
    const std::string text = "[grains]\ncount = 8000000\n[domain]\nlength = 9000\n"
                             "[fields]\nframe = \"lab\"\nx_min = 0\nx_max = 8000\ny_min = 0\ny_max = 480\ncell_size = 1\n";
    const Scene scene = parseScene(text, "test.toml");
    const double need = estimatedSceneBytes(scene, makeModel(scene.params)), have = physicalMemoryBytes();
    ASSERT_GT(have, 0.0);
    const Scene small = parseScene("[grains]\ncount = 1000\n", "small.toml");
    EXPECT_LT(estimatedSceneBytes(small, makeModel(small.params)), 1e7);
    EXPECT_GT(need, 8e6 * 1024);
    if (need <= have) GTEST_SKIP() << "this machine holds " << have << " bytes, more than the largest scene (" << need << ")";
    const auto message = errorOf(text);
    EXPECT_NE(message.find("test.toml:"), std::string::npos) << message;
    EXPECT_NE(message.find("the scene needs about"), std::string::npos) << message;
    EXPECT_NE(message.find("GiB of memory"), std::string::npos) << message;
}

// The key reference in docs/ is what the schema generates (`furrow keys > docs/SCENE_KEYS.md`).
TEST(SceneKeys, CommittedReferenceIsTheGeneratedOne) {
    const std::string committed = readText(std::filesystem::path(FURROW_SOURCE_DIR) / "docs" / "SCENE_KEYS.md");
    EXPECT_TRUE(committed == sceneKeysMarkdown()) << "docs/SCENE_KEYS.md is stale: run furrow keys > docs/SCENE_KEYS.md";
}

// The schema drives parsing, writing and the lookup: every key written for a scene with every
// section on parses back to the same text, each written key is in the table, and the lookup gives
// the doc, unit and range the app shows.
TEST(SceneKeys, TableCoversEveryWrittenKeyAndTheLookupWorks) {
    Scene scene = parseScene("[material]\nrestitution = 0.7\n[plow]\nhold_time = 5\n[run]\nsteady_state_end = 50\n"
                             "[bed]\nfile = \"/beds/b.state\"\n[fields]\nstart = 3\n",
                             "all.toml");
    const std::string text = sceneToToml(scene);
    EXPECT_EQ(sceneToToml(parseScene(text, "again.toml")), text);
    const toml::table written = toml::parse(text);
    int keys = 0;
    for (auto&& [section, node] : written) {
        if (!node.is_table()) {
            EXPECT_NE(findSceneKey(section.str()), nullptr) << section.str();
            ++keys;
            continue;
        }
        for (auto&& [key, value] : *node.as_table()) {
            const std::string dotted = std::string(section.str()) + "." + std::string(key.str());
            EXPECT_NE(findSceneKey(dotted), nullptr) << dotted;
            ++keys;
        }
    }
    EXPECT_GT(keys, 50);
    const SceneKey* angle = findSceneKey("plow.angle");
    ASSERT_NE(angle, nullptr);
    EXPECT_EQ(angle->unit, "degrees");
    EXPECT_EQ(angle->range.text(), "in (0, 180)");
    EXPECT_EQ(angle->defaultText, "45.0");
    EXPECT_FALSE(angle->doc.empty());
    EXPECT_TRUE(angle->range.contains(90) && !angle->range.contains(180) && !angle->range.contains(std::nan("")));
    ASSERT_NE(findSceneKey("grains.list[7].radius"), nullptr);
    EXPECT_EQ(findSceneKey("grains.list[7].radius")->name, "grains.list[].radius");
    EXPECT_EQ(findSceneKey("plow.angel"), nullptr);
}

// The engine names a parameter by its C++ member; the file's message names its key, at its line, with
// the same rule (the range object of furrow/params.h, one for both).
TEST(SceneFile, EngineErrorsNameTheKey) {
    Scene scene = parseScene("[plow]\nangle = 45\nlength = 3\n[domain]\nlength = 20\n", "t.toml");
    scene.params.plow.angleOfAttack = 200;
    try {
        validateScene(scene.params);
        ADD_FAILURE() << "an angle of 200 degrees was accepted";
    } catch (const ParameterError& error) {
        EXPECT_EQ(std::string(error.what()), "plow.angleOfAttack = 200: must be in (0, 180)");
        EXPECT_EQ(sceneKeyOf(error.field()), "plow.angle");
        EXPECT_EQ(sceneErrorText(scene, error), "t.toml:2: plow.angle = 200: must be in (0, 180)");
    }
    scene.params.plow.angleOfAttack = 45;
    scene.params.plow.bladeLength = 15;  // longer than half the domain: a rule across two keys
    try {
        validateScene(scene.params);
        ADD_FAILURE() << "a blade longer than half the domain was accepted";
    } catch (const ParameterError& error) {
        EXPECT_EQ(sceneErrorText(scene, error), "t.toml:3: plow.length = 15: must be shorter than half the domain length (10 d)");
    }
    // A listed grain: its index and member.
    Scene listed = parseScene("[domain]\nfloor = \"flat_wall\"\nlength = 20\n[plow]\nenabled = false\n[[grains.list]]\nx = 1\ny = 2\n"
                              "[[grains.list]]\nx = 3\ny = 2\n", "t.toml");
    listed.params.grains.explicitGrains[1].radius = 7;
    try {
        validateScene(listed.params);
        ADD_FAILURE() << "a radius of 7 d was accepted";
    } catch (const ParameterError& error) {
        EXPECT_EQ(sceneKeyOf(error.field()), "grains.list[1].radius");
        EXPECT_NE(sceneErrorText(listed, error).find("grains.list[1].radius = 7: must be in (0.05, 5) d"), std::string::npos)
            << sceneErrorText(listed, error);
    }
}

// The table's ranges and the engine's own checks agree at every bound: a value just inside is
// accepted by both, just outside refused by both (the engine keeps its checks for callers without
// a scene file; the table words the file's messages).
TEST(SceneKeys, TableRangesAgreeWithTheEngine) {
    int checked = 0;
    for (const auto& key : sceneKeys()) {
        if (key.type != SceneKeyType::number && key.type != SceneKeyType::integer) continue;
        if (key.name.rfind("run.", 0) == 0 || key.name.rfind("fields.", 0) == 0 || key.name.rfind("grains.list", 0) == 0 ||
            key.name == "plow.hold_time" || key.name == "preparation.seed")
            continue;  // not engine parameters
        for (const bool lower : {true, false}) {
            if (lower ? !key.range.hasMin() : !key.range.hasMax()) continue;
            const double bound = lower ? key.range.min : key.range.max;
            const bool open = lower ? key.range.minOpen : key.range.maxOpen;
            const double step = key.type == SceneKeyType::integer ? 1.0 : std::max(1e-9, std::fabs(bound) * 1e-9);
            const double outside = open ? bound : bound + (lower ? -step : step);
            const double inside = open ? bound + (lower ? step : -step) : bound;
            for (const auto& [value, ok] : {std::pair{inside, true}, std::pair{outside, false}}) {
                std::vector<std::string> sets = {"plow.length=3", "domain.length=100"};
                if (key.condition.find("spring") != std::string::npos) sets.push_back("material.tangential_model=spring");
                if (key.condition.find("adaptive") != std::string::npos) sets.push_back("numerics.activity=adaptive");
                if (key.condition.find("oscillating") != std::string::npos) sets.push_back("plow.mode=oscillating");
                if (key.condition.find("\"free\"") != std::string::npos) sets.push_back("plow.mode=free");
                Scene scene = parseScene("", "t.toml", ".", sets);
                setSceneNumber(scene, key.name, value);
                std::string fileError, engineError, engineKey;
                try {
                    (void)parseScene(sceneToToml(scene), "t.toml");
                } catch (const SceneFileError& error) {
                    fileError = error.what();
                }
                try {
                    validateScene(scene.params);
                } catch (const ParameterError& error) {
                    engineError = error.what();
                    engineKey = sceneKeyOf(error.field());
                }
                const std::string what = key.name + " = " + std::to_string(value);
                if (ok) {
                    EXPECT_EQ(fileError, "") << what;
                    // (another key's rule may refuse it, e.g. plow.length < domain.length / 2)
                    EXPECT_NE(engineKey, key.name) << what << ": " << engineError;
                } else {
                    EXPECT_NE(fileError.find(key.name + " = "), std::string::npos) << what << ": " << fileError;
                    EXPECT_NE(engineError, "") << what << ": the engine accepts what the table refuses";
                    EXPECT_EQ(engineKey, key.name) << what << ": the engine's error names another parameter: " << engineError;
                }
                ++checked;
            }
        }
    }
    EXPECT_GT(checked, 40);
}

TEST(SceneFile, ShippedScenesParseAndCheck) {
    const std::filesystem::path dir = std::filesystem::path(FURROW_SOURCE_DIR) / "assets" / "scenes";
    int count = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
        if (entry.path().extension() != ".toml") continue;
        SCOPED_TRACE(entry.path().string());
        const Scene scene = loadSceneFile(entry.path().string());
        EXPECT_NO_THROW(checkScene(scene, false));
        ++count;
    }
    EXPECT_GE(count, 5);
    const Scene paper = loadSceneFile((dir / "paper.toml").string());
    EXPECT_EQ(paper.params.domain.length, 500);
    EXPECT_EQ(paper.params.grains.count, 20000);
    EXPECT_EQ(paper.params.plow.angleOfAttack, 45);
    EXPECT_EQ(paper.params.plow.speed, 4);
    // The binary embeds the default scene verbatim.
    EXPECT_EQ(std::string(defaultSceneText()), readText(dir / "default.toml"));
    // The paper's scene writes the Fig. 7 fields around the mound, in the plow frame, from the steady state.
    EXPECT_TRUE(paper.run.fields.enabled);
    EXPECT_EQ(paper.run.fields.frame, CoarseGrainFrame::plow);
    EXPECT_EQ(paper.run.fields.xMin, -10);
    EXPECT_EQ(paper.run.fields.xMax, 40);
    EXPECT_FALSE(paper.run.fields.start.has_value());
    EXPECT_TRUE(loadSceneFile((dir / "default.toml").string()).run.fields.enabled);
}

/// The default scene's first line says how many grains and how long a bed it has: it must say what the
/// keys below it say (it said 1200 grains and L = 60 d after they had become 1500 and 100).
TEST(SceneFile, DefaultSceneHeaderMatchesItsKeys) {
    const std::string text = defaultSceneText();
    const Scene scene = parseScene(text, "default.toml");
    const std::string header = text.substr(0, text.find('\n'));
    char grains[64], length[64];
    std::snprintf(grains, sizeof grains, "%d grains", scene.params.grains.count);
    std::snprintf(length, sizeof length, "L = %g d", scene.params.domain.length);
    EXPECT_NE(header.find(grains), std::string::npos) << header;
    EXPECT_NE(header.find(length), std::string::npos) << header;
}

TEST(SceneFile, FieldsSectionParsesChecksAndRoundTrips) {
    const std::string text = "[fields]\nframe = \"lab\"\nkernel = \"lucy\"\nwidth = 2.0\ncell_size = 0.25\nx_min = 5\n"
                             "x_max = 25\ny_min = 0\ny_max = 10\nsample_interval = 300\nstart = 12.5\n";
    const Scene scene = parseScene(text, "test.toml");
    const auto& f = scene.run.fields;
    EXPECT_TRUE(f.enabled);  // a [fields] section turns them on
    EXPECT_EQ(f.frame, CoarseGrainFrame::lab);
    EXPECT_EQ(f.kernel, CoarseGrainKernel::lucy);
    EXPECT_EQ(f.width, 2.0);
    EXPECT_EQ(f.sampleInterval, 300);
    ASSERT_TRUE(f.start.has_value());
    EXPECT_EQ(*f.start, 12.5);
    const auto grid = fieldGrid(f, 7.0);
    EXPECT_EQ(grid.nx, 80);
    EXPECT_EQ(grid.ny, 40);
    EXPECT_EQ(grid.originX, 5.0);
    EXPECT_EQ(grid.originY, 0.0);  // lab frame: absolute
    EXPECT_EQ(fieldGrid(parseScene("[fields]\ny_min = -4\n", "t").run.fields, 7.0).originY, 3.0);  // plow: from the tip
    const Scene again = parseScene(sceneToToml(scene), "again.toml");
    EXPECT_EQ(again.run.fields.kernel, CoarseGrainKernel::lucy);
    EXPECT_EQ(again.run.fields.xMax, 25.0);
    EXPECT_EQ(*again.run.fields.start, 12.5);
    EXPECT_FALSE(parseScene("[fields]\nenabled = false\n", "t").run.fields.enabled);
    EXPECT_FALSE(parseScene("", "t").run.fields.enabled);
    EXPECT_FALSE(parseScene("[fields]\nstart = \"steady\"\n", "t").run.fields.start.has_value());

    auto expect = [](const std::string& bad, const std::string& part) {
        const auto message = errorOf(bad, false);
        EXPECT_NE(message.find(part), std::string::npos) << bad << " -> " << message;
    };
    expect("[fields]\nwidht = 1\n", "test.toml:2: unknown key fields.widht; did you mean fields.width?");
    expect("[fields]\nframe = \"plough\"\n", "did you mean \"plow\"?");
    expect("[fields]\nkernel = \"gauss\"\n", "did you mean \"gaussian\"?");
    expect("[fields]\nwidth = 0\n", "test.toml:2: fields.width = 0");
    expect("[fields]\nx_min = 5\nx_max = 5\n", "test.toml:3: fields.x_max must be larger than fields.x_min");
    expect("[fields]\nx_max = 100\n", "wider than domain.length");
    expect("[domain]\nlength = 10\n[fields]\nx_min = 0\nx_max = 10\nwidth = 2\n", "must be below domain.length / 2");
    expect("[plow]\nenabled = false\n[fields]\n", "needs a plow");
    expect("[fields]\nstart = \"soon\"\n", "must be a time or \"steady\"");
    expect("[fields]\nsample_interval = 0\n", "at least 1 step");
}

TEST(SceneFile, OverridesApplyOverTheFileAndAreChecked) {
    const std::string text = "[plow]\nangle = 45.0\n[run]\ntotal_time = 60\n";
    const Scene scene = parseScene(text, "test.toml", ".", {"run.total_time=5", "plow.angle = 30", "fields.frame=lab",
                                                             "domain.floor=flat_wall", "name=\"renamed\""});
    EXPECT_EQ(scene.run.totalTime, 5.0);
    EXPECT_EQ(scene.params.plow.angleOfAttack, 30.0);
    EXPECT_EQ(scene.params.domain.floor, FloorKind::flatWall);  // a bare word is a string
    EXPECT_TRUE(scene.run.fields.enabled);
    EXPECT_EQ(scene.run.fields.frame, CoarseGrainFrame::lab);
    EXPECT_EQ(scene.params.name, "renamed");
    auto error = [&](const std::string& item) {
        try {
            checkScene(parseScene(text, "test.toml", ".", {item}), false);
        } catch (const SceneFileError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    EXPECT_EQ(error("plow.angel=30"), "test.toml: --set plow.angel=30: unknown key plow.angel; did you mean plow.angle?");
    EXPECT_EQ(error("run.total_time=\"long\""), "test.toml: --set run.total_time=\"long\": run.total_time must be a number, not a string");
    EXPECT_NE(error("material.friction=-1").find("test.toml: --set material.friction: material.friction = -1"), std::string::npos)
        << error("material.friction=-1");
    EXPECT_NE(error("=3").find("expected KEY=VALUE"), std::string::npos);
    EXPECT_NE(error("run..x=3").find("--set run..x=3"), std::string::npos) << error("run..x=3");
}

TEST(Outputs, FftMatchesTheDefinition) {
    const size_t n = 64;
    std::vector<std::complex<double>> data(n);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    for (auto& z : data) z = {u(rng), u(rng)};
    auto transformed = data;
    fft(transformed);
    for (size_t k = 0; k < n; k += 7) {
        std::complex<double> direct = 0;
        for (size_t j = 0; j < n; ++j)
            direct += data[j] * std::polar(1.0, -2 * std::numbers::pi * static_cast<double>(j * k) / static_cast<double>(n));
        EXPECT_NEAR(std::abs(transformed[k] - direct), 0.0, 1e-12);
    }
    fft(transformed, true);
    for (size_t j = 0; j < n; ++j) EXPECT_NEAR(std::abs(transformed[j] / static_cast<double>(n) - data[j]), 0.0, 1e-13);
}

TEST(Outputs, SpectrumOfASineAndOfBrownNoise) {
    // A sine of amplitude A: the PSD peaks at its frequency and integrates to A²/2.
    const double dt = 0.01, f0 = 5.0, amplitude = 2.0;
    std::vector<double> sine(8192);
    for (size_t i = 0; i < sine.size(); ++i) sine[i] = amplitude * std::sin(2 * std::numbers::pi * f0 * dt * static_cast<double>(i));
    const auto spectrum = powerSpectrum(sine, dt);
    ASSERT_GT(spectrum.segments, 1);
    const auto peak = std::max_element(spectrum.power.begin(), spectrum.power.end()) - spectrum.power.begin();
    const double df = spectrum.frequency[1];
    EXPECT_NEAR(spectrum.frequency[peak], f0, df);
    double integral = 0;
    for (double p : spectrum.power) integral += p * df;
    EXPECT_NEAR(integral, amplitude * amplitude / 2, 0.02 * amplitude * amplitude / 2);

    // A random walk has P ~ 1/f²: the fitted slope is -2 within 0.3 (finite record, Hann leakage).
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal;
    std::vector<double> walk(1 << 15);
    double x = 0;
    for (auto& w : walk) w = (x += normal(rng));
    EXPECT_NEAR(spectralSlope(powerSpectrum(walk, dt)), -2.0, 0.3);
    // White noise: slope 0 within 0.2.
    std::vector<double> white(1 << 15);
    for (auto& w : white) w = normal(rng);
    EXPECT_NEAR(spectralSlope(powerSpectrum(white, dt)), 0.0, 0.2);
}

TEST(Outputs, BlockAverageOfIndependentSamples) {
    // For independent unit-variance samples the error is 1/sqrt(n) (within 30 % for 20 blocks).
    std::mt19937_64 rng(11);
    std::normal_distribution<double> normal(3.0, 1.0);
    std::vector<double> values(20000);
    for (auto& v : values) v = normal(rng);
    const auto average = blockAverage(values, 20);
    EXPECT_NEAR(average.mean, 3.0, 0.03);
    EXPECT_NEAR(average.error, 1 / std::sqrt(20000.0), 0.3 / std::sqrt(20000.0));
    // A transient then a plateau: MSER cuts the transient.
    std::vector<double> transient(2000);
    for (size_t i = 0; i < transient.size(); ++i) transient[i] = (i < 400 ? 50.0 * (1.0 - static_cast<double>(i) / 400) : 0.0) + normal(rng);
    const size_t cut = mserTruncation(transient);
    EXPECT_GE(cut, 300u);
    EXPECT_LE(cut, 600u);
}

TEST(Outputs, VtpHasEveryBodyAndTheWorldsContactCounts) {
    State state;
    state.grainCount = 3;
    state.floorCount = 0;
    state.plowDiskCount = 1;
    state.x = {0.3, 1.2, 9.5, 5.0};
    state.y = {1.0, 1.0, 1.0, 5.0};
    state.vx = {0.5, 0, 0, 4};
    state.vy = {0, 0, 0, 0};
    state.spin = {0, 1, 0, 0};
    state.radius = {0.5, 0.5, 0.5, 0.05};
    state.grainId = {2, 0, 1};
    // Counts come from World::contactCounts; the file lists bodies in grain-id order (ids 2, 0, 1 here).
    const std::vector<std::int32_t> counts = {2, 1, 1, 0};
    const std::string text = vtpText(state, 10.0, counts);
    EXPECT_THROW(vtpText(state, 10.0, std::vector<std::int32_t>{1, 2}), std::invalid_argument);
    // Binary (appended raw): read back with the tests' reader.
    const std::string path = (std::filesystem::temp_directory_path() / "furrow_outputs_test.vtp").string();
    std::ofstream(path, std::ios::binary) << text;
    const auto vtp = furrow::testing::readVtp(path);
    EXPECT_EQ(vtp.format, "appended");
    EXPECT_EQ(vtp.points, 4);
    ASSERT_EQ(vtp.pointData.count("contact_count"), 1u);
    EXPECT_EQ(vtp.pointData.at("contact_count").values, (std::vector<double>{1, 1, 2, 0}));
    EXPECT_EQ(vtp.pointData.at("id").values, (std::vector<double>{0, 1, 2, -1}));
    EXPECT_EQ(vtp.pointData.at("kind").values, (std::vector<double>{0, 0, 0, 2}));
    for (const char* name : {"radius", "velocity", "spin", "contact_count", "id", "kind"})
        EXPECT_EQ(vtp.pointData.count(name), 1u) << name;
}

}  // namespace
}  // namespace furrow
