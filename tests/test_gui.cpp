// furrow tests — the app under Xvfb (Mesa's software GL): `furrow gui --until-time T --screenshot FILE`
// opens the window on the default scene, runs until the window shows simulated time T, and saves the
// window. The screenshot must show grains (viridis speed colours), the plow (white blade) and the plots
// (the lift and drag line colours below the scene). The tests wait for a state (a simulated time), never
// for a number of frames: what a window shows after N frames depends on how fast (and how loaded) the
// machine is, and a loaded machine once showed too few moving grains after 40 frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <stb_image.h>

namespace {

struct Image {
    int width = 0, height = 0;
    unsigned char* pixels = nullptr;
    ~Image() { stbi_image_free(pixels); }
    const unsigned char* at(int x, int y) const { return pixels + (static_cast<std::size_t>(y) * width + x) * 3; }
};

bool near(const unsigned char* p, int r, int g, int b, int tolerance) {
    return std::abs(p[0] - r) <= tolerance && std::abs(p[1] - g) <= tolerance && std::abs(p[2] - b) <= tolerance;
}

std::string readFile(const std::string& path) {
    std::string text;
    if (std::FILE* f = std::fopen(path.c_str(), "r")) {
        char buffer[4096];
        for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, f)) > 0;) text.append(buffer, n);
        std::fclose(f);
    }
    return text;
}

/// Runs `furrow ARGS > log 2>&1` under a fresh Xvfb; returns system()'s status. `xvfb-run -a` picks a
/// free display number, but two started at once (another test suite on the machine) can pick the same
/// one, and one of them finds no display: that case is tried again, up to five times.
int furrowUnderXvfb(const std::string& args, const std::string& log) {
    int status = 0;
    for (int attempt = 0; attempt < 5; ++attempt) {
        // Each test process starts its search for a free display at its own number (-n, from its pid), and
        // a retry further on and a little later, so that two tests started at once do not keep colliding
        // (two collisions in a row were seen once under load).
        const int first = 100 + static_cast<int>(getpid() % 3000) + attempt * 131;
        const std::string command = "xvfb-run -a -n " + std::to_string(first) + " -s '-screen 0 1280x720x24' " + FURROW_BINARY + " " +
                                    args + " > " + log + " 2>&1";
        if (attempt > 0) usleep(static_cast<useconds_t>(150000 * attempt));
        status = std::system(command.c_str());
        // Two xvfb-run -a started at once can pick the same display: one of them finds no display, or its
        // Xvfb exits at once; both are the test machine's, not the app's, so try again.
        const std::string text = readFile(log);
        if (text.find("no X11 or Wayland display") == std::string::npos && text.find("Xvfb failed to start") == std::string::npos)
            break;
    }
    return status;
}

TEST(GuiApp, ScreenshotUnderXvfbShowsGrainsPlowAndPlots) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    std::filesystem::create_directories(FURROW_TEST_TMP);
    const std::string shot = std::string(FURROW_TEST_TMP) + "/gui.png";
    std::filesystem::remove(shot);
    const std::string log = std::string(FURROW_TEST_TMP) + "/gui.log";
    ASSERT_EQ(furrowUnderXvfb("gui --size 1280 --until-time 4 --screenshot " + shot, log), 0) << "see " << log << ":\n" << readFile(log);
    // The report names the time shown: at least the one asked for.
    std::smatch shown;
    const std::string report = readFile(log);
    ASSERT_TRUE(std::regex_search(report, shown, std::regex("t = ([0-9.]+)"))) << report;
    EXPECT_GE(std::stod(shown[1]), 4.0) << report;
    Image image;
    int channels = 0;
    image.pixels = stbi_load(shot.c_str(), &image.width, &image.height, &channels, 3);
    ASSERT_NE(image.pixels, nullptr);
    ASSERT_EQ(image.width, 1280);
    ASSERT_EQ(image.height, 720);

    // Layout (gui_app.cpp): controls on the left 30 % (at most 360 px), the scene above, plots below.
    const int sceneLeft = 360, sceneBottom = image.height * 55 / 100;
    int grainPixels = 0, plowPixels = 0, liftPixels = 0, dragPixels = 0;
    for (int y = 0; y < image.height; ++y)
        for (int x = sceneLeft; x < image.width; ++x) {
            const unsigned char* p = image.at(x, y);
            if (y < sceneBottom) {
                // Viridis runs from dark purple (68, 1, 84) through teal to yellow: blue or green well above red.
                if ((p[2] > p[0] + 40 || p[1] > p[0] + 40) && p[0] + p[1] + p[2] > 120) ++grainPixels;
                // The blade: a thin light-grey line (white, anti-aliased), away from the overlay text and bars.
                const int low = std::min({p[0], p[1], p[2]}), high = std::max({p[0], p[1], p[2]});
                if (low > 150 && high - low < 30 && y > 40 && y < sceneBottom - 40) ++plowPixels;
            } else {
                if (near(p, 90, 170, 255, 30)) ++liftPixels;
                if (near(p, 255, 150, 60, 30)) ++dragPixels;
            }
        }
    EXPECT_GT(grainPixels, 5000) << "grains";
    EXPECT_GT(plowPixels, 100) << "the plow's blade";
    EXPECT_GT(liftPixels, 200) << "lift curve";
    EXPECT_GT(dragPixels, 200) << "drag curve";
}

