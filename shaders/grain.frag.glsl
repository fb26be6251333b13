// Anti-aliased disk: coverage from the distance to the edge; a darker rim separates touching grains.
#version 330 core
in vec2 v_local;
in float v_radius;
in float v_value;
uniform sampler2D u_colormap;  // 256 x 1 lookup table
uniform int u_mapped;          // 1: colour from value through the map; 0: u_color
uniform vec4 u_color;          // uniform colour; its alpha scales the coverage in both modes
uniform vec2 u_range;          // values at the ends of the map
uniform int u_log;             // logarithmic mapping
uniform float u_rim;           // rim width (unit: pixels); 0 for none
out vec4 fragColor;
void main() {
    float d = length(v_local);
    float coverage = clamp(v_radius - d + 0.5, 0.0, 1.0);
    if (coverage <= 0.0) discard;
    vec3 c = u_color.rgb;
    if (u_mapped == 1) {
        float t = u_log == 1 ? (log(max(v_value, u_range.x)) - log(u_range.x)) / (log(u_range.y) - log(u_range.x))
                             : (v_value - u_range.x) / (u_range.y - u_range.x);
        c = texture(u_colormap, vec2(clamp(t, 0.0, 1.0) * (255.0 / 256.0) + 0.5 / 256.0, 0.5)).rgb;
    }
    if (u_rim > 0.0 && v_radius > 4.0) c *= mix(1.0, 0.62, smoothstep(v_radius - u_rim - 1.0, v_radius - u_rim, d));
    fragColor = vec4(c, coverage * u_color.a);
}
