// furrow plot — the CPU rasterizer and PNG writer (see raster.h).
#include "furrow/plot/raster.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "font.h"  // app/render/font.h: the 5x7 bitmap font of the renderer's overlay

#include <isa-l/crc.h>
#include <isa-l/igzip_lib.h>

namespace {

/// stb_image_write's deflate replaced by ISA-L's (igzip) at its level 1, zlib-wrapped, the rows filtered
/// "up" (each byte minus the one above: flat areas and vertical edges become runs of zeros). On a
/// recorded frame (1280x720, 20 000 anti-aliased grains) deflate takes 4.4 ms of CPU instead of 17-23 ms
/// with zlib's level 1 run-length deflate, for the same size (847 against 846 kB); the whole PNG 7 ms
/// instead of 26 (bench/RESULTS.md, "Simulation slowdown when recording"). Any inflater reads it (it is
/// plain deflate). malloc'd, as stb frees it with STBIW_FREE.
unsigned char* isalCompress(unsigned char* data, int length, int* outLength, int /*quality*/) {
    // Level 1's hash tables, kept per thread (the PNG thread encodes frame after frame).
    thread_local std::vector<std::uint8_t> levelBuffer(ISAL_DEF_LVL1_DEFAULT);
    isal_zstream stream;
    isal_deflate_init(&stream);
    stream.level = 1;
    stream.level_buf = levelBuffer.data();
    stream.level_buf_size = static_cast<std::uint32_t>(levelBuffer.size());
    stream.gzip_flag = IGZIP_ZLIB;
    stream.end_of_stream = 1;
    stream.flush = NO_FLUSH;
    stream.next_in = data;
    stream.avail_in = static_cast<std::uint32_t>(length);
    // Stored blocks bound the output: 5 bytes per 64 kB block, the zlib header and trailer.
    std::size_t capacity = static_cast<std::size_t>(length) + static_cast<std::size_t>(length) / 1024 + 1024;
    auto* out = static_cast<unsigned char*>(std::malloc(capacity));
    if (!out) return nullptr;
    stream.next_out = out;
    stream.avail_out = static_cast<std::uint32_t>(capacity);
    while (true) {
        if (isal_deflate(&stream) != COMP_OK) break;
        if (stream.internal_state.state == ZSTATE_END) {
            *outLength = static_cast<int>(stream.total_out);
            return out;
        }
        if (stream.avail_out == 0) {  // not expected (see the bound above), but handled: more room
            auto* bigger = static_cast<unsigned char*>(std::realloc(out, 2 * capacity));
            if (!bigger) break;
            out = bigger;
            stream.next_out = out + capacity;
            stream.avail_out = static_cast<std::uint32_t>(capacity);
            capacity *= 2;
        }
    }
    std::free(out);
    return nullptr;
}

}  // namespace

// furrow's one PNG encoder, compiled here with internal linkage.
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBIW_ZLIB_COMPRESS isalCompress
// PNG's chunk checksum is gzip's CRC-32 (reflected, initial and final value inverted): ISA-L's folded
// (PCLMUL) one gives the same value as stb's table, one byte at a time, for 0.02 ms instead of 2.1 on a
// recorded frame's 850 kB (bench/RESULTS.md, "Session 10: recording").
#define STBIW_CRC32(buffer, length) crc32_gzip_refl(0, buffer, static_cast<std::uint64_t>(length))
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#include <stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace furrow::plot {

Color Image::pixel(int x, int y) const {
    if (x < 0 || y < 0 || x >= width || y >= height) return 0;
    const std::uint8_t* p = &rgba[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 4];
    return plot::rgba(p[0], p[1], p[2], p[3]);
}

TextMetrics bitmapTextMetrics(int scale) {
    TextMetrics metrics;
    const float s = static_cast<float>(std::max(1, scale));
    metrics.lineHeight = 10.f * s;  // 7 rows, a descender row, and two rows of leading
    metrics.width = [s](const std::string& text) { return static_cast<float>(text.size()) * 6.f * s; };
    metrics.canRotate = true;
    return metrics;
}

namespace {

struct Clip {
    int x0, y0, x1, y1;  // [x0, x1) x [y0, y1)
};

/// Blends colour over pixel (x, y) with extra coverage in [0, 1].
void blend(Image& image, const Clip& clip, int x, int y, Color color, float coverage) {
    if (x < clip.x0 || y < clip.y0 || x >= clip.x1 || y >= clip.y1 || coverage <= 0) return;
    const float a = std::min(1.f, coverage) * static_cast<float>(color >> 24) / 255.f;
    if (a <= 0) return;
    std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width) + static_cast<std::size_t>(x)) * 4];
    for (int c = 0; c < 3; ++c) {
        const float source = static_cast<float>((color >> (8 * c)) & 255u);
        p[c] = static_cast<std::uint8_t>(std::lround(source * a + static_cast<float>(p[c]) * (1 - a)));
    }
    p[3] = static_cast<std::uint8_t>(std::lround(255.f * a + static_cast<float>(p[3]) * (1 - a)));
}

