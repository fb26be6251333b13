// The renderer and `furrow render`, run as a program on OSMesa (no display, no GPU): a frame of a
// small known scene has the requested size, grain pixels in the grain colour at the grains' centres,
// background elsewhere and the blade where it was placed; a short movie has the requested frames,
// size and codec (ffprobe); a missing ffmpeg, an unwritable folder and a bad size fail clearly.
// The FrameWorker's recording runs nicer than the simulation (its threads and ffmpeg), and its PNG
// thread writes the same pixels as the drawing thread would, each frame whole.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "process_support.h"

#define STB_IMAGE_IMPLEMENTATION
#include <stb_image.h>

#include "colormap.h"
#include "frame_worker.h"
#include "image_output.h"
#include "renderer.h"

namespace {

namespace fs = std::filesystem;
using furrow::testing::furrow;
using furrow::testing::readText;
using furrow::testing::Result;
using furrow::testing::shell;

fs::path scratch(const std::string& name) { return furrow::testing::scratch("render", name); }

/// Five grains resting on a frozen floor at known places, a plow to the right of them.
constexpr double kGrainX[] = {8.0, 10.0, 12.0, 14.0, 16.0};
constexpr double kGrainY = 1.05, kGrainRadius = 0.5;
std::string knownScene() {
    std::ostringstream text;
    text << "name = \"known\"\n[grains]\npolydispersity = 0.0\n[domain]\nlength = 40.0\nfloor = \"frozen_grains\"\n"
         << "[plow]\nlength = 6.0\nangle = 45.0\nstart_x = 26.0\ntip_depth = 0.5\nstart_clearance = 1.0\n"
         << "[run]\ntotal_time = 1.0\n";
    for (double x : kGrainX) text << "[[grains.list]]\nx = " << x << "\ny = " << kGrainY << "\nradius = " << kGrainRadius << "\n";
    return text.str();
}

struct Image {
    int width = 0, height = 0;
    std::vector<unsigned char> rgb;
    const unsigned char* at(int x, int y) const { return &rgb[(static_cast<size_t>(y) * width + x) * 3]; }
};

Image loadPng(const fs::path& path) {
    Image image;
    int channels = 0;
    unsigned char* data = stbi_load(path.c_str(), &image.width, &image.height, &channels, 3);
    if (!data) return image;
    image.rgb.assign(data, data + static_cast<size_t>(image.width) * image.height * 3);
    stbi_image_free(data);
    return image;
}

/// Each channel within tolerance (8-bit) of a [0, 1] colour.
bool near(const unsigned char* pixel, furrow::render::Rgb color, int tolerance) {
    const float c[3] = {color.r, color.g, color.b};
    for (int k = 0; k < 3; ++k)
        if (std::abs(pixel[k] - static_cast<int>(std::lround(c[k] * 255))) > tolerance) return false;
    return true;
}

/// The first data row of frames.csv as column -> value.
std::map<std::string, double> frameRow(const fs::path& csv, int row) {
    std::ifstream in(csv);
    std::string header, line;
    std::getline(in, header);
    for (int k = 0; k <= row; ++k) std::getline(in, line);
    std::map<std::string, double> values;
    std::stringstream names(header), cells(line);
    std::string name, cell;
    while (std::getline(names, name, ',') && std::getline(cells, cell, ',')) values[name] = std::stod(cell);
    return values;
}

TEST(Colormap, MatchesPublishedViridisAndMagma) {
    using furrow::render::ColorMap;
    using furrow::render::colorAt;
    // matplotlib's _viridis_data / _magma_data at entries 0, 128 and 255; the degree-6 fits stray most at the ends, by up to 0.02.
    struct Point {
        ColorMap map;
        float t, r, g, b;
    };
    const Point points[] = {{ColorMap::viridis, 0.f, 0.267004f, 0.004874f, 0.329415f},
                            {ColorMap::viridis, 128 / 255.f, 0.128729f, 0.563265f, 0.551229f},
                            {ColorMap::viridis, 1.f, 0.993248f, 0.906157f, 0.143936f},
                            {ColorMap::magma, 0.f, 0.001462f, 0.000466f, 0.013866f},
                            {ColorMap::magma, 1.f, 0.987053f, 0.991438f, 0.749504f}};
    for (const auto& p : points) {
        const auto c = colorAt(p.map, p.t);
        EXPECT_NEAR(c.r, p.r, 0.025) << furrow::render::colorMapName(p.map) << " at " << p.t;
        EXPECT_NEAR(c.g, p.g, 0.025) << furrow::render::colorMapName(p.map) << " at " << p.t;
        EXPECT_NEAR(c.b, p.b, 0.025) << furrow::render::colorMapName(p.map) << " at " << p.t;
    }
}

TEST(RenderCommand, KnownSceneHasGrainsBackgroundAndPlowWhereExpected) {
    const fs::path dir = scratch("known");
    std::ofstream(dir / "known.toml") << knownScene();
    // A fixed camera: 40 d wide centred on (20, 5), 320 x 180 pixels, so 8 pixels per d.
    const auto r = furrow("render '" + (dir / "known.toml").string() + "' -o '" + (dir / "frames").string() +
                              "' --frames 1 --size 320x180 --color-by none --camera 20,5,40 -q",
                          dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const Image image = loadPng(dir / "frames" / "frame_000000.png");
    ASSERT_EQ(image.width, 320);
    ASSERT_EQ(image.height, 180);
    const double cx = 20, cy = 5, pixelsPerD = 320.0 / 40.0;
    auto px = [&](double x) { return static_cast<int>(std::floor((x - cx) * pixelsPerD + 160)); };
    auto py = [&](double y) { return static_cast<int>(std::floor(90 - (y - cy) * pixelsPerD)); };
    const furrow::render::Style style;

    // The grains have not moved (frame 0 is drawn right after the plow is placed).
    for (double x : kGrainX)
        EXPECT_TRUE(near(image.at(px(x), py(kGrainY)), style.sand, 3)) << "no grain colour at the grain centred at x = " << x;
    // Background: between the grains' tops and the blade, and far above everything.
    for (auto [x, y] : {std::pair{9.0, 4.0}, std::pair{5.0, 12.0}, std::pair{12.0, 10.0}, std::pair{36.0, 1.0}})
        EXPECT_TRUE(near(image.at(px(x), py(y)), style.background, 3)) << "not background at (" << x << ", " << y << ")";
    // Just left of the first grain's edge: background, right of it: grain.
    EXPECT_TRUE(near(image.at(px(kGrainX[0] - kGrainRadius - 0.25), py(kGrainY)), style.background, 3));

    // The blade: white pixels at the tip that frames.csv reports and along the blade, none far from it.
    const auto row = frameRow(dir / "frames" / "frames.csv", 0);
    ASSERT_EQ(row.count("plow_tip_x"), 1u);
    const double tipX = row.at("plow_tip_x"), tipY = row.at("plow_tip_y");
    EXPECT_NEAR(tipX, 26.0, 1e-9);
    auto plowNear = [&](double x, double y) {
        for (int dy = -2; dy <= 2; ++dy)
            for (int dx = -2; dx <= 2; ++dx)
                if (near(image.at(px(x) + dx, py(y) + dy), style.plow, 12)) return true;
        return false;
    };
    EXPECT_TRUE(plowNear(tipX, tipY)) << "no blade pixel at the tip (" << tipX << ", " << tipY << ")";
    // Along the blade (length 6 at 45 degrees) in one of the two directions it may lean.
    const double along = 3.0 / std::sqrt(2.0);
    EXPECT_TRUE(plowNear(tipX + along, tipY + along) || plowNear(tipX - along, tipY + along)) << "no blade pixel halfway up";
    EXPECT_FALSE(plowNear(tipX, tipY + 4.5)) << "blade pixels straight above the tip (the blade is inclined)";
    EXPECT_FALSE(plowNear(tipX + 3, tipY - 2)) << "blade pixels below the tip";
}

// A flat wall is drawn (issue 14 item 6: the demos' disks floated over nothing): a band in the floor colour
// below y = 0, a light surface line at y = 0, background above, the disk on it.
TEST(RenderCommand, FlatWallIsDrawnUnderTheGrains) {
    const fs::path dir = scratch("flat_wall");
    std::ofstream(dir / "wall.toml") << "name = \"wall\"\n[domain]\nlength = 20.0\nfloor = \"flat_wall\"\n[plow]\nenabled = false\n"
                                     << "[run]\ntotal_time = 1.0\n[[grains.list]]\nx = 10.0\ny = 0.5\nradius = 0.5\n";
    // 16 d wide centred on (10, 2), 320 x 180 pixels: 20 pixels per d.
    const auto r = furrow("render '" + (dir / "wall.toml").string() + "' -o '" + (dir / "frames").string() +
                              "' --frames 1 --size 320x180 --color-by none --camera 10,2,16 -q",
                          dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const Image image = loadPng(dir / "frames" / "frame_000000.png");
    ASSERT_EQ(image.width, 320);
    const double pixelsPerD = 20;
    auto px = [&](double x) { return static_cast<int>(std::floor((x - 10) * pixelsPerD + 160)); };
    auto py = [&](double y) { return static_cast<int>(std::floor(90 - (y - 2) * pixelsPerD)); };
    const furrow::render::Style style;
    for (double x : {7.0, 12.0, 15.0}) {  // clear of the scale bar at the bottom left
        EXPECT_TRUE(near(image.at(px(x), py(-1.0)), style.floor, 3)) << "no wall below y = 0 at x = " << x;
        EXPECT_TRUE(near(image.at(px(x), py(-2.3)), style.floor, 3)) << "no wall at the bottom at x = " << x;  // the view reaches y = -2.5
        EXPECT_TRUE(near(image.at(px(x), py(1.5)), style.background, 3)) << "not background above the wall at x = " << x;
    }
    int surface = 0;
    for (int y = py(0.2); y <= py(-0.2); ++y) surface += near(image.at(px(4.0), y), style.wallSurface, 3) ? 1 : 0;
    EXPECT_GE(surface, 1) << "no surface line at y = 0";
    EXPECT_TRUE(near(image.at(px(10.0), py(0.5)), style.sand, 3)) << "the disk on the wall";
}

TEST(RenderCommand, MovieHasRequestedFramesSizeAndCodecAndShowsWhatThePngFramesShow) {
    // One run, its movie and its PNG frames: the frame count, size, codec and pixel format players need, and
    // the movie's frames (converted to yuv420p by furrow, encoded by x264) against the PNG frames: a wrong
    // plane order, colour matrix or row order would leave little of the picture.
    const fs::path dir = scratch("movie");
    std::ofstream(dir / "known.toml") << knownScene();
    const fs::path movie = dir / "known.mp4";
    const auto r = furrow("render '" + (dir / "known.toml").string() + "' -o '" + (dir / "frames").string() +
                              "' --frames 7 --every 20 --size 320x240 --movie '" + movie.string() + "' -q",
                          dir);
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_TRUE(fs::exists(movie));
    EXPECT_TRUE(fs::exists(dir / "frames" / "frame_000006.png"));
    const auto probe = shell("ffprobe -v error -select_streams v:0 -count_frames -show_entries "
                             "stream=codec_name,width,height,pix_fmt,nb_read_frames -of default=noprint_wrappers=1 '" +
                                 movie.string() + "'",
                             dir);
    ASSERT_EQ(probe.code, 0) << probe.err;
    EXPECT_NE(probe.out.find("codec_name=h264"), std::string::npos) << probe.out;
    EXPECT_NE(probe.out.find("width=320"), std::string::npos) << probe.out;
    EXPECT_NE(probe.out.find("height=240"), std::string::npos) << probe.out;
    EXPECT_NE(probe.out.find("pix_fmt=yuv420p"), std::string::npos) << probe.out;
    EXPECT_NE(probe.out.find("nb_read_frames=7"), std::string::npos) << probe.out;
    const auto psnr = shell("ffmpeg -hide_banner -nostdin -i '" + movie.string() + "' -framerate 30 -i '" + (dir / "frames").string() +
                                "/frame_%06d.png' -lavfi '[0:v]format=rgb24[a];[1:v]format=rgb24[b];[a][b]psnr' -f null -",
                            dir);
    ASSERT_EQ(psnr.code, 0) << psnr.err;
    const auto at = psnr.err.find("average:");  // ffmpeg's filters report on stderr
    ASSERT_NE(at, std::string::npos) << psnr.err;
    // yuv420p halves the colour resolution, so sharp coloured edges lose a little; x264 at crf 20 loses a little more.
    EXPECT_GT(std::stod(psnr.err.substr(at + 8)), 30.0) << psnr.err;
}

TEST(Movie, Yuv420AndRgbFromBottomUpRgbaAreTheSameAsFromTheRgbImage) {
    // The movie's frames go from glReadPixels' RGBA (bottom row first) straight to yuv420p: the same bytes
    // as flipping to RGB first, for an image whose rows and columns all differ; and the flip to RGB (the PNG
    // frames, the app's screenshot) gives that RGB image. 70 pixels wide: the compiler's vector loops (up to 32
    // pixels a turn with AVX2) and their scalar tails both run.
    const int width = 70, height = 6;
    std::vector<std::uint8_t> rgba(width * height * 4), rgb(width * height * 3);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            for (int c = 0; c < 4; ++c) {
                const auto value = static_cast<std::uint8_t>((y * 71 + x * 29 + c * 113 + x * y * 7) % 256);
                rgba[static_cast<size_t>(((height - 1 - y) * width + x) * 4 + c)] = value;
                if (c < 3) rgb[static_cast<size_t>((y * width + x) * 3 + c)] = value;
            }
    std::vector<std::uint8_t> fromRgb(width * height * 3 / 2), fromRgba(width * height * 3 / 2);
    furrow::headless::rgbToYuv420(rgb.data(), width, height, fromRgb.data());
    furrow::headless::rgbaBottomUpToYuv420(rgba.data(), width, height, fromRgba.data());
    EXPECT_EQ(fromRgba, fromRgb);
    std::vector<std::uint8_t> flipped(rgb.size());
    furrow::headless::rgbaBottomUpToRgb(rgba.data(), width, height, flipped.data());
    EXPECT_EQ(flipped, rgb);
}

TEST(Movie, Yuv420ConversionGivesBt601LimitedRangeColours) {
    // ITU-R BT.601 in studio range: Y = 16 + 219 E_Y, Cb = 128 + 224 (B - E_Y) / 1.772, Cr = 128 + 224 (R - E_Y) / 1.402,
    // E_Y = 0.299 R + 0.587 G + 0.114 B (R, G, B in [0, 1]); chroma of a 2x2 block from its mean colour.
    const int width = 8, height = 4;
    std::vector<std::uint8_t> rgb(width * height * 3);
    for (int k = 0; k < width * height * 3; ++k) rgb[static_cast<size_t>(k)] = static_cast<std::uint8_t>((k * 97 + 13) % 256);
    const std::uint8_t corners[][3] = {{255, 255, 255}, {0, 0, 0}, {255, 0, 0}, {0, 255, 0}};  // white, black, red, green blocks
    for (int b = 0; b < 4; ++b)
        for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx)
                for (int c = 0; c < 3; ++c) rgb[static_cast<size_t>(((dy) * width + 2 * b + dx) * 3 + c)] = corners[b][c];
    std::vector<std::uint8_t> yuv(width * height * 3 / 2);
    furrow::headless::rgbToYuv420(rgb.data(), width, height, yuv.data());
    auto luma = [](double r, double g, double b) { return (0.299 * r + 0.587 * g + 0.114 * b) / 255; };
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const std::uint8_t* p = &rgb[static_cast<size_t>((y * width + x) * 3)];
            EXPECT_NEAR(yuv[static_cast<size_t>(y * width + x)], 16 + 219 * luma(p[0], p[1], p[2]), 1.0) << x << "," << y;
        }
    for (int y = 0; y < height / 2; ++y)
        for (int x = 0; x < width / 2; ++x) {
            double mean[3] = {0, 0, 0};
            for (int dy = 0; dy < 2; ++dy)
                for (int dx = 0; dx < 2; ++dx)
                    for (int c = 0; c < 3; ++c) mean[c] += 0.25 * rgb[static_cast<size_t>(((2 * y + dy) * width + 2 * x + dx) * 3 + c)];
            const double e = luma(mean[0], mean[1], mean[2]);
            const size_t at = static_cast<size_t>(y * (width / 2) + x);
            EXPECT_NEAR(yuv[static_cast<size_t>(width * height) + at], 128 + 224 * (mean[2] / 255 - e) / 1.772, 1.0) << x << "," << y;
            EXPECT_NEAR(yuv[static_cast<size_t>(width * height * 5 / 4) + at], 128 + 224 * (mean[0] / 255 - e) / 1.402, 1.0) << x << "," << y;
        }
    // The textbook values: white 235/128/128, black 16/128/128, red 82/90/240 (rounded).
    EXPECT_EQ(yuv[0], 235);
    EXPECT_EQ(yuv[2], 16);
    EXPECT_NEAR(yuv[4], 82, 1);
    EXPECT_NEAR(yuv[width * height + 2], 90, 1);
    EXPECT_NEAR(yuv[width * height * 5 / 4 + 2], 240, 1);
}

TEST(RenderCommand, RefusesMissingFfmpegUnwritableFolderAndBadSize) {
    const fs::path dir = scratch("errors");
    std::string scene = (dir / "known.toml").string();
    scene = "'" + scene + "'";  // (two statements: GCC 12 warns falsely, -Wrestrict, on the one-line form)
    std::ofstream(dir / "known.toml") << knownScene();

    // ffmpeg neither on PATH nor where --ffmpeg says: refused before anything is simulated.
    auto r = shell("env PATH=/nonexistent \"$F\" render " + scene + " -o '" + (dir / "a").string() + "' --frames 1 --movie '" +
                       (dir / "a.mp4").string() + "'",
                   dir);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("ffmpeg"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("PATH"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "a.mp4"));
    r = furrow("render " + scene + " -o '" + (dir / "b").string() + "' --frames 1 --movie x.mp4 --ffmpeg /nonexistent/ffmpeg", dir);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("/nonexistent/ffmpeg"), std::string::npos) << r.err;

