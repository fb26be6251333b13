// furrow — the app's widgets (widgets.h).
#include "widgets.h"

#include <imgui.h>
#include <imgui_internal.h>  // TempInputIsActive: is the slider a text field right now

#include "scene_keys.h"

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

bool sceneKeyTooltip(const char* dotted, const char* note) {
    const SceneKey* key = findSceneKey(dotted);
    if (!key) return false;
    if (!ImGui::IsItemHovered()) return true;
    ImGui::BeginTooltip();
    ImGui::PushTextWrapPos(ImGui::GetFontSize() * 32);
    ImGui::TextUnformatted(key->doc.c_str());
    ImGui::TextDisabled("scene key %s%s%s", key->name.c_str(), key->unit.empty() ? "" : ", unit: ", key->unit.c_str());
    if (key->type == SceneKeyType::number || key->type == SceneKeyType::integer)
        ImGui::TextDisabled("range: %s; default %s", key->range.text().c_str(), key->defaultText.c_str());
    else
        ImGui::TextDisabled("default %s", key->defaultText.c_str());
    if (note) ImGui::TextUnformatted(note);
    ImGui::PopTextWrapPos();
    ImGui::EndTooltip();
    return true;
}

void tooltip(const char* text) {
    if (!ImGui::IsItemHovered()) return;
    ImGui::BeginTooltip();
    ImGui::PushTextWrapPos(ImGui::GetFontSize() * 32);
    ImGui::TextUnformatted(text);
    ImGui::PopTextWrapPos();
    ImGui::EndTooltip();
}

}  // namespace furrow::gui
