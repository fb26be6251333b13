// furrow — the OpenGL 3.3 core renderer (see renderer.h).
#include "renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "font.h"
#include "shaders.h"

namespace furrow::render {

namespace {

/// Overlay vertex: pixel position, texture coordinate, colour, kind (0 solid, 1 glyph, 2 colour map).
constexpr int kOverlayFloats = 9;

struct Overlay {
    std::vector<float> v;
    void vertex(float x, float y, float u, float w, const float* rgba, float kind) {
        v.insert(v.end(), {x, y, u, w, rgba[0], rgba[1], rgba[2], rgba[3], kind});
    }
    /// An axis-aligned rectangle; u0..u1, v0..v1 its texture coordinates.
    void rect(float x0, float y0, float x1, float y1, const float* rgba, float kind = 0, float u0 = 0, float v0 = 0, float u1 = 1,
              float v1 = 1) {
        vertex(x0, y0, u0, v0, rgba, kind);
        vertex(x1, y0, u1, v0, rgba, kind);
        vertex(x1, y1, u1, v1, rgba, kind);
        vertex(x0, y0, u0, v0, rgba, kind);
        vertex(x1, y1, u1, v1, rgba, kind);
        vertex(x0, y1, u0, v1, rgba, kind);
    }
    /// Text with its top-left corner at (x, y), glyphs scale pixels per font pixel.
    void text(const std::string& s, float x, float y, float scale, const float* rgba) {
        constexpr float atlasWidth = (kLastGlyph - kFirstGlyph + 1) * kGlyphColumns;
        for (char c : s) {
            if (c != ' ') {
                const int g = (c < kFirstGlyph || c > kLastGlyph ? '?' : c) - kFirstGlyph;
                rect(x, y, x + kGlyphColumns * scale, y + kGlyphRows * scale, rgba, 1, g * kGlyphColumns / atlasWidth, 0,
                     (g + 1) * kGlyphColumns / atlasWidth, 1);
            }
            x += (kGlyphColumns + 1) * scale;
        }
    }
};

float textWidth(const std::string& s, float scale) {
    return s.empty() ? 0.f : (static_cast<float>(s.size()) * (kGlyphColumns + 1) - 1) * scale;
}

/// A tick label: up to three significant digits, no trailing zeros.
std::string tickLabel(double value) {
    char buffer[32];
    if (value != 0 && (std::fabs(value) >= 1e5 || std::fabs(value) < 1e-3)) std::snprintf(buffer, sizeof buffer, "%.0e", value);
    else std::snprintf(buffer, sizeof buffer, "%.3g", value);
    return buffer;
}

/// Tick values of a colour scale, within [low, high].
std::vector<double> ticks(const ColorScale& scale) {
    std::vector<double> out;
    const double lo = scale.low, hi = scale.high;
    if (scale.log) {
        const int first = static_cast<int>(std::ceil(std::log10(lo) - 1e-9)), last = static_cast<int>(std::floor(std::log10(hi) + 1e-9));
        if (last - first >= 1) {
            const int stride = std::max(1, (last - first + 4) / 5);
            for (int e = first; e <= last; e += stride) out.push_back(std::pow(10.0, e));
            return out;
        }
        // Less than a decade and a bit: 1, 2, 5 steps.
        for (int e = first - 1; e <= last; ++e)
            for (double m : {1.0, 2.0, 5.0}) {
                const double v = m * std::pow(10.0, e);
                if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) out.push_back(v);
            }
        return out;
    }
    const double raw = (hi - lo) / 4;
    const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
    double step = magnitude;
    for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
        if (m * magnitude >= raw) {
            step = m * magnitude;
            break;
        }
    for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step) out.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
    return out;
}

/// Position of value along a colour scale, in [0, 1].
double scalePosition(const ColorScale& scale, double value) {
    if (scale.log) return (std::log(value) - std::log(scale.low)) / (std::log(scale.high) - std::log(scale.low));
    return (value - scale.low) / (scale.high - scale.low);
}

void rgba(float* out, Rgb c, float a) {
    out[0] = c.r;
    out[1] = c.g;
    out[2] = c.b;
    out[3] = a;
}

}  // namespace

int Renderer::Program::uniform(const char* name) {
    auto it = uniforms.find(name);
    if (it != uniforms.end()) return it->second;
    const int location = gl::GetUniformLocation(id, name);
    uniforms.emplace(name, location);
    return location;
}

