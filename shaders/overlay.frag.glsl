#version 330 core
in vec2 v_uv;
in vec4 v_color;
flat in int v_kind;
uniform sampler2D u_font;      // glyph atlas, coverage in the red channel
uniform sampler2D u_colormap;  // 256 x 1
out vec4 fragColor;
void main() {
    if (v_kind == 1) {
        float a = texture(u_font, v_uv).r;
        if (a < 0.5) discard;
        fragColor = v_color;
    } else if (v_kind == 2) {
        fragColor = vec4(texture(u_colormap, vec2(v_uv.x * (255.0 / 256.0) + 0.5 / 256.0, 0.5)).rgb, v_color.a);
    } else {
        fragColor = v_color;
    }
}
