// Disks: one point sprite per grain (gl_PointSize), or a quad of four corners when a disk is larger than
// the context's largest point; the disk is cut out in the fragment shader from the distance of the
// fragment to the disk's centre in window coordinates. The colour is a per-grain constant, so it is
// looked up here, once per vertex, not once per pixel.
#version 330 core
layout(location = 1) in vec2 center;   // the grain's, at each of its vertices (unit: d)
layout(location = 2) in float radius;  // (unit: d)
layout(location = 3) in float value;   // the coloured quantity
uniform vec2 u_viewCenter;   // world point at the viewport's centre (unit: d)
uniform vec2 u_viewHalf;     // half the viewport's width and height (unit: d)
uniform vec4 u_viewport;     // the viewport: x, y, width, height (unit: pixels)
uniform int u_points;        // 1: one point a disk; 0: corner gl_VertexID & 3 of a quad
uniform float u_offsetX;     // periodic image shift, a multiple of L (unit: d)
uniform float u_pixel;       // world size of one pixel (unit: d)
uniform float u_minRadius;   // smallest drawn radius (unit: pixels)
uniform float u_grow;        // added to every radius, for outlines (unit: pixels)
uniform float u_rim;         // rim width (unit: pixels); 0 for none
uniform sampler2D u_colormap;  // 256 x 1 lookup table
uniform int u_mapped;          // 1: colour from value through the map; 0: u_color
uniform vec4 u_color;          // uniform colour
uniform vec2 u_range;          // values at the ends of the map
uniform int u_log;             // logarithmic mapping
flat out vec2 v_center;      // the disk's centre in window coordinates, as gl_FragCoord (unit: pixels)
flat out float v_radius;     // drawn radius (unit: pixels)
flat out vec3 v_color;
flat out float v_rimStart;   // where the rim starts darkening (unit: pixels from the centre); 1e30: no rim
void main() {
    float r = max(radius / u_pixel, u_minRadius) + u_grow;
    // Fragments farther than r + 0.5 from the centre have no coverage (grain.frag.glsl); 0.1 pixel more
    // covers the rasterizer's snapping of positions (1/256 pixel in llvmpipe).
    float extent = r + 0.6;
    vec2 ndc = (center + vec2(u_offsetX, 0.0) - u_viewCenter) / u_viewHalf;
    v_center = u_viewport.xy + (ndc * 0.5 + 0.5) * u_viewport.zw;
    v_radius = r;
    // Disks of 4 pixels or less have no rim (it would cover them).
    v_rimStart = u_rim > 0.0 && r > 4.0 ? r - u_rim - 1.0 : 1e30;
    if (u_points == 1) {
        gl_PointSize = 2.0 * extent;
    } else {
        // Corner k of the quad: (-1, -1), (1, -1), (1, 1), (-1, 1).
        int k = gl_VertexID & 3;
        ndc += vec2(k == 1 || k == 2 ? 1.0 : -1.0, k >= 2 ? 1.0 : -1.0) * (extent * u_pixel) / u_viewHalf;
    }
    vec3 c = u_color.rgb;
    if (u_mapped == 1) {
        float t = u_log == 1 ? (log(max(value, u_range.x)) - log(u_range.x)) / (log(u_range.y) - log(u_range.x))
                             : (value - u_range.x) / (u_range.y - u_range.x);
        c = textureLod(u_colormap, vec2(clamp(t, 0.0, 1.0) * (255.0 / 256.0) + 0.5 / 256.0, 0.5), 0.0).rgb;
    }
    v_color = c;
    gl_Position = vec4(ndc, 0.0, 1.0);
}
