// Screen-space overlay (text, colour bar, scale bar, panels), positions in pixels from the top left.
#version 330 core
layout(location = 0) in vec2 position;
layout(location = 1) in vec2 uv;
layout(location = 2) in vec4 color;
layout(location = 3) in float kind;  // 0 solid, 1 glyph (font texture), 2 colour map at uv.x
uniform vec2 u_screen;               // image size (unit: pixels)
out vec2 v_uv;
out vec4 v_color;
flat out int v_kind;
void main() {
    v_uv = uv;
    v_color = color;
    v_kind = int(kind + 0.5);
    gl_Position = vec4(position.x / u_screen.x * 2.0 - 1.0, 1.0 - position.y / u_screen.y * 2.0, 0.0, 1.0);
}