/// A teaching demo (issue 14 item 6): the sliding disk stays in the view that frames it, on the flat wall
/// drawn as a band in the floor colour, and the plots are the demo's own (its speed curves in the lift and
/// drag colours). --until-time runs the demo (a demo otherwise opens paused).
TEST(GuiApp, DemoShowsItsGrainOnTheWallWithItsOwnPlots) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    std::filesystem::create_directories(FURROW_TEST_TMP);
    const std::string shot = std::string(FURROW_TEST_TMP) + "/gui_demo.png";
    std::filesystem::remove(shot);
    const std::string log = std::string(FURROW_TEST_TMP) + "/gui_demo.log";
    ASSERT_EQ(furrowUnderXvfb(std::string("gui ") + FURROW_SOURCE_DIR + "/assets/scenes/sliding_disk.toml --size 1280 --until-time 3 --color-by none --screenshot " + shot, log), 0)
        << "see " << log << ":\n" << readFile(log);
    std::smatch shown;
    const std::string report = readFile(log);
    ASSERT_TRUE(std::regex_search(report, shown, std::regex("t = ([0-9.]+)"))) << report;
    EXPECT_GE(std::stod(shown[1]), 3.0) << report;
    Image image;
    int channels = 0;
    image.pixels = stbi_load(shot.c_str(), &image.width, &image.height, &channels, 3);
    ASSERT_NE(image.pixels, nullptr) << "no screenshot " << shot << "; the app's log:\n" << report;
    const int sceneLeft = 360, sceneBottom = image.height * 55 / 100;
    int sand = 0, wall = 0, speed = 0, rim = 0;
    for (int y = 0; y < image.height; ++y)
        for (int x = sceneLeft; x < image.width; ++x) {
            const unsigned char* p = image.at(x, y);
            if (y < sceneBottom) {
                if (near(p, 222, 193, 141, 6)) ++sand;  // Style::sand, the grain coloured uniformly
                if (near(p, 77, 77, 84, 3)) ++wall;     // Style::floor, the flat wall's band
            } else {
                if (near(p, 90, 170, 255, 30)) ++speed;  // v
                if (near(p, 255, 150, 60, 30)) ++rim;    // -omega r
            }
        }
    // On failure the app's own log says what it showed (it failed once under load, with no log kept).
    EXPECT_GT(sand, 300) << "the disk in view; the app's log:\n" << report;
    EXPECT_GT(wall, 5000) << "the flat wall; the app's log:\n" << report;
    EXPECT_GT(speed, 100) << "the demo's v curve; the app's log:\n" << report;
    EXPECT_GT(rim, 100) << "the demo's -omega r curve; the app's log:\n" << report;
}