    // An output folder that cannot be created (a file stands in the way).
    std::ofstream(dir / "file") << "x";
    r = furrow("render " + scene + " -o '" + (dir / "file" / "frames").string() + "' --frames 1", dir);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("output folder"), std::string::npos) << r.err;

    // Bad size strings.
    for (const char* size : {"1280", "1280x", "x720", "12x720", "1280x720x3", "big"}) {
        r = furrow("render " + scene + " -o '" + (dir / "c").string() + "' --frames 1 --size " + size, dir);
        EXPECT_EQ(r.code, 1) << size;
        EXPECT_NE(r.err.find("--size"), std::string::npos) << size << ": " << r.err;
    }
    EXPECT_FALSE(fs::exists(dir / "c" / "frame_000000.png"));
    // An odd size is fine for frames but not for an H.264 yuv420p movie.
    r = furrow("render " + scene + " -o '" + (dir / "d").string() + "' --frames 1 --size 321x180 --movie '" + (dir / "d.mp4").string() + "'", dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("even"), std::string::npos) << r.err;
    // A count or a time that must be positive says so (not CLI11's "not in range 0.000000 to 1.797...e308").
    for (const char* option : {"--frames 0", "--duration 0", "--every -3", "--zoom 0", "--start -1"}) {
        r = furrow("render " + scene + " -o '" + (dir / "f").string() + "' " + option, dir);
        EXPECT_EQ(r.code, 1) << option;
        const std::string name = std::string(option).substr(0, std::string(option).find(' '));
        EXPECT_NE(r.err.find(name), std::string::npos) << option << ": " << r.err;
        EXPECT_NE(r.err.find(name == "--start" ? "must be 0 or more" : "must be greater than 0"), std::string::npos)
            << option << ": " << r.err;
        EXPECT_EQ(r.err.find("179769"), std::string::npos) << option << ": " << r.err;
    }
    EXPECT_FALSE(fs::exists(dir / "f" / "frame_000000.png"));
    // --set is checked like the scene file.
    r = furrow("render " + scene + " -o '" + (dir / "e").string() + "' --frames 1 --set plow.angel=30", dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("did you mean plow.angle"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "e"));
}

