// The coarse-grained field: one textured rectangle in world coordinates.
#version 330 core
layout(location = 0) in vec2 corner;  // [0, 1]^2
uniform vec2 u_viewCenter;
uniform vec2 u_viewHalf;
uniform vec2 u_origin;  // lower-left corner of the grid (unit: d)
uniform vec2 u_size;    // extent of the grid (unit: d)
out vec2 v_uv;
void main() {
    v_uv = corner;
    gl_Position = vec4((u_origin + corner * u_size - u_viewCenter) / u_viewHalf, 0.0, 1.0);
}