/// "Save plots" (issue 14 item 9), through --save-plots, which presses it at the last frame: the sliding-disk
/// demo's plot is written as a 1280 x 860 PNG and a CSV of its curves and lines. The CSV holds what the plot
/// showed: both speed curves up to the time shown, ending (the disk rolls from t = v0 / (3 mu g) = 3.33) on
/// the predicted rolling speed 2/3 v0 = 2 within 2 %, which is also the line the plot draws.
TEST(GuiApp, SavePlotsWritesThePlotShownAsPngAndCsv) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    const std::filesystem::path folder = std::filesystem::path(FURROW_TEST_TMP) / "gui_plots";
    std::filesystem::remove_all(folder);
    const std::string log = std::string(FURROW_TEST_TMP) + "/gui_plots.log";
    ASSERT_EQ(furrowUnderXvfb(std::string("gui ") + FURROW_SOURCE_DIR + "/assets/scenes/sliding_disk.toml --size 960 --until-time 3.5 --save-plots " +
                                  folder.string(),
                              log),
              0)
        << "see " << log << ":\n" << readFile(log);
    std::string png, csv;
    for (const auto& entry : std::filesystem::directory_iterator(folder)) {
        const std::string name = entry.path().string();
        if (name.ends_with("-demo.png")) png = name;
        if (name.ends_with("-demo.csv")) csv = name;
    }
    ASSERT_FALSE(png.empty()) << "no *-demo.png in " << folder;
    ASSERT_FALSE(csv.empty()) << "no *-demo.csv in " << folder;
    Image image;
    int channels = 0;
    image.pixels = stbi_load(png.c_str(), &image.width, &image.height, &channels, 3);
    ASSERT_NE(image.pixels, nullptr);
    EXPECT_EQ(image.width, 1280);
    EXPECT_EQ(image.height, 860);

    // kind,label,x,y,...,intercept (column 8),...
    std::istringstream rows(readFile(csv));
    std::string row;
    std::getline(rows, row);
    ASSERT_EQ(row.rfind("kind,label,x,y,", 0), 0u) << row;
    double lastTime = 0, lastSpeed = NAN, lastRim = NAN, predicted = NAN;
    int speedRows = 0;
    while (std::getline(rows, row)) {
        std::vector<std::string> cells;
        std::string cell;
        for (std::istringstream fields(row); std::getline(fields, cell, ',');) cells.push_back(cell);
        ASSERT_GE(cells.size(), 4u) << row;
        if (cells[0] == "curve" && cells[1] == "speed v") {
            ++speedRows;
            EXPECT_GE(std::stod(cells[2]), lastTime) << "time goes forward";
            lastTime = std::stod(cells[2]);
            lastSpeed = std::stod(cells[3]);
        } else if (cells[0] == "curve" && cells[1].rfind("rim speed", 0) == 0) {
            lastRim = std::stod(cells[3]);
        } else if (cells[0] == "line" && cells[1].rfind("predicted rolling speed", 0) == 0) {
            ASSERT_GE(cells.size(), 9u) << row;
            predicted = std::stod(cells[8]);
        }
    }
    EXPECT_GT(speedRows, 10);
    EXPECT_GE(lastTime, 3.0);
    EXPECT_NEAR(predicted, 2.0, 1e-9);
    EXPECT_NEAR(lastSpeed, 2.0, 0.04);
    EXPECT_NEAR(lastRim, 2.0, 0.04);
}

/// The Record panel's path (`--record` starts it at the first frame): PNG frames, frames.csv and an
/// H.264 movie drawn by the headless renderer, one frame per 0.1 time units (10 per sqrt(d/g)) on the
/// step nearest each frame's time.
TEST(GuiApp, RecordsFramesAndAMovieThroughTheHeadlessRenderer) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    if (std::system("command -v ffprobe >/dev/null 2>&1") != 0) GTEST_SKIP() << "ffmpeg not installed";
    namespace fs = std::filesystem;
    const fs::path folder = fs::path(FURROW_TEST_TMP) / "gui_record";
    fs::remove_all(folder);
    const std::string log = std::string(FURROW_TEST_TMP) + "/gui_record.log";
    ASSERT_EQ(furrowUnderXvfb("gui --size 960 --until-time 2 --record " + folder.string(), log), 0) << "see " << log << ":\n" << readFile(log);

    // frames.csv: one row per frame, times 0.1 apart (within one step, dt = 0.01 tau ~ 2.2e-4 here).
    std::FILE* csv = std::fopen((folder / "frames.csv").c_str(), "r");
    ASSERT_NE(csv, nullptr);
    char header[256];
    ASSERT_NE(std::fgets(header, sizeof header, csv), nullptr);
    std::vector<double> times;
    int frame = 0, width = 0, height = 0;
    long long step = 0;
    double time = 0, tipX = 0, tipY = 0, cx = 0, cy = 0, cw = 0;
    while (std::fscanf(csv, "%d,%lld,%lf,%lf,%lf,%lf,%lf,%lf,%d,%d\n", &frame, &step, &time, &tipX, &tipY, &cx, &cy, &cw, &width,
                       &height) == 10) {
        EXPECT_EQ(frame, static_cast<int>(times.size()));
        EXPECT_EQ(width, 1280);
        EXPECT_EQ(height, 720);
        times.push_back(time);
    }
    std::fclose(csv);
    // Frames at t0, t0 + 0.1, ... up to t = 2; t0 is when the app's first frame asked for recording, which
    // depends on how loaded the machine is: only the spacing and the end are checked.
    ASSERT_GE(times.size(), 2u) << "see " << log << ":\n" << readFile(log);
    EXPECT_GT(times.back(), 2 - 0.1 - 1e-3) << "see " << log << ":\n" << readFile(log);
    for (std::size_t k = 1; k < times.size(); ++k) EXPECT_NEAR(times[k] - times[k - 1], 0.1, 1e-3) << "frame " << k;
    for (std::size_t k = 0; k < times.size(); ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%06zu.png", k);
        EXPECT_TRUE(fs::exists(folder / name)) << name;
    }
    // The movie has every frame.
    const std::string probe = "ffprobe -v error -select_streams v:0 -count_frames -show_entries stream=codec_name,nb_read_frames "
                              "-of csv=p=0 " + (folder / "movie.mp4").string() + " > " + FURROW_TEST_TMP + "/gui_record.probe";
    ASSERT_EQ(std::system(probe.c_str()), 0);
    std::FILE* out = std::fopen((std::string(FURROW_TEST_TMP) + "/gui_record.probe").c_str(), "r");
    ASSERT_NE(out, nullptr);
    char codec[32] = {};
    int frames = 0;
    EXPECT_EQ(std::fscanf(out, "%31[^,],%d", codec, &frames), 2);
    std::fclose(out);
    EXPECT_STREQ(codec, "h264");
    EXPECT_EQ(frames, static_cast<int>(times.size()));
}