unsigned Renderer::compile(const char* vertex, const char* fragment, const char* name) {
    auto stage = [&](GLenum type, const char* source) {
        const GLuint shader = gl::CreateShader(type);
        gl::ShaderSource(shader, 1, &source, nullptr);
        gl::CompileShader(shader);
        GLint ok = 0;
        gl::GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
        if (!ok) {
            char log[2048] = {};
            gl::GetShaderInfoLog(shader, sizeof log, nullptr, log);
            throw RenderError(std::string("shader ") + name + (type == GL_VERTEX_SHADER ? ".vert" : ".frag") + " does not compile: " + log);
        }
        return shader;
    };
    const GLuint vs = stage(GL_VERTEX_SHADER, vertex), fs = stage(GL_FRAGMENT_SHADER, fragment);
    const GLuint program = gl::CreateProgram();
    gl::AttachShader(program, vs);
    gl::AttachShader(program, fs);
    gl::LinkProgram(program);
    gl::DeleteShader(vs);
    gl::DeleteShader(fs);
    GLint ok = 0;
    gl::GetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[2048] = {};
        gl::GetProgramInfoLog(program, sizeof log, nullptr, log);
        throw RenderError(std::string("shader program ") + name + " does not link: " + log);
    }
    return program;
}

Renderer::Renderer(gl::GetProcAddress getProcAddress) {
    const std::string missing = gl::load(getProcAddress);
    if (!missing.empty()) throw RenderError("the GL context lacks " + missing + " (OpenGL 3.3 core is needed)");
    const char* version = reinterpret_cast<const char*>(gl::GetString(GL_VERSION));
    int major = 0, minor = 0;
    if (!version || std::sscanf(version, "%d.%d", &major, &minor) != 2 || major * 10 + minor < 33)
        throw RenderError(std::string("OpenGL 3.3 core is needed, the context has ") + (version ? version : "no version"));

    grain_.id = compile(shaders::grain_vert, shaders::grain_frag, "grain");
    field_.id = compile(shaders::field_vert, shaders::field_frag, "field");
    line_.id = compile(shaders::line_vert, shaders::line_frag, "line");
    overlay_.id = compile(shaders::overlay_vert, shaders::overlay_frag, "overlay");

    // Disks: a point sprite a disk. Not an instanced quad: llvmpipe runs its vertex pipeline once per
    // instance, and rasterizes a point as one rectangle where a quad is two triangles, each with its own
    // set-up and the blocks along the diagonal shaded twice; triangle set-up and those blocks were most of
    // the drawing's time (bench/RESULTS.md, "Session 9: recording").
    gl::GenVertexArrays(1, &diskVao_);
    gl::BindVertexArray(diskVao_);
    gl::GenBuffers(1, &diskBuffer_);
    gl::BindBuffer(GL_ARRAY_BUFFER, diskBuffer_);
    const GLsizei stride = 4 * sizeof(float);
    gl::EnableVertexAttribArray(1);
    gl::VertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, stride, nullptr);
    gl::EnableVertexAttribArray(2);
    gl::VertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(2 * sizeof(float)));
    gl::EnableVertexAttribArray(3);
    gl::VertexAttribPointer(3, 1, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(3 * sizeof(float)));
    gl::GenBuffers(1, &diskIndexBuffer_);
    gl::BindBuffer(GL_ELEMENT_ARRAY_BUFFER, diskIndexBuffer_);  // part of diskVao_'s state
    float pointSizes[2] = {1, 1};
    gl::GetFloatv(GL_POINT_SIZE_RANGE, pointSizes);
    largestPoint_ = pointSizes[1];

    const float unit[] = {0, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1};
    gl::GenVertexArrays(1, &fieldVao_);
    gl::BindVertexArray(fieldVao_);
    gl::GenBuffers(1, &fieldQuadBuffer_);
    gl::BindBuffer(GL_ARRAY_BUFFER, fieldQuadBuffer_);
    gl::BufferData(GL_ARRAY_BUFFER, sizeof unit, unit, GL_STATIC_DRAW);
    gl::EnableVertexAttribArray(0);
    gl::VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
    gl::GenTextures(1, &fieldTexture_);
    gl::BindTexture(GL_TEXTURE_2D, fieldTexture_);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);

    gl::GenVertexArrays(1, &lineVao_);
    gl::BindVertexArray(lineVao_);
    gl::GenBuffers(1, &lineBuffer_);
    gl::BindBuffer(GL_ARRAY_BUFFER, lineBuffer_);
    gl::EnableVertexAttribArray(0);
    gl::VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
    gl::EnableVertexAttribArray(1);
    gl::VertexAttribPointer(1, 1, GL_FLOAT, GL_FALSE, 3 * sizeof(float), reinterpret_cast<void*>(2 * sizeof(float)));

    gl::GenVertexArrays(1, &overlayVao_);
    gl::BindVertexArray(overlayVao_);
    gl::GenBuffers(1, &overlayBuffer_);
    gl::BindBuffer(GL_ARRAY_BUFFER, overlayBuffer_);
    const GLsizei overlayStride = kOverlayFloats * sizeof(float);
    gl::EnableVertexAttribArray(0);
    gl::VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, overlayStride, nullptr);
    gl::EnableVertexAttribArray(1);
    gl::VertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, overlayStride, reinterpret_cast<void*>(2 * sizeof(float)));
    gl::EnableVertexAttribArray(2);
    gl::VertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, overlayStride, reinterpret_cast<void*>(4 * sizeof(float)));
    gl::EnableVertexAttribArray(3);
    gl::VertexAttribPointer(3, 1, GL_FLOAT, GL_FALSE, overlayStride, reinterpret_cast<void*>(8 * sizeof(float)));
    gl::BindVertexArray(0);

    // The font atlas: glyphs side by side, one byte per pixel.
    constexpr int glyphs = kLastGlyph - kFirstGlyph + 1, atlasWidth = glyphs * kGlyphColumns;
    std::vector<std::uint8_t> atlas(static_cast<size_t>(atlasWidth) * kGlyphRows, 0);
    for (int g = 0; g < glyphs; ++g)
        for (int c = 0; c < kGlyphColumns; ++c)
            for (int r = 0; r < kGlyphRows; ++r)
                if (glyphPixel(static_cast<char>(g + kFirstGlyph), c, r))
                    atlas[static_cast<size_t>(r) * atlasWidth + static_cast<size_t>(g * kGlyphColumns + c)] = 255;
    gl::GenTextures(1, &fontTexture_);
    gl::BindTexture(GL_TEXTURE_2D, fontTexture_);
    gl::PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl::TexImage2D(GL_TEXTURE_2D, 0, GL_R8, atlasWidth, kGlyphRows, 0, GL_RED, GL_UNSIGNED_BYTE, atlas.data());
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

