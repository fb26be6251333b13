// Thick lines and arrow heads as world-space triangles; "across" runs -1..1 over a line's width.
#version 330 core
layout(location = 0) in vec2 position;  // (unit: d)
layout(location = 1) in float across;
uniform vec2 u_viewCenter;
uniform vec2 u_viewHalf;
uniform float u_offsetX;
out float v_across;
void main() {
    v_across = across;
    gl_Position = vec4((position + vec2(u_offsetX, 0.0) - u_viewCenter) / u_viewHalf, 0.0, 1.0);
}
