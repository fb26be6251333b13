// Instanced disks: one quad per grain, the disk cut out in the fragment shader. The colour is a
// per-grain constant, so it is looked up here, once per corner, not once per pixel.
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
uniform sampler2D u_colormap;  // 256 x 1 lookup table
uniform int u_mapped;          // 1: colour from value through the map; 0: u_color
uniform vec4 u_color;          // uniform colour
uniform vec2 u_range;          // values at the ends of the map
uniform int u_log;             // logarithmic mapping
out vec2 v_local;            // fragment position from the centre (unit: pixels)
out float v_radius;          // drawn radius (unit: pixels)
flat out vec3 v_color;
void main() {
    float r = max(radius / u_pixel, u_minRadius) + u_grow;
    float extent = r + 1.0;  // one pixel more for the anti-aliased edge
    vec2 p = center + vec2(u_offsetX, 0.0) + corner * extent * u_pixel;
    v_local = corner * extent;
    v_radius = r;
    vec3 c = u_color.rgb;
    if (u_mapped == 1) {
        float t = u_log == 1 ? (log(max(value, u_range.x)) - log(u_range.x)) / (log(u_range.y) - log(u_range.x))
                             : (value - u_range.x) / (u_range.y - u_range.x);
        c = textureLod(u_colormap, vec2(clamp(t, 0.0, 1.0) * (255.0 / 256.0) + 0.5 / 256.0, 0.5), 0.0).rgb;
    }
    v_color = c;
    gl_Position = vec4((p - u_viewCenter) / u_viewHalf, 0.0, 1.0);
}
