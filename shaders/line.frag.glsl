#version 330 core
in float v_across;
uniform vec4 u_color;
uniform float u_halfWidth;  // half the drawn width, without the anti-aliasing pixel (unit: pixels)
out vec4 fragColor;
void main() {
    // The strip is one pixel wider than the line on each side: coverage falls off over that pixel.
    float d = abs(v_across) * (u_halfWidth + 1.0);
    float coverage = clamp(u_halfWidth - d + 0.5, 0.0, 1.0);
    fragColor = vec4(u_color.rgb, u_color.a * coverage);
}