/// A row of grains coloured by a value, seen by a camera shifted by `shift` (so each frame differs).
furrow::render::RenderSnapshot rowOfGrains(double shift) {
    furrow::render::RenderSnapshot snap;
    snap.domainLength = 40;
    for (int i = 0; i < 30; ++i) {
        snap.grainX.push_back(static_cast<float>(i) + 0.5f);
        snap.grainY.push_back(1.0f + 0.3f * static_cast<float>(i % 3));
        snap.grainRadius.push_back(0.45f);
        snap.grainValue.push_back(static_cast<float>(i % 7));
    }
    snap.grainsUniform = false;
    snap.grainScale.low = 0;
    snap.grainScale.high = 6;
    snap.camera = {10 + shift, 4, 24};
    return snap;
}

/// Niceness (field 19 of stat), scheduling class (field 41) and name of a thread or process, from its /proc folder.
struct Scheduled {
    std::string name;
    int niceness = 0;
    int parent = 0;
    int policy = -1;
};
Scheduled scheduled(const fs::path& folder) {
    Scheduled s;
    std::string stat = readText(folder / "stat");
    const auto open = stat.find('('), close = stat.rfind(')');
    if (open == std::string::npos || close == std::string::npos) return s;
    s.name = stat.substr(open + 1, close - open - 1);
    std::stringstream rest(stat.substr(close + 2));
    std::string field;
    for (int k = 3; k <= 41 && rest >> field; ++k) {
        if (k == 4) s.parent = std::stoi(field);
        if (k == 19) s.niceness = std::stoi(field);
        if (k == 41) s.policy = std::stoi(field);
    }
    return s;
}

