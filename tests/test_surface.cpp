// furrow tests — surface.csv (io/surface.h): a flat bed's profile is flat, the blade's window is left
// out of the road, the file reads back exactly, the space-time picture is written.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <unistd.h>

#include "furrow/world.h"
#include "surface.h"

namespace furrow {
namespace {

namespace fs = std::filesystem;

/// A row of equal grains side by side on a flat wall: a bed whose surface is exactly flat (h = 1 d).
SceneParams flatBedScene(bool withPlow) {
    SceneParams scene;
    scene.domain.length = 32.0;
    scene.domain.floor = FloorKind::flatWall;
    for (int i = 0; i < 32; ++i) scene.grains.explicitGrains.push_back({i + 0.5, 0.5, 0.5, 0, 0, 0});
    scene.plow.enabled = withPlow;
    scene.plow.bladeLength = 4.0;
    scene.plow.startX = 10.0;
    scene.plow.tipDepth = -0.5;  // above the bed: the blade touches nothing
    return scene;
}

TEST(Surface, FlatBedProfileIsFlat) {
    const SceneParams scene = flatBedScene(false);
    World world(scene);
    world.prepareBed();
    world.step(200);
    const int columns = surfaceColumns(scene);
    EXPECT_EQ(columns, 32);  // the first power of two with columns no wider than profile_bin_width = 1 d
    const LapProfile lap = measureLap(world.state(), scene, 0, columns);
    ASSERT_EQ(lap.height.size(), 32u);
    // Every column at the same height: 1 d less the grains' static overlap with the wall (~ m g / k_n, 6e-6 d).
    for (double h : lap.height) {
        EXPECT_NEAR(h, lap.height[0], 1e-12);
        EXPECT_NEAR(h, 1.0, 1e-4);
    }
    const RippleMeasure m = measureRipples(lap.height, scene.domain.length, lap.road);
    EXPECT_LT(m.amplitude, 1e-12);
    EXPECT_LT(m.modeAmplitude, 1e-12);
}

// With a plow, the columns from 3 d behind the tip to the blade's reach + 5 d ahead are not road.
TEST(Surface, TheBladeWindowIsNotRoad) {
    const SceneParams scene = flatBedScene(true);
    World world(scene);
    world.prepareBed();
    world.placePlow();
    const LapProfile lap = measureLap(world.state(), scene, 0, surfaceColumns(scene));
    const double reach = scene.plow.bladeLength * std::cos(scene.plow.angleOfAttack * std::numbers::pi / 180);
    for (int c = 0; c < 32; ++c) {
        const double offset = c + 0.5 - scene.plow.startX;
        const bool window = offset > -3.0 && offset < reach + 5.0;
        EXPECT_EQ(lap.road[static_cast<size_t>(c)], window ? 0 : 1) << "column " << c;
    }
}

TEST(Surface, CsvReadsBackExactlyAndThePictureIsWritten) {
    SurfaceRecord record;
    record.length = 48.0;
    record.columns = 16;
    for (int l = 0; l < 4; ++l) {
        LapProfile lap;
        lap.lap = l;
        lap.time = 12.345678901234567 * l;
        for (int c = 0; c < 16; ++c) {
            lap.height.push_back(4.0 + 0.1 * l * std::sin(2 * std::numbers::pi * 3 * c / 16.0) + 1e-13 * c);
            lap.road.push_back(c < 2 ? 0 : 1);
        }
        record.laps.push_back(lap);
    }
    const fs::path dir = fs::temp_directory_path() / ("furrow-surface-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream(dir / "surface.csv") << surfaceCsv(record);
    const SurfaceRecord back = readSurfaceCsv(dir / "surface.csv");
    ASSERT_EQ(back.laps.size(), 4u);
    EXPECT_EQ(back.columns, 16);
    EXPECT_NEAR(back.length, 48.0, 1e-12);
    for (size_t l = 0; l < 4; ++l) {
        EXPECT_EQ(back.laps[l].time, record.laps[l].time);
        EXPECT_EQ(back.laps[l].height, record.laps[l].height);
        EXPECT_EQ(back.laps[l].road, record.laps[l].road);
    }
    // Growth: amplitude 0.1 l / sqrt 2 on the road; ln grows like ln l (not exponential, but increasing).
    const SurfaceRipples ripples = analyzeSurface(back, 10.0);
    EXPECT_EQ(ripples.measures[2].dominantMode, 3);
    EXPECT_GT(ripples.growth.ratePerLap, 0.0);
    writeSurfacePicture(back, (dir / "surface.png").string(), 600, 400);
    EXPECT_GT(fs::file_size(dir / "surface.png"), 1000u);
    fs::remove_all(dir);
}

// summary.json's drift: laps of one pattern moved by c per lap (a band-limited profile, the blade's window
// the same columns each lap, as the run records it): every pair from lap 1 -> 2 on gives c, signed along the
// plow's motion (a plow moving to -x sees -c), the drift speed is c / lap time; smoothing leaves the
// shift as it is (it filters every lap alike).
TEST(Surface, DriftOfATravellingPatternIsItsShiftPerLap) {
    const double length = 64.0, c = 1.85, lapTime = 16.0;
    SurfaceRecord record;
    record.length = length;
    record.columns = 64;
    for (int l = 0; l < 6; ++l) {
        LapProfile lap;
        lap.lap = l;
        lap.time = lapTime * l;
        for (int i = 0; i < record.columns; ++i) {
            const double x = record.columnX(i) - c * l;
            lap.height.push_back(5.0 + 0.5 * std::sin(2 * std::numbers::pi * 2 * x / length) + 0.2 * std::sin(2 * std::numbers::pi * 5 * x / length + 1.0));
            lap.road.push_back(1);
        }
        record.laps.push_back(lap);
    }
    for (const double smoothing : {0.0, 1.5}) {
        const SurfaceRipples r = analyzeSurface(record, lapTime, smoothing, 1.0);
        ASSERT_EQ(r.driftPairs, 4) << smoothing;
        EXPECT_FALSE(r.drifts[0].valid);
        EXPECT_NEAR(r.drifts[1].shift, c, 1e-9) << smoothing;  // lap 0 -> 1 is listed, not averaged
        EXPECT_NEAR(r.driftPerLap, c, 1e-9) << smoothing;
        EXPECT_NEAR(r.driftPerLapError, 0.0, 1e-8) << smoothing;
        EXPECT_NEAR(r.driftCorrelation, 1.0, 1e-9) << smoothing;
        const std::string json = ripplesJson(r);
        EXPECT_NE(json.find("\"drift_pairs\": 4"), std::string::npos) << json;
        EXPECT_NE(json.find("\"drift\": [null, "), std::string::npos) << json;
    }
    EXPECT_NEAR(analyzeSurface(record, lapTime, 0.0, -1.0).driftPerLap, -c, 1e-9);
}

}  // namespace
}  // namespace furrow