Renderer::~Renderer() {
    if (!gl::DeleteProgram) return;
    for (unsigned p : {grain_.id, field_.id, line_.id, overlay_.id}) gl::DeleteProgram(p);
    unsigned buffers[] = {diskBuffer_, diskIndexBuffer_, fieldQuadBuffer_, lineBuffer_, overlayBuffer_};
    gl::DeleteBuffers(5, buffers);
    unsigned arrays[] = {diskVao_, fieldVao_, lineVao_, overlayVao_};
    gl::DeleteVertexArrays(4, arrays);
    gl::DeleteTextures(1, &fieldTexture_);
    gl::DeleteTextures(1, &fontTexture_);
    for (auto& [map, texture] : colormaps_) gl::DeleteTextures(1, &texture);
}

std::string Renderer::glDescription() const {
    const auto* version = reinterpret_cast<const char*>(gl::GetString(GL_VERSION));
    const auto* renderer = reinterpret_cast<const char*>(gl::GetString(GL_RENDERER));
    return std::string("OpenGL ") + (version ? version : "?") + " on " + (renderer ? renderer : "?");
}

unsigned Renderer::colormapTexture(ColorMap map) {
    auto it = colormaps_.find(map);
    if (it != colormaps_.end()) return it->second;
    const auto table = colorTable(map);
    unsigned texture = 0;
    gl::GenTextures(1, &texture);
    gl::BindTexture(GL_TEXTURE_2D, texture);
    gl::PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl::TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 256, 1, 0, GL_RGBA, GL_UNSIGNED_BYTE, table.data());
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    colormaps_.emplace(map, texture);
    return texture;
}

void Renderer::imagesOf(double minX, double maxX, int& first, int& last) const {
    // Image k covers [minX + k L, maxX + k L]; keep those that overlap the view.
    const double left = centerX_ - halfWidth_, right = centerX_ + halfWidth_;
    first = static_cast<int>(std::ceil((left - maxX) / length_));
    last = static_cast<int>(std::floor((right - minX) / length_));
}

void Renderer::setView(Program& program) {
    gl::Uniform2f(program.uniform("u_viewCenter"), static_cast<float>(centerX_), static_cast<float>(centerY_));
    gl::Uniform2f(program.uniform("u_viewHalf"), static_cast<float>(halfWidth_), static_cast<float>(halfHeight_));
}

