// Instanced disks: one quad per grain, the disk cut out in the fragment shader.
#version 330 core
layout(location = 0) in vec2 corner;   // quad corner in [-1, 1]^2
layout(location = 1) in vec2 center;   // per instance (unit: d)
layout(location = 2) in float radius;  // per instance (unit: d)
layout(location = 3) in float value;   // per instance: the coloured quantity
uniform vec2 u_viewCenter;   // world point at the image centre (unit: d)
uniform vec2 u_viewHalf;     // half the visible width and height (unit: d)
uniform float u_offsetX;     // periodic image shift, a multiple of L (unit: d)
uniform float u_pixel;       // world size of one pixel (unit: d)
uniform float u_minRadius;   // smallest drawn radius (unit: pixels)
uniform float u_grow;        // added to every radius, for outlines (unit: pixels)
out vec2 v_local;            // fragment position from the centre (unit: pixels)
out float v_radius;          // drawn radius (unit: pixels)
out float v_value;
void main() {
    float r = max(radius / u_pixel, u_minRadius) + u_grow;
    float extent = r + 1.0;  // one pixel more for the anti-aliased edge
    vec2 p = center + vec2(u_offsetX, 0.0) + corner * extent * u_pixel;
    v_local = corner * extent;
    v_radius = r;
    v_value = value;
    gl_Position = vec4((p - u_viewCenter) / u_viewHalf, 0.0, 1.0);
}