/// A segment of width thickness, anti-aliased by the distance of each pixel centre to it.
void drawSegment(Image& image, const Clip& clip, Point a, Point b, Color color, float thickness) {
    const float half = std::max(0.5f, thickness / 2);
    const int x0 = static_cast<int>(std::floor(std::min(a.x, b.x) - half - 1)), x1 = static_cast<int>(std::ceil(std::max(a.x, b.x) + half + 1));
    const int y0 = static_cast<int>(std::floor(std::min(a.y, b.y) - half - 1)), y1 = static_cast<int>(std::ceil(std::max(a.y, b.y) + half + 1));
    const float dx = b.x - a.x, dy = b.y - a.y, length2 = dx * dx + dy * dy;
    for (int y = std::max(y0, clip.y0); y <= std::min(y1, clip.y1 - 1); ++y)
        for (int x = std::max(x0, clip.x0); x <= std::min(x1, clip.x1 - 1); ++x) {
            // Pixel (x, y) covers [x, x+1) x [y, y+1): its centre is at + 0.5.
            const float px = static_cast<float>(x) + 0.5f - a.x, py = static_cast<float>(y) + 0.5f - a.y;
            const float t = length2 > 0 ? std::clamp((px * dx + py * dy) / length2, 0.f, 1.f) : 0.f;
            const float distance = std::hypot(px - t * dx, py - t * dy);
            blend(image, clip, x, y, color, half + 0.5f - distance);
        }
}

/// A filled rectangle with fractional coverage at its edges.
void fillRect(Image& image, const Clip& clip, Point a, Point b, Color color) {
    const float xa = std::min(a.x, b.x), xb = std::max(a.x, b.x), ya = std::min(a.y, b.y), yb = std::max(a.y, b.y);
    for (int y = std::max(clip.y0, static_cast<int>(std::floor(ya))); y < std::min(clip.y1, static_cast<int>(std::ceil(yb))); ++y) {
        const float cy = std::min(yb, static_cast<float>(y + 1)) - std::max(ya, static_cast<float>(y));
        for (int x = std::max(clip.x0, static_cast<int>(std::floor(xa))); x < std::min(clip.x1, static_cast<int>(std::ceil(xb))); ++x) {
            const float cx = std::min(xb, static_cast<float>(x + 1)) - std::max(xa, static_cast<float>(x));
            blend(image, clip, x, y, color, cx * cy);
        }
    }
}

/// A filled convex polygon, 4 x 4 samples per pixel.
void fillConvex(Image& image, const Clip& clip, const std::vector<Point>& points, Color color) {
    if (points.size() < 3) return;
    float xa = points[0].x, xb = xa, ya = points[0].y, yb = ya;
    for (const auto& p : points) xa = std::min(xa, p.x), xb = std::max(xb, p.x), ya = std::min(ya, p.y), yb = std::max(yb, p.y);
    // Orientation, so that "inside" is the same side of every edge.
    float area = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const Point& p = points[i];
        const Point& q = points[(i + 1) % points.size()];
        area += p.x * q.y - q.x * p.y;
    }
    const float sign = area >= 0 ? 1.f : -1.f;
    auto inside = [&](float x, float y) {
        for (std::size_t i = 0; i < points.size(); ++i) {
            const Point& p = points[i];
            const Point& q = points[(i + 1) % points.size()];
            if (sign * ((q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x)) < 0) return false;
        }
        return true;
    };
    for (int y = std::max(clip.y0, static_cast<int>(std::floor(ya))); y < std::min(clip.y1, static_cast<int>(std::ceil(yb)) + 1); ++y)
        for (int x = std::max(clip.x0, static_cast<int>(std::floor(xa))); x < std::min(clip.x1, static_cast<int>(std::ceil(xb)) + 1); ++x) {
            int hits = 0;
            for (int sy = 0; sy < 4; ++sy)
                for (int sx = 0; sx < 4; ++sx)
                    hits += inside(static_cast<float>(x) + (static_cast<float>(sx) + 0.5f) / 4, static_cast<float>(y) + (static_cast<float>(sy) + 0.5f) / 4);
            blend(image, clip, x, y, color, static_cast<float>(hits) / 16.f);
        }
}

