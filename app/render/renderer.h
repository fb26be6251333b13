// furrow — the renderer: draws a RenderSnapshot with OpenGL 3.3 core into the bound framebuffer.
// The same code serves a window (SDL2) and the headless path (OSMesa); it knows nothing of the engine.
//
//   furrow::render::Renderer renderer(getProcAddress);   // a current GL 3.3 core context is needed
//   renderer.draw(snapshot, 1280, 720);
//
// Layers, back to front: background, the flat wall (a band below y = 0), field heatmap, grains (or grains outside the field), floor,
// streamlines, plow blade, overlay (time stamp, scale bar in grain diameters, colour bar).
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "gl_loader.h"
#include "render_error.h"
#include "snapshot.h"

namespace furrow::render {

/// Colours of the fixed elements (linear [0, 1] RGBA); tests read them to find grains and background.
struct Style {
    Rgb background{0.102f, 0.110f, 0.137f};
    Rgb sand{0.871f, 0.757f, 0.553f};         ///< uniformly coloured grains
    Rgb grainUnderField{0.42f, 0.40f, 0.37f}; ///< grains when a field is drawn
    Rgb floor{0.30f, 0.30f, 0.33f};        ///< frozen floor grains, and the flat wall's band below y = 0
    Rgb wallSurface{0.62f, 0.62f, 0.66f};  ///< the flat wall's surface line at y = 0
    Rgb plow{1.0f, 1.0f, 1.0f};
    Rgb plowOutline{0.0f, 0.0f, 0.0f};
    Rgb streamline{1.0f, 1.0f, 1.0f};
    Rgb text{0.95f, 0.95f, 0.95f};
};

class Renderer {
public:
    /// Loads the GL functions and compiles the shaders; throws RenderError.
    explicit Renderer(gl::GetProcAddress getProcAddress);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    /// Draws a frame of width x height pixels into the bound framebuffer (viewport set here).
    void draw(const RenderSnapshot& snapshot, int width, int height) { draw(snapshot, 0, 0, width, height); }
    /// Draws into the framebuffer's rectangle whose lower-left pixel is (x, y); the rest of the
    /// framebuffer is left alone (the app draws the scene straight into its window this way).
    void draw(const RenderSnapshot& snapshot, int x, int y, int width, int height);
    /// Reads the frame back as RGBA8 in GL's order, bottom row first (width * height * 4 bytes); the
    /// movie's yuv420p and the PNG's RGB are made from it as they are (headless/image_output.h).
    void readPixelsBottomUp(int width, int height, std::vector<std::uint8_t>& rgba) const;

    Style style;
    /// Overlay scale: 1 at 720 pixels high (text and bars grow with the image).
    double overlayScale(int height) const { return height / 720.0; }
    /// "OpenGL 3.3 (Core Profile) Mesa ..." and the renderer's name.
    std::string glDescription() const;

private:
    struct Program {
        unsigned id = 0;
        std::map<std::string, int> uniforms;
        int uniform(const char* name);
    };
    unsigned compile(const char* vertex, const char* fragment, const char* name);
    unsigned colormapTexture(ColorMap map);
    void drawDisks(const std::vector<float>& x, const std::vector<float>& y, const std::vector<float>& radius,
                   const std::vector<float>* value, const ColorScale* scale, Rgb color, float alpha, float minRadius,
                   float grow, float rim);
    /// Uploads `floats` floats of scratch_ into buffer (bound to GL_ARRAY_BUFFER), whose storage holds
    /// `capacity` bytes: the storage is reallocated only when it must grow (llvmpipe pays for a new one
    /// with fresh pages every frame otherwise).
    void upload(unsigned buffer, size_t& capacity, size_t floats);
    void drawField(const FieldImage& field);
    void drawStreamlines(const std::vector<Polyline>& lines);
    void drawOverlay(const RenderSnapshot& snapshot);
    /// Periodic images k (shift k L) of an x range that the view needs.
    void imagesOf(double minX, double maxX, int& first, int& last) const;
    void setView(Program& program);

    Program grain_, field_, line_, overlay_;
    // Disks: one point a disk with the disk's x, y, radius and value (4 floats), drawn as a point sprite;
    // disks larger than the context's largest point as quads, four such vertices a disk (corner k of disk i
    // is vertex 4 i + k, the corner itself gl_VertexID & 3) and two triangles from a fixed index buffer.
    unsigned diskVao_ = 0, diskBuffer_ = 0, diskIndexBuffer_ = 0;
    size_t diskBufferBytes_ = 0, diskIndexCount_ = 0;
    float largestPoint_ = 1;  ///< the context's largest point size (unit: pixels)
    unsigned fieldVao_ = 0, fieldQuadBuffer_ = 0, fieldTexture_ = 0;
    unsigned lineVao_ = 0, lineBuffer_ = 0;
    unsigned overlayVao_ = 0, overlayBuffer_ = 0;
    unsigned fontTexture_ = 0;
    std::map<ColorMap, unsigned> colormaps_;

    // Per-frame view, set by draw().
    int x_ = 0, y_ = 0, width_ = 0, height_ = 0;
    double centerX_ = 0, centerY_ = 0, halfWidth_ = 1, halfHeight_ = 1, pixel_ = 1, length_ = 1;
    std::vector<float> scratch_;          ///< drawDisks' vertices, periodic image after image
    std::vector<size_t> imageInstances_;  ///< drawDisks' disk count per periodic image
    std::vector<std::uint8_t> fieldPixels_;
    std::vector<float> visibleX_, visibleY_, visibleRadius_;  ///< grains not under the field
};

}  // namespace furrow::render