void Renderer::drawDisks(const std::vector<float>& x, const std::vector<float>& y, const std::vector<float>& radius,
                         const std::vector<float>* value, const ColorScale* scale, Rgb color, float alpha, float minRadius,
                         float grow, float rim) {
    const size_t n = x.size();
    if (n == 0) return;
    float minX = x[0], maxX = x[0];
    for (size_t i = 0; i < n; ++i) {
        minX = std::min(minX, x[i]);
        maxX = std::max(maxX, x[i]);
    }
    const double margin = 2.0 + (grow + 1) * pixel_;
    int first, last;
    imagesOf(minX - margin, maxX + margin, first, last);
    // Only the disks that can reach the view, per periodic image, in their order: the software rasterizer
    // runs the vertex shader of every vertex on the drawing thread, and the paper scene's camera shows a
    // quarter of the bed. A disk's point or quad reaches max(radius, minRadius pixels) + grow + 0.6 pixels
    // from its centre (grain.vert.glsl); 1.4 pixels more cover rounding. The disks left out would have
    // drawn no pixel, so the image is the same.
    const double left = centerX_ - halfWidth_, right = centerX_ + halfWidth_;
    const double bottom = centerY_ - halfHeight_, top = centerY_ + halfHeight_;
    const double smallest = minRadius * pixel_, beyond = (grow + 2) * pixel_;
    // Points while the largest disk fits in the largest point (2 (r + 0.6) pixels, grain.vert.glsl), else quads.
    float largestRadius = 0;
    for (size_t i = 0; i < n; ++i) largestRadius = std::max(largestRadius, radius[i]);
    const double largestExtent = std::max(largestRadius / pixel_, static_cast<double>(minRadius)) + grow + 0.6;
    const bool points = 2 * largestExtent <= largestPoint_;
    const int vertices = points ? 1 : 4;  // a disk's
    scratch_.clear();
    imageInstances_.clear();
    for (int k = first; k <= last; ++k) {
        const double shift = k * length_;
        size_t kept = 0;
        for (size_t i = 0; i < n; ++i) {
            const double reach = std::max(static_cast<double>(radius[i]), smallest) + beyond;
            const double cx = x[i] + shift;
            if (cx + reach < left || cx - reach > right || y[i] + reach < bottom || y[i] - reach > top) continue;
            const float v = value ? (*value)[i] : 0.f;
            for (int c = 0; c < vertices; ++c) scratch_.insert(scratch_.end(), {x[i], y[i], radius[i], v});
            ++kept;
        }
        imageInstances_.push_back(kept);
    }
    if (scratch_.empty()) return;
    gl::UseProgram(grain_.id);
    setView(grain_);
    // A point is dropped whole when its centre is outside the viewport (GL clips points by their centre),
    // so for points the viewport reaches the largest disk's extent beyond the image on every side; the
    // scissor keeps the drawing inside.
    const int beyondImage = points ? static_cast<int>(std::ceil(largestExtent)) + 1 : 0;
    const int vx = x_ - beyondImage, vy = y_ - beyondImage, vw = width_ + 2 * beyondImage, vh = height_ + 2 * beyondImage;
    gl::Viewport(vx, vy, vw, vh);
    gl::Uniform2f(grain_.uniform("u_viewHalf"), static_cast<float>(halfWidth_ + beyondImage * pixel_),
                  static_cast<float>(halfHeight_ + beyondImage * pixel_));
    gl::Uniform4f(grain_.uniform("u_viewport"), static_cast<float>(vx), static_cast<float>(vy), static_cast<float>(vw),
                  static_cast<float>(vh));
    gl::Uniform1i(grain_.uniform("u_points"), points ? 1 : 0);
    gl::Uniform1f(grain_.uniform("u_pixel"), static_cast<float>(pixel_));
    gl::Uniform1f(grain_.uniform("u_minRadius"), minRadius);
    gl::Uniform1f(grain_.uniform("u_grow"), grow);
    gl::Uniform1f(grain_.uniform("u_rim"), rim);
    gl::Uniform4f(grain_.uniform("u_color"), color.r, color.g, color.b, alpha);
    const bool mapped = value && scale;
    gl::Uniform1i(grain_.uniform("u_mapped"), mapped ? 1 : 0);
    if (mapped) {
        gl::ActiveTexture(GL_TEXTURE0);
        gl::BindTexture(GL_TEXTURE_2D, colormapTexture(scale->map));
        gl::Uniform1i(grain_.uniform("u_colormap"), 0);
        gl::Uniform2f(grain_.uniform("u_range"), scale->low, scale->high);
        gl::Uniform1i(grain_.uniform("u_log"), scale->log ? 1 : 0);
    }
    gl::BindVertexArray(diskVao_);
    upload(diskBuffer_, diskBufferBytes_, scratch_.size());
    const size_t disks = scratch_.size() / (4 * static_cast<size_t>(vertices));
    if (!points && disks * 6 > diskIndexCount_) {
        // Corner k of disk i is vertex 4 i + k; the triangles (0, 1, 2) and (0, 2, 3).
        std::vector<std::uint32_t> indices;
        const size_t grown = std::max(disks, 2 * diskIndexCount_ / 6);
        indices.reserve(6 * grown);
        for (size_t i = 0; i < grown; ++i) {
            const auto c = static_cast<std::uint32_t>(4 * i);
            indices.insert(indices.end(), {c, c + 1, c + 2, c, c + 2, c + 3});
        }
        gl::BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(std::uint32_t)), indices.data(),
                       GL_STATIC_DRAW);
        diskIndexCount_ = indices.size();
    }
    if (points) gl::Enable(GL_PROGRAM_POINT_SIZE);
    size_t start = 0;  // the image's first disk in the buffer
    for (int k = first; k <= last; ++k) {
        const size_t count = imageInstances_[static_cast<size_t>(k - first)];
        if (count > 0) {
            gl::Uniform1f(grain_.uniform("u_offsetX"), static_cast<float>(k * length_));
            if (points) gl::DrawArrays(GL_POINTS, static_cast<GLint>(start), static_cast<GLsizei>(count));
            else
                gl::DrawElements(GL_TRIANGLES, static_cast<GLsizei>(6 * count), GL_UNSIGNED_INT,
                                 reinterpret_cast<void*>(6 * start * sizeof(std::uint32_t)));
        }
        start += count;
    }
    if (points) gl::Disable(GL_PROGRAM_POINT_SIZE);
    gl::Viewport(x_, y_, width_, height_);
}