TEST(FrameWorker, RecordingThreadsAndFfmpegRunNicerThanTheCallerAndInTheBatchClass) {
    const std::string ffmpeg = furrow::headless::findFfmpeg("");
    if (ffmpeg.empty()) GTEST_SKIP() << "no ffmpeg on PATH";
    const fs::path dir = scratch("nicer");
    errno = 0;
    const int caller = getpriority(PRIO_PROCESS, static_cast<id_t>(gettid()));
    ASSERT_EQ(errno, 0);
    if (caller > 12) GTEST_SKIP() << "the test runs at niceness " << caller << ": no room for +7";
    furrow::headless::FrameWorkerSettings settings;
    settings.width = 160;
    settings.height = 120;
    settings.pngFolder = dir.string();
    settings.moviePath = (dir / "m.mp4").string();
    settings.ffmpeg = ffmpeg;
    settings.ffmpegLog = (dir / "ffmpeg.log").string();
    settings.niceness = 7;  // not the default, so that the setting is what is seen
    std::vector<std::string> before;  // the threads of the caller's side: left as they are
    for (const auto& task : fs::directory_iterator("/proc/self/task")) before.push_back(task.path().filename().string());
    furrow::headless::FrameWorker worker(settings);
    EXPECT_EQ(worker.recordingNiceness(), caller + 7);
    EXPECT_TRUE(worker.recordingBatch());
    const int callerPolicy = sched_getscheduler(0);
    worker.submit(rowOfGrains(0), "frame_000000.png");
    worker.submit(rowOfGrains(1), "frame_000001.png");  // waits until the first is taken: both recording threads are up

    // The recording's threads: the drawing thread, the PNG thread (both exactly at the recording's
    // niceness) and those Mesa started from the drawing thread, which carry its name until they name
    // themselves llvmpipe-N or "<process>:disk$0". Mesa's shader cache thread first sets itself to 19,
    // then names itself (util_queue_thread_func): in between it is a "furrow-frames" at 19, which a loaded
    // machine can make last long enough to be seen here (reproduced by delaying its prctl(PR_SET_NAME)
    // under strace). So Mesa's threads must be at least as nice as the recording, not exactly.
    const std::string drawingThread = std::to_string(worker.drawingThreadId());
    std::map<std::string, int> seen;  // thread name -> how many
    for (const auto& task : fs::directory_iterator("/proc/self/task")) {
        const Scheduled t = scheduled(task.path());
        const std::string id = task.path().filename().string();
        if (std::find(before.begin(), before.end(), id) != before.end()) {
            EXPECT_EQ(t.niceness, caller) << t.name << ": a thread of the caller's side was made nicer";
            EXPECT_EQ(t.policy, callerPolicy) << t.name << ": a thread of the caller's side changed its scheduling class";
        } else if (t.name.find(":disk$") == std::string::npos) {
            ++seen[id == drawingThread ? "drawing thread" : t.name];
            if (id == drawingThread) {
                EXPECT_EQ(t.name, furrow::headless::FrameWorker::kDrawingThreadName);
            }
            if (id == drawingThread || t.name == furrow::headless::FrameWorker::kPngThreadName) {
                EXPECT_EQ(t.niceness, caller + 7) << t.name << " " << id << " (a thread the recording started)";
            } else {
                EXPECT_GE(t.niceness, caller + 7) << t.name << " " << id << " (a thread Mesa started from the drawing thread)";
            }
            EXPECT_EQ(t.policy, SCHED_BATCH) << t.name << " " << id << " (a thread the recording started)";
        }
    }
    EXPECT_EQ(seen["drawing thread"], 1);
    EXPECT_EQ(seen[furrow::headless::FrameWorker::kPngThreadName], 1);
    int ffmpegs = 0;
    for (const auto& process : fs::directory_iterator("/proc")) {
        const std::string name = process.path().filename().string();
        if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
        const Scheduled p = scheduled(process.path());
        if (p.parent != getpid()) continue;
        ++ffmpegs;
        EXPECT_EQ(p.niceness, caller + 7) << p.name << " (a child of the test)";
        EXPECT_EQ(p.policy, SCHED_BATCH) << p.name << " (a child of the test)";
    }
    EXPECT_EQ(ffmpegs, 1);
    worker.finish();
    EXPECT_GT(worker.movieCpuSeconds(), 0.0);
    EXPECT_EQ(worker.movieFrames(), 2);
}

