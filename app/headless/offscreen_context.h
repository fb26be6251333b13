// furrow — an offscreen OpenGL 3.3 core context on OSMesa (Mesa's software rasterizer, llvmpipe):
// no X server, no GPU. The renderer draws into its buffer like into a window.
#pragma once

#include <vector>

namespace furrow::headless {

class OffscreenContext {
public:
    /// Creates a width x height RGBA context and makes it current on this thread; throws
    /// render::RenderError if OSMesa cannot give a 3.3 core profile. Sets LP_NUM_THREADS=0 unless it is
    /// set: llvmpipe draws on the calling thread only.
    OffscreenContext(int width, int height);
    ~OffscreenContext();
    OffscreenContext(const OffscreenContext&) = delete;
    OffscreenContext& operator=(const OffscreenContext&) = delete;

    /// The function lookup to hand to render::Renderer.
    static void* getProcAddress(const char* name);

    int width() const { return width_; }
    int height() const { return height_; }

private:
    void* context_ = nullptr;  // OSMesaContext
    std::vector<unsigned char> buffer_;
    int width_ = 0, height_ = 0;
};

}  // namespace furrow::headless
