// Premultiplied RGBA cells, bilinearly filtered; cells with no material (alpha 0) cut a clean edge.
#version 330 core
in vec2 v_uv;
uniform sampler2D u_field;
uniform vec2 u_texel;  // the outer half cells are the cell centres' extrapolation (unit: texture coordinates)
out vec4 fragColor;
void main() {
    vec4 s = texture(u_field, clamp(v_uv, 0.5 * u_texel, 1.0 - 0.5 * u_texel));
    if (s.a < 0.5) discard;
    fragColor = vec4(s.rgb / s.a, 1.0);
}
