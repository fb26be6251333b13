// furrow tests — the app under Xvfb (Mesa's software GL): `furrow gui --frames N --screenshot FILE`
// opens the window on the default scene, runs N frames once the plow is placed, and saves the window.
// The screenshot must show grains (viridis speed colours), the plow (white blade) and the plots (the
// lift and drag line colours below the scene).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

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

TEST(GuiApp, ScreenshotUnderXvfbShowsGrainsPlowAndPlots) {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed (apt-get install xvfb xauth)";
    std::filesystem::create_directories(FURROW_TEST_TMP);
    const std::string shot = std::string(FURROW_TEST_TMP) + "/gui.png";
    std::filesystem::remove(shot);
    const std::string command = std::string("xvfb-run -a -s '-screen 0 1280x720x24' ") + FURROW_BINARY +
                                " gui --size 1280 --frames 40 --screenshot " + shot + " > " + FURROW_TEST_TMP + "/gui.log 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << "see " << FURROW_TEST_TMP << "/gui.log";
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

}  // namespace