/// Text in the bitmap font at a whole-number scale; rotated reads bottom to top from (x, y) upwards.
void drawText(Image& image, const Clip& clip, Point at, const std::string& text, Color color, int scale, bool rotated) {
    const int x0 = static_cast<int>(std::lround(at.x)), y0 = static_cast<int>(std::lround(at.y));
    for (std::size_t k = 0; k < text.size(); ++k)
        for (int column = 0; column < render::kGlyphColumns; ++column)
            for (int row = 0; row < render::kGlyphRows; ++row) {
                if (!render::glyphPixel(text[k], column, row)) continue;
                const int u = static_cast<int>(k) * 6 * scale + column * scale, v = row * scale;  // along and down the text
                for (int i = 0; i < scale; ++i)
                    for (int j = 0; j < scale; ++j) {
                        // Unrotated: (x0 + u, y0 + v). Rotated 90 degrees counter-clockwise about (x0, y0):
                        // along the text goes up, down the text goes right.
                        const int x = rotated ? x0 + v + j : x0 + u + i, y = rotated ? y0 - u - i : y0 + v + j;
                        blend(image, clip, x, y, color, 1.f);
                    }
            }
}

}  // namespace

void rasterize(const std::vector<Primitive>& primitives, Image& image, int textScale) {
    using Kind = Primitive::Kind;
    const Clip whole{0, 0, image.width, image.height};
    Clip clip = whole;
    for (const auto& p : primitives) {
        switch (p.kind) {
            case Kind::line:
                if (p.points.size() >= 2) drawSegment(image, clip, p.points[0], p.points[1], p.color, p.thickness);
                break;
            case Kind::polyline:
                for (std::size_t i = 1; i < p.points.size(); ++i) drawSegment(image, clip, p.points[i - 1], p.points[i], p.color, p.thickness);
                break;
            case Kind::rect:
                if (p.points.size() >= 2) {
                    // Outline on pixel centres, so a one-pixel frame is crisp.
                    const float xa = std::floor(p.points[0].x) + 0.5f, ya = std::floor(p.points[0].y) + 0.5f;
                    const float xb = std::floor(p.points[1].x) + 0.5f, yb = std::floor(p.points[1].y) + 0.5f;
                    for (auto [a, b] : {std::pair<Point, Point>{{xa, ya}, {xb, ya}}, {{xb, ya}, {xb, yb}}, {{xb, yb}, {xa, yb}}, {{xa, yb}, {xa, ya}}})
                        drawSegment(image, clip, a, b, p.color, 0.f);
                }
                break;
            case Kind::fillRect:
                if (p.points.size() >= 2) fillRect(image, clip, p.points[0], p.points[1], p.color);
                break;
            case Kind::fillConvex: fillConvex(image, clip, p.points, p.color); break;
            case Kind::text:
                if (!p.points.empty()) drawText(image, clip, p.points[0], p.text, p.color, std::max(1, textScale), p.rotated);
                break;
            case Kind::clip:
                if (p.points.size() >= 2)
                    clip = {std::max(0, static_cast<int>(std::floor(p.points[0].x))), std::max(0, static_cast<int>(std::floor(p.points[0].y))),
                            std::min(image.width, static_cast<int>(std::ceil(p.points[1].x))),
                            std::min(image.height, static_cast<int>(std::ceil(p.points[1].y)))};
                break;
            case Kind::unclip: clip = whole; break;
        }
    }
}

Image render(const Figure& figure, int width, int height, const Theme& theme, int textScale, Layout* layoutOut) {
    Image image;
    image.width = std::max(1, width), image.height = std::max(1, height);
    image.rgba.assign(static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 4, 0);
    const int scale = textScale > 0 ? textScale : (width < 900 ? 1 : 2);
    const Layout layout = layoutFigure(figure, {{0, 0}, {static_cast<float>(image.width), static_cast<float>(image.height)}},
                                       bitmapTextMetrics(scale), theme);
    rasterize(layout.primitives, image, scale);
    if (layoutOut) *layoutOut = layout;
    return image;
}

void writePng(const std::string& path, const Image& image) {
    if (image.width <= 0 || image.height <= 0 || image.rgba.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 4)
        throw PlotError(path + ": cannot write an empty or malformed image");
    writePng(path, image.width, image.height, 4, image.rgba.data());
}

void writePng(const std::string& path, int width, int height, int channels, const std::uint8_t* pixels) {
    if (width <= 0 || height <= 0 || (channels != 3 && channels != 4) || !pixels)
        throw PlotError(path + ": cannot write an empty or malformed image");
    stbi_write_force_png_filter = 2;  // the "up" filter on every row: see isalCompress
    const std::string partial = path + ".partial";
    errno = 0;
    if (!stbi_write_png(partial.c_str(), width, height, channels, pixels, width * channels)) {
        const int error = errno;
        std::error_code ignored;
        std::filesystem::remove(partial, ignored);
        throw PlotError(path + ": cannot write PNG" + (error ? std::string(": ") + std::strerror(error) : std::string()));
    }
    std::error_code ec;
    std::filesystem::rename(partial, path, ec);
    if (ec) throw PlotError(path + ": cannot rename " + partial + ": " + ec.message());
}

}  // namespace furrow::plot
