// furrow — the app's small widgets on top of Dear ImGui (no SDL, no GL: testable in a bare ImGui context).
#pragma once

namespace furrow::gui {

/// A slider for a double whose value reaches the simulation only when it is meant: a drag applies live
/// (each frame it moves), but a value typed into it (Ctrl+click or double-click turns it into a text
/// field) applies on Enter or when the field loses focus, never keystroke by keystroke ("30" typed over
/// 45 would pass through 3). Typed values are clamped to [low, high]. Returns true when `value` should
/// be applied now; value shows what is being typed meanwhile.
bool committedSlider(const char* label, double& value, double low, double high, const char* format, bool log = false);

/// The scene keys behind the app's controls, in panel order: their tooltips come from the scene
/// schema's rows (io/scene_keys.h: doc, unit, range, default).
inline constexpr const char* kControlKeys[] = {
    "plow.speed",        "plow.angle",         "plow.tip_depth",     "plow.lowering_speed",
    "numerics.dt_over_tau", "numerics.threads", "material.friction", "material.eta",
    "material.restitution", "material.stiffness", "material.tangential_damping", "material.tangential_model",
};

/// When the last item is hovered, a tooltip with the scene key's doc, unit, range and default, and
/// `note` (the control's own range or behaviour) if given. False if the schema has no such key.
bool sceneKeyTooltip(const char* dotted, const char* note = nullptr);
/// When the last item is hovered, a tooltip with text.
void tooltip(const char* text);

}  // namespace furrow::gui