void Renderer::upload(unsigned buffer, size_t& capacity, size_t floats) {
    const size_t bytes = floats * sizeof(float);
    gl::BindBuffer(GL_ARRAY_BUFFER, buffer);
    if (bytes > capacity) {
        capacity = std::max(bytes, 2 * capacity);
        gl::BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(capacity), nullptr, GL_DYNAMIC_DRAW);
    }
    gl::BufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(bytes), scratch_.data());
}

void Renderer::drawField(const FieldImage& field) {
    if (field.nx <= 0 || field.ny <= 0) return;
    // Premultiplied colours, so that bilinear filtering next to blank cells stays correct.
    fieldPixels_.assign(static_cast<size_t>(field.nx) * static_cast<size_t>(field.ny) * 4, 0);
    for (size_t k = 0; k < field.value.size(); ++k) {
        const float v = field.value[k];
        if (!std::isfinite(v)) continue;
        float t;
        if (field.scale.log) t = static_cast<float>(scalePosition(field.scale, std::max(v, field.scale.low)));
        else t = static_cast<float>(scalePosition(field.scale, v));
        const Rgb c = colorAt(field.scale.map, t);
        fieldPixels_[4 * k + 0] = static_cast<std::uint8_t>(c.r * 255.f + 0.5f);
        fieldPixels_[4 * k + 1] = static_cast<std::uint8_t>(c.g * 255.f + 0.5f);
        fieldPixels_[4 * k + 2] = static_cast<std::uint8_t>(c.b * 255.f + 0.5f);
        fieldPixels_[4 * k + 3] = 255;
    }
    gl::ActiveTexture(GL_TEXTURE0);
    gl::BindTexture(GL_TEXTURE_2D, fieldTexture_);
    gl::PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl::TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, field.nx, field.ny, 0, GL_RGBA, GL_UNSIGNED_BYTE, fieldPixels_.data());
    gl::UseProgram(field_.id);
    setView(field_);
    gl::Uniform1i(field_.uniform("u_field"), 0);
    gl::Uniform2f(field_.uniform("u_texel"), 1.f / static_cast<float>(field.nx), 1.f / static_cast<float>(field.ny));
    gl::BindVertexArray(fieldVao_);
    const double w = field.nx * field.cellSize, h = field.ny * field.cellSize;
    gl::Uniform2f(field_.uniform("u_size"), static_cast<float>(w), static_cast<float>(h));
    int first, last;
    imagesOf(field.originX, field.originX + w, first, last);
    for (int k = first; k <= last; ++k) {
        gl::Uniform2f(field_.uniform("u_origin"), static_cast<float>(field.originX + k * length_), static_cast<float>(field.originY));
        gl::DrawArrays(GL_TRIANGLES, 0, 6);
    }
}

