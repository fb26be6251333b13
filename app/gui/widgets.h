// furrow — the app's small widgets on top of Dear ImGui (no SDL, no GL: testable in a bare ImGui context).
#pragma once

namespace furrow::gui {

/// A slider for a double whose value reaches the simulation only when it is meant: a drag applies live
/// (each frame it moves), but a value typed into it (Ctrl+click or double-click turns it into a text
/// field) applies on Enter or when the field loses focus, never keystroke by keystroke ("30" typed over
/// 45 would pass through 3). Typed values are clamped to [low, high]. Returns true when `value` should
/// be applied now; value shows what is being typed meanwhile.
bool committedSlider(const char* label, double& value, double low, double high, const char* format, bool log = false);

}  // namespace furrow::gui
