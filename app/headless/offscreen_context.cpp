// furrow — the OSMesa context (see offscreen_context.h). Only this file includes GL/osmesa.h, whose
// GL/gl.h would clash with the renderer's GL/glcorearb.h.
#include "offscreen_context.h"

#include <GL/osmesa.h>

#include <cstdlib>
#include <string>

#include "render_error.h"

namespace furrow::headless {

OffscreenContext::OffscreenContext(int width, int height) : width_(width), height_(height) {
    // llvmpipe rasterizes on the thread that draws, with no raster threads of its own, unless LP_NUM_THREADS
    // says otherwise (Mesa reads it once, at the process's first context): a recording runs beside the
    // simulation's threads, and one thread spends the least CPU a frame and preempts one core at a time
    // (bench/RESULTS.md, "Simulation slowdown when recording").
    ::setenv("LP_NUM_THREADS", "0", 0);
    const int attributes[] = {OSMESA_FORMAT,
                              OSMESA_RGBA,
                              OSMESA_DEPTH_BITS,
                              0,
                              OSMESA_STENCIL_BITS,
                              0,
                              OSMESA_ACCUM_BITS,
                              0,
                              OSMESA_PROFILE,
                              OSMESA_CORE_PROFILE,
                              OSMESA_CONTEXT_MAJOR_VERSION,
                              3,
                              OSMESA_CONTEXT_MINOR_VERSION,
                              3,
                              0};
    OSMesaContext context = OSMesaCreateContextAttribs(attributes, nullptr);
    if (!context)
        throw render::RenderError("OSMesa could not create an OpenGL 3.3 core context (is libosmesa6 from Mesa >= 17 installed?)");
    context_ = context;
    buffer_.resize(static_cast<size_t>(width) * static_cast<size_t>(height) * 4);
    if (!OSMesaMakeCurrent(context, buffer_.data(), GL_UNSIGNED_BYTE, width, height)) {
        OSMesaDestroyContext(context);
        context_ = nullptr;
        throw render::RenderError("OSMesa could not make a " + std::to_string(width) + "x" + std::to_string(height) +
                                  " context current");
    }
}

OffscreenContext::~OffscreenContext() {
    if (context_) OSMesaDestroyContext(static_cast<OSMesaContext>(context_));
}

void* OffscreenContext::getProcAddress(const char* name) { return reinterpret_cast<void*>(OSMesaGetProcAddress(name)); }

}  // namespace furrow::headless