TEST(FrameWorker, PngThreadWritesTheFramesTheDrawingThreadWould) {
    const fs::path dir = scratch("png_thread");
    std::vector<std::string> folders;
    for (bool own : {true, false}) {
        furrow::headless::FrameWorkerSettings settings;
        settings.width = 320;
        settings.height = 180;
        settings.pngFolder = (dir / (own ? "own" : "inline")).string();
        settings.pngThread = own;
        fs::create_directories(settings.pngFolder);
        furrow::headless::FrameWorker worker(settings);
        // Submitted back to back: the drawing thread fills its buffer with the next frame while the PNG
        // thread still encodes the one before, which must stay whole.
        for (int k = 0; k < 6; ++k) worker.submit(rowOfGrains(2.0 * k), "frame_" + std::to_string(k) + ".png");
        worker.finish();
        const auto t = worker.times();
        EXPECT_EQ(t.frames, 6);
        EXPECT_GT(t.pngCpu, 0.0);
        folders.push_back(settings.pngFolder);
    }
    for (int k = 0; k < 6; ++k) {
        const std::string name = "frame_" + std::to_string(k) + ".png";
        const Image own = loadPng(fs::path(folders[0]) / name), drawn = loadPng(fs::path(folders[1]) / name);
        ASSERT_EQ(own.width, 320) << name;
        ASSERT_EQ(own.height, 180) << name;
        EXPECT_TRUE(own.rgb == drawn.rgb) << name << " differs between the PNG thread and the drawing thread";
        if (k > 0) {
            const Image before = loadPng(fs::path(folders[0]) / ("frame_" + std::to_string(k - 1) + ".png"));
            EXPECT_FALSE(own.rgb == before.rgb) << name << " repeats the frame before it";
        }
    }
}