void Renderer::drawStreamlines(const std::vector<Polyline>& lines) {
    if (lines.empty()) return;
    const double scale = overlayScale(height_);
    const double arrowSpacing = 2 * halfWidth_ / 18;  // one arrow head every ~1/18 of the view
    float minX = 1e30f, maxX = -1e30f;
    // Strips of quads along each line (across = +-1 over the width), and arrow heads (across = 0).
    auto build = [&](double halfWidthPx, double arrowPx) {
        scratch_.clear();
        const double w = (halfWidthPx + 1.0) * pixel_;
        for (const auto& line : lines) {
            double travelled = 0, nextArrow = 0.5 * arrowSpacing;
            for (size_t i = 0; i + 1 < line.x.size(); ++i) {
                const double x0 = line.x[i], y0 = line.y[i], x1 = line.x[i + 1], y1 = line.y[i + 1];
                const double len = std::hypot(x1 - x0, y1 - y0);
                if (len <= 0) continue;
                const double tx = (x1 - x0) / len, ty = (y1 - y0) / len, nx = -ty * w, ny = tx * w;
                const float quad[6][3] = {{float(x0 - nx), float(y0 - ny), -1}, {float(x1 - nx), float(y1 - ny), -1},
                                          {float(x1 + nx), float(y1 + ny), 1},  {float(x0 - nx), float(y0 - ny), -1},
                                          {float(x1 + nx), float(y1 + ny), 1},  {float(x0 + nx), float(y0 + ny), 1}};
                for (const auto& q : quad) scratch_.insert(scratch_.end(), q, q + 3);
                minX = std::min({minX, float(x0), float(x1)});
                maxX = std::max({maxX, float(x0), float(x1)});
                travelled += len;
                if (travelled >= nextArrow) {
                    nextArrow += arrowSpacing;
                    const double a = arrowPx * pixel_;
                    const float tri[3][3] = {{float(x1 + tx * a), float(y1 + ty * a), 0},
                                             {float(x1 - tx * a * 0.8 - ty * a * 0.75), float(y1 - ty * a * 0.8 + tx * a * 0.75), 0},
                                             {float(x1 - tx * a * 0.8 + ty * a * 0.75), float(y1 - ty * a * 0.8 - tx * a * 0.75), 0}};
                    for (const auto& t : tri) scratch_.insert(scratch_.end(), t, t + 3);
                }
            }
        }
    };
    gl::UseProgram(line_.id);
    setView(line_);
    gl::BindVertexArray(lineVao_);
    gl::BindBuffer(GL_ARRAY_BUFFER, lineBuffer_);
    struct Pass {
        double halfWidth, arrow;
        Rgb color;
        float alpha;
    };
    const Pass passes[] = {{2.4 * scale, 7.5 * scale, style.plowOutline, 0.55f}, {1.0 * scale, 5.5 * scale, style.streamline, 0.95f}};
    for (const auto& pass : passes) {
        build(pass.halfWidth, pass.arrow);
        gl::BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(scratch_.size() * sizeof(float)), scratch_.data(), GL_STREAM_DRAW);
        gl::Uniform4f(line_.uniform("u_color"), pass.color.r, pass.color.g, pass.color.b, pass.alpha);
        gl::Uniform1f(line_.uniform("u_halfWidth"), static_cast<float>(pass.halfWidth));
        int first, last;
        imagesOf(minX - 1, maxX + 1, first, last);
        for (int k = first; k <= last; ++k) {
            gl::Uniform1f(line_.uniform("u_offsetX"), static_cast<float>(k * length_));
            gl::DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(scratch_.size() / 3));
        }
    }
}

