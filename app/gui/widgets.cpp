// furrow — the app's widgets (widgets.h).
#include "widgets.h"

#include <imgui.h>
#include <imgui_internal.h>  // TempInputIsActive: is the slider a text field right now

namespace furrow::gui {

bool committedSlider(const char* label, double& value, double low, double high, const char* format, bool log) {
    float v = static_cast<float>(value);
    const ImGuiSliderFlags flags = ImGuiSliderFlags_AlwaysClamp | (log ? ImGuiSliderFlags_Logarithmic : ImGuiSliderFlags_None);
    const bool changed = ImGui::SliderFloat(label, &v, static_cast<float>(low), static_cast<float>(high), format, flags);
    if (changed) value = v;
    const bool typing = ImGui::TempInputIsActive(ImGui::GetItemID());
    // A drag applies as it moves; typing applies once the field is left (Enter, Tab, a click elsewhere).
    return (changed && !typing) || ImGui::IsItemDeactivatedAfterEdit();
}

}  // namespace furrow::gui