TEST(FrameWorker, CoreSharingFlagStaysUpUntilTheEncoderHasTakenTheFrame) {
    // A stand-in for ffmpeg that reads nothing until told to (a file appears), then everything: while it holds
    // back, the frame is not encoded, so the flag must stay up after the frame is drawn (its PNG written);
    // once the encoder has read everything and waits for more, the flag must come down.
    const fs::path dir = scratch("core_sharing");
    const fs::path go = dir / "go", encoder = dir / "encoder.sh";
    std::ofstream(encoder) << "#!/bin/sh\nwhile [ ! -e '" << go.string() << "' ]; do sleep 0.01; done\nexec cat > /dev/null\n";
    fs::permissions(encoder, fs::perms::owner_all);
    furrow::headless::FrameWorkerSettings settings;
    settings.width = 160;
    settings.height = 120;
    settings.pngFolder = dir.string();
    settings.moviePath = (dir / "m.mp4").string();
    settings.ffmpeg = encoder.string();
    settings.ffmpegLog = (dir / "encoder.log").string();
    furrow::headless::FrameWorker worker(settings);
    const std::atomic<bool>& busy = *worker.coreSharingFlag();
    auto waitFor = [](auto condition) {  // a condition, not a time: a loaded machine only takes longer
        for (int k = 0; k < 6000 && !condition(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        return condition();
    };
    worker.submit(rowOfGrains(0), "frame_000000.png");
    EXPECT_TRUE(busy.load()) << "not up from the submit on";
    ASSERT_TRUE(waitFor([&] { return fs::exists(dir / "frame_000000.png"); })) << "the frame was not drawn";
    bool stayedUp = true;
    for (int k = 0; k < 30 && stayedUp; ++k) {
        stayedUp = busy.load();
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_TRUE(stayedUp) << "down before the encoder took the frame";
    std::ofstream(go) << "";
    EXPECT_TRUE(waitFor([&] { return !busy.load(); })) << "still up after the encoder took the frame";
    worker.finish();
    EXPECT_FALSE(busy.load());
    EXPECT_EQ(worker.movieFrames(), 1);
}

}  // namespace