/// A recording folder that cannot be made: a clear error, a non-zero exit, nothing left half-made.
TEST(GuiApp, UnwritableRecordingFolderIsRefused) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    namespace fs = std::filesystem;
    const fs::path blocker = fs::path(FURROW_TEST_TMP) / "gui_record_blocker";
    fs::remove_all(blocker);
    std::FILE* file = std::fopen(blocker.c_str(), "w");  // a file where a folder should go
    ASSERT_NE(file, nullptr);
    std::fclose(file);
    const std::string log = std::string(FURROW_TEST_TMP) + "/gui_record_refused.log";
    EXPECT_NE(furrowUnderXvfb("gui --size 960 --frames 30 --record " + (blocker / "inside").string(), log), 0);
    const std::string text = readFile(log);
    EXPECT_NE(text.find("cannot create the recording folder"), std::string::npos) << text;
}

/// A [bed] file that does not fit the scene (another grain count) is refused before the window opens,
/// with the reason and the fix, as `furrow run` refuses it.
TEST(GuiApp, MismatchedBedFileIsRefused) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    namespace fs = std::filesystem;
    const fs::path dir = fs::path(FURROW_TEST_TMP) / "gui_bed";
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::FILE* scene = std::fopen((dir / "tiny.toml").c_str(), "w");
    ASSERT_NE(scene, nullptr);
    std::fputs("name = \"tiny\"\n[grains]\ncount = 60\n[domain]\nlength = 10.0\n[plow]\nenabled = false\n"
               "[preparation]\nsettled_kinetic_energy = 1e-2\nmax_settle_time = 30.0\n", scene);
    std::fclose(scene);
    const std::string prepare = std::string(FURROW_BINARY) + " prepare " + (dir / "tiny.toml").string() + " -o " +
                                (dir / "tiny.state").string() + " -q > " + (dir / "prepare.log").string() + " 2>&1";
    ASSERT_EQ(std::system(prepare.c_str()), 0) << readFile((dir / "prepare.log").string());
    const std::string log = (dir / "gui.log").string();
    const int status = furrowUnderXvfb("gui --frames 5 --set 'bed.file=\"" + (dir / "tiny.state").string() + "\"'", log);
    EXPECT_NE(status, 0);
    const std::string text = readFile(log);
    EXPECT_NE(text.find("the bed has 60 grains, the scene's grains.count is 1500"), std::string::npos) << text;
    EXPECT_NE(text.find("furrow prepare"), std::string::npos) << text;
}

/// A stop is shown whole and printed to the terminal with what to do (issue 14 item 1): here the bed's
/// falling grains pass a tiny overlap guard during the preparation. With --until-time, the app exits
/// with 2 (as `furrow run` does on a blow-up) instead of waiting for a time it cannot reach.
TEST(GuiApp, BlowUpIsPrintedToTheTerminalWithWhatToDo) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    std::filesystem::create_directories(FURROW_TEST_TMP);
    const std::string shot = std::string(FURROW_TEST_TMP) + "/gui_blowup.png";
    const std::string log = std::string(FURROW_TEST_TMP) + "/gui_blowup.log";
    const int status = furrowUnderXvfb("gui --size 960 --until-time 5 --set numerics.max_overlap_fraction=0.001 --screenshot " + shot, log);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << "status " << status << ", see " << log;
    const std::string text = readFile(log);
    EXPECT_NE(text.find("furrow gui: the simulation blew up"), std::string::npos) << text;
    EXPECT_NE(text.find("lower dt/tau"), std::string::npos) << text;
    EXPECT_TRUE(std::filesystem::exists(shot));
}

}  // namespace
