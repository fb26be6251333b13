// furrow tests — the app's widgets in a bare Dear ImGui context (no window, no GL): input is fed to
// ImGuiIO frame by frame, as a backend would, and the widget's answers are checked.
#include <gtest/gtest.h>

#include <imgui.h>

#include "widgets.h"

namespace {

constexpr int kEnterKey = 13;  // an index into io.KeysDown, as a backend maps ImGuiKey_Enter

/// A bare ImGui context with one window holding one committedSlider (alpha in [10, 170]).
class SliderHarness {
public:
    SliderHarness() {
        ImGui::CreateContext();
        ImGuiIO& io = ImGui::GetIO();
        io.IniFilename = nullptr;
        io.DisplaySize = ImVec2(800, 600);
        io.DeltaTime = 1.0f / 60;
        io.KeyMap[ImGuiKey_Enter] = kEnterKey;
        unsigned char* pixels = nullptr;
        int width = 0, height = 0;
        io.Fonts->GetTexDataAsRGBA32(&pixels, &width, &height);  // builds the font atlas
        frame();  // lays the slider out
    }
    ~SliderHarness() { ImGui::DestroyContext(); }

    /// One frame with the input set before it; true if the slider said "apply".
    bool frame() {
        ImGui::NewFrame();
        ImGui::SetNextWindowPos(ImVec2(0, 0));
        ImGui::SetNextWindowSize(ImVec2(400, 200));
        ImGui::Begin("panel");
        const bool apply = furrow::gui::committedSlider("angle alpha", value, 10.0, 170.0, "%.1f deg");
        sliderMin = ImGui::GetItemRectMin(), sliderMax = ImGui::GetItemRectMax();
        ImGui::Button("elsewhere");
        buttonCentre = ImVec2((ImGui::GetItemRectMin().x + ImGui::GetItemRectMax().x) / 2,
                              (ImGui::GetItemRectMin().y + ImGui::GetItemRectMax().y) / 2);
        ImGui::End();
        ImGui::Render();
        if (apply) applied.push_back(value);
        return apply;
    }
    /// Presses and releases the left button at p (two frames each way).
    void click(ImVec2 p, bool ctrl = false) {
        ImGuiIO& io = ImGui::GetIO();
        io.MousePos = p;
        io.KeyCtrl = ctrl;
        io.MouseDown[0] = true;
        frame();
        io.MouseDown[0] = false;
        frame();
        io.KeyCtrl = false;
        frame();
    }
    void type(const char* text) {
        for (const char* c = text; *c; ++c) {
            ImGui::GetIO().AddInputCharacter(static_cast<unsigned char>(*c));
            frame();
        }
    }
    void pressEnter() {
        ImGui::GetIO().KeysDown[kEnterKey] = true;
        frame();
        ImGui::GetIO().KeysDown[kEnterKey] = false;
        frame();
    }
    ImVec2 sliderAt(float fraction) const {
        return ImVec2(sliderMin.x + fraction * (sliderMax.x - sliderMin.x), (sliderMin.y + sliderMax.y) / 2);
    }

    double value = 45.0;
    std::vector<double> applied;  ///< the values the slider said to apply, in order
    ImVec2 sliderMin, sliderMax, buttonCentre;
};

/// Typing "30" over 45 must not apply 3 on the way (it laid the blade into the bed and blew the default
/// scene up, issue 14 item 1): nothing applies while typing, 30 applies on Enter.
TEST(Widgets, TypedSliderValueAppliesOnEnterOnly) {
    SliderHarness ui;
    ui.click(ui.sliderAt(0.5f), true);  // Ctrl+click: the slider becomes a text field
    ui.applied.clear();
    ui.type("30");
    EXPECT_TRUE(ui.applied.empty()) << "applied while typing: " << ui.applied.front();
    EXPECT_NEAR(ui.value, 30.0, 1e-4);  // what is typed shows
    ui.pressEnter();
    ASSERT_FALSE(ui.applied.empty());
    for (double v : ui.applied) EXPECT_NEAR(v, 30.0, 1e-4);
}

/// Leaving the field (a click elsewhere) applies the typed value too; out-of-range values are clamped.
TEST(Widgets, TypedSliderValueAppliesOnFocusLossClamped) {
    SliderHarness ui;
    ui.click(ui.sliderAt(0.5f), true);
    ui.applied.clear();
    ui.type("3");
    EXPECT_TRUE(ui.applied.empty());
    ui.click(ui.buttonCentre);
    ASSERT_FALSE(ui.applied.empty());
    EXPECT_NEAR(ui.applied.back(), 10.0, 1e-4);  // 3 is below the slider's 10
}

/// Dragging stays live: the value applies while the mouse moves, before the button is released.
TEST(Widgets, DraggedSliderValueAppliesLive) {
    SliderHarness ui;
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ui.sliderAt(0.5f);
    io.MouseDown[0] = true;
    ui.frame();
    ui.frame();
    ui.applied.clear();
    io.MousePos = ui.sliderAt(0.8f);
    ui.frame();
    ASSERT_FALSE(ui.applied.empty()) << "a drag did not apply before release";
    EXPECT_GT(ui.applied.back(), 45.0);
    io.MouseDown[0] = false;
    ui.frame();
}

}  // namespace
