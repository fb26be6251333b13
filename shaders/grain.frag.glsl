// Anti-aliased disk: coverage from the distance to the edge; a darker rim separates touching grains.
#version 330 core
flat in vec2 v_center;
flat in float v_radius;
flat in vec3 v_color;
uniform vec4 u_color;          // its alpha scales the coverage
uniform float u_rim;           // rim width (unit: pixels); 0 for none
out vec4 fragColor;
void main() {
    float d = length(gl_FragCoord.xy - v_center);
    float coverage = clamp(v_radius - d + 0.5, 0.0, 1.0);
    if (coverage <= 0.0) discard;
    vec3 c = v_color;
    if (u_rim > 0.0 && v_radius > 4.0) c *= mix(1.0, 0.62, smoothstep(v_radius - u_rim - 1.0, v_radius - u_rim, d));
    fragColor = vec4(c, coverage * u_color.a);
}