void Renderer::drawOverlay(const RenderSnapshot& snap) {
    Overlay o;
    const auto s = static_cast<float>(std::max(1.0, std::round(2 * overlayScale(height_))));  // font pixel size
    const float pad = 3 * s, W = static_cast<float>(width_), H = static_cast<float>(height_);
    float text[4], panel[4], white[4];
    rgba(text, style.text, 1);
    rgba(panel, {0, 0, 0}, 0.55f);
    rgba(white, {1, 1, 1}, 1);
    const float lineHeight = (kGlyphRows + 3) * s;

    // Time stamp, top left.
    char stamp[160];
    std::snprintf(stamp, sizeof stamp, "t = %.2f sqrt(d/g)   step %lld%s%s", snap.time, static_cast<long long>(snap.step),
                  snap.caption.empty() ? "" : "   ", snap.caption.c_str());
    const float stampWidth = textWidth(stamp, s) + 2 * pad;
    o.rect(0, 0, stampWidth, kGlyphRows * s + 2 * pad, panel);
    o.text(stamp, pad, pad, s, text);

    // Scale bar in grain diameters, bottom left: the largest 1-2-5 length under a sixth of the view.
    const double viewWidth = 2 * halfWidth_;
    double barLength = 1;
    for (double decade = 1; decade <= 1e4; decade *= 10)
        for (double m : {1.0, 2.0, 5.0})
            if (m * decade <= viewWidth / 6) barLength = m * decade;
    const auto barPx = static_cast<float>(barLength / pixel_);
    char barLabel[32];
    std::snprintf(barLabel, sizeof barLabel, "%g d", barLength);
    const float barTop = H - pad - 2 * s - lineHeight;
    o.rect(0, barTop - pad, std::max(barPx, textWidth(barLabel, s)) + 2 * pad + 2 * s, H, panel);
    o.text(barLabel, pad, barTop, s, text);
    o.rect(pad, H - pad - 2 * s, pad + barPx, H - pad, white);

    // Colour bar, top right: the field's, else the grains'.
    const ColorScale* scale = snap.field ? &snap.field->scale : (snap.grainsUniform ? nullptr : &snap.grainScale);
    unsigned colormap = 0;
    if (scale) {
        colormap = colormapTexture(scale->map);
        const float barWidth = std::min(150 * s, 0.4f * W), barHeight = 6 * s;
        const std::string label = scale->label + (scale->log ? " (log)" : "");
        const float boxWidth = std::max(barWidth, textWidth(label, s)) + 2 * pad + 6 * s;
        const float x0 = W - boxWidth, x1 = W;
        // Below the time stamp if the two would overlap (narrow images).
        const float top = x0 < stampWidth + pad ? kGlyphRows * s + 3 * pad : 0;
        const float labelY = top + pad, barY = labelY + lineHeight, tickY = barY + barHeight, tickLabelY = tickY + 3 * s;
        o.rect(x0, top, x1, tickLabelY + kGlyphRows * s + pad, panel);
        o.text(label, x1 - pad - textWidth(label, s), labelY, s, text);
        const float bx0 = x1 - pad - 3 * s - barWidth, bx1 = bx0 + barWidth;
        float full[4] = {1, 1, 1, 1};
        o.rect(bx0, barY, bx1, barY + barHeight, full, 2, 0, 0, 1, 1);
        for (double t : ticks(*scale)) {
            const auto x = static_cast<float>(bx0 + scalePosition(*scale, t) * barWidth);
            o.rect(x - 0.5f * s, tickY, x + 0.5f * s, tickY + 2 * s, white);
            const std::string l = tickLabel(t);
            const float lw = textWidth(l, s);
            o.text(l, std::clamp(x - 0.5f * lw, x0 + pad, x1 - pad - lw), tickLabelY, s, text);
        }
    }

    gl::UseProgram(overlay_.id);
    gl::Uniform2f(overlay_.uniform("u_screen"), W, H);
    gl::ActiveTexture(GL_TEXTURE0);
    gl::BindTexture(GL_TEXTURE_2D, fontTexture_);
    gl::Uniform1i(overlay_.uniform("u_font"), 0);
    gl::ActiveTexture(GL_TEXTURE1);
    gl::BindTexture(GL_TEXTURE_2D, colormap ? colormap : colormapTexture(ColorMap::viridis));
    gl::Uniform1i(overlay_.uniform("u_colormap"), 1);
    gl::ActiveTexture(GL_TEXTURE0);
    gl::BindVertexArray(overlayVao_);
    gl::BindBuffer(GL_ARRAY_BUFFER, overlayBuffer_);
    gl::BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(o.v.size() * sizeof(float)), o.v.data(), GL_STREAM_DRAW);
    gl::DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(o.v.size() / kOverlayFloats));
}

