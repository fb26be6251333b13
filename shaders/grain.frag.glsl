// Anti-aliased disk: coverage from the distance to the edge; a darker rim separates touching grains.
// What is the same for every fragment of a disk (where its rim starts) comes from the vertex shader: the
// software rasterizer runs this shader for every pixel of every disk, and a per-disk test or edge computed
// here costs each of them (the rim's test and edges here were 6-7 % of the drawing on the paper scene:
// bench/RESULTS.md, "Session 11: recording").
#version 330 core
flat in vec2 v_center;
flat in float v_radius;
flat in vec3 v_color;
flat in float v_rimStart;      // distance from the centre where the rim's darkening starts (unit: pixels); huge for none
uniform vec4 u_color;          // its alpha scales the coverage
out vec4 fragColor;
void main() {
    float d = length(gl_FragCoord.xy - v_center);
    float coverage = clamp(v_radius - d + 0.5, 0.0, 1.0);
    if (coverage <= 0.0) discard;
    // smoothstep(v_rimStart, v_rimStart + 1, d), darkening to 0.62 over the rim's inner pixel.
    float t = clamp(d - v_rimStart, 0.0, 1.0);
    fragColor = vec4(v_color * mix(1.0, 0.62, t * t * (3.0 - 2.0 * t)), coverage * u_color.a);
}