void Renderer::draw(const RenderSnapshot& snap, int x, int y, int width, int height) {
    x_ = x;
    y_ = y;
    width_ = width;
    height_ = height;
    length_ = snap.domainLength > 0 ? snap.domainLength : 1e30;
    centerX_ = snap.camera.centerX;
    centerY_ = snap.camera.centerY;
    halfWidth_ = 0.5 * snap.camera.width;
    halfHeight_ = halfWidth_ * height / width;
    pixel_ = snap.camera.width / width;

    gl::Viewport(x, y, width, height);
    gl::Enable(GL_SCISSOR_TEST);  // the clear and every layer stay inside the rectangle
    gl::Scissor(x, y, width, height);
    gl::ClearColor(style.background.r, style.background.g, style.background.b, 1);
    gl::Clear(GL_COLOR_BUFFER_BIT);
    gl::Disable(GL_DEPTH_TEST);
    gl::Enable(GL_BLEND);
    gl::BlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);

    if (snap.flatWall) {
        // The flat wall (y <= 0) as a solid band in the floor colour with a light surface line: a scissored
        // clear, the cheapest fill there is on a software rasterizer. Rows count from the bottom.
        const double surfaceRow = (0.0 - (centerY_ - halfHeight_)) / pixel_;
        const int rows = std::clamp(static_cast<int>(std::lround(surfaceRow)), 0, height);
        if (rows > 0) {
            gl::Scissor(x, y, width, rows);
            gl::ClearColor(style.floor.r, style.floor.g, style.floor.b, 1);
            gl::Clear(GL_COLOR_BUFFER_BIT);
            const int line = std::max(1, static_cast<int>(std::lround(overlayScale(height))));
            gl::Scissor(x, y + std::max(0, rows - line), width, std::min(line, rows));
            gl::ClearColor(style.wallSurface.r, style.wallSurface.g, style.wallSurface.b, 1);
            gl::Clear(GL_COLOR_BUFFER_BIT);
            gl::Scissor(x, y, width, height);
        }
    }
    const float rim = static_cast<float>(std::max(1.0, overlayScale(height)));
    if (snap.field) {
        // Only the grains the heatmap does not cover (in blank cells or off the grid): the software
        // rasterizer then shades a few hundred disks instead of all of them under an opaque field.
        const FieldImage& f = *snap.field;
        visibleX_.clear();
        visibleY_.clear();
        visibleRadius_.clear();
        for (size_t k = 0; k < snap.grainX.size(); ++k) {
            double gx = (snap.grainX[k] - f.originX) / f.cellSize;
            gx -= std::floor(gx * f.cellSize / length_) * length_ / f.cellSize;  // the grid's own period image
            const double gy = (snap.grainY[k] - f.originY) / f.cellSize;
            const int i = static_cast<int>(std::floor(gx)), j = static_cast<int>(std::floor(gy));
            const bool covered = i >= 0 && j >= 0 && i < f.nx && j < f.ny && std::isfinite(f.value[static_cast<size_t>(j) * f.nx + i]);
            if (covered) continue;
            visibleX_.push_back(snap.grainX[k]);
            visibleY_.push_back(snap.grainY[k]);
            visibleRadius_.push_back(snap.grainRadius[k]);
        }
        drawDisks(visibleX_, visibleY_, visibleRadius_, nullptr, nullptr, style.grainUnderField, 1, 0.5f, 0, rim);
    }
    else if (snap.grainsUniform) drawDisks(snap.grainX, snap.grainY, snap.grainRadius, nullptr, nullptr, style.sand, 1, 0.5f, 0, rim);
    else drawDisks(snap.grainX, snap.grainY, snap.grainRadius, &snap.grainValue, &snap.grainScale, {1, 1, 1}, 1, 0.5f, 0, rim);
    drawDisks(snap.floorX, snap.floorY, snap.floorRadius, nullptr, nullptr, style.floor, 1, 0.5f, 0, 0);
    if (snap.field) drawField(*snap.field);
    drawStreamlines(snap.streamlines);
    if (snap.hasPlow) {
        // The blade as what it is, its fused disks: a dark outline first, then the disks in white.
        const auto grow = static_cast<float>(1.5 * overlayScale(height));
        drawDisks(snap.plowX, snap.plowY, snap.plowRadius, nullptr, nullptr, style.plowOutline, 1, 1.2f, grow, 0);
        drawDisks(snap.plowX, snap.plowY, snap.plowRadius, nullptr, nullptr, style.plow, 1, 1.2f, 0, 0);
    }
    drawOverlay(snap);
    gl::Disable(GL_SCISSOR_TEST);
    gl::BindVertexArray(0);
    gl::UseProgram(0);
}

void Renderer::readPixelsBottomUp(int width, int height, std::vector<std::uint8_t>& out) const {
    out.resize(static_cast<size_t>(width) * 4 * static_cast<size_t>(height));
    gl::PixelStorei(GL_PACK_ALIGNMENT, 1);
    gl::ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, out.data());
}

}  // namespace furrow::render
