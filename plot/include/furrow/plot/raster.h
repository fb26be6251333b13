// furrow plot — the CPU back end: a figure's layout rasterized into an RGBA image (anti-aliased lines
// by distance to the segment, 4x4-supersampled markers, the 5x7 bitmap font of app/render/font.h
// scaled by a whole number) and written as PNG (stb_image_write). Headless: no GL, no window.
//
//   furrow::plot::writePng("fig.png", furrow::plot::render(figure, 1280, 860));  // see plot.h
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "furrow/plot/plot.h"

namespace furrow::plot {

/// An RGBA8 image, rows top to bottom.
struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;  ///< width * height * 4 bytes
    Color pixel(int x, int y) const;
};

/// The text metrics of the bitmap font at a scale (pixels per font pixel).
TextMetrics bitmapTextMetrics(int scale);

/// The figure rendered at width x height pixels. textScale 0 picks 1 below 900 pixels wide, else 2.
/// layout, if given, receives the layout drawn (its frame and data-to-pixel map, for tests).
Image render(const Figure& figure, int width, int height, const Theme& theme = paperTheme(), int textScale = 0,
             Layout* layout = nullptr);

/// Draws the primitives into an image (blended over what it holds).
void rasterize(const std::vector<Primitive>& primitives, Image& image, int textScale);

/// Writes the image as PNG (written to PATH.partial and renamed). Throws PlotError naming the path.
void writePng(const std::string& path, const Image& image);

/// furrow's one PNG encoder (plots, rendered frames, the app's window): channels 3 (RGB) or 4 (RGBA), rows
/// top first, width * channels bytes each; written to PATH.partial and renamed. stb's writer with the "up"
/// row filter and ISA-L's deflate at its level 1: a quarter of the CPU of zlib's level 1 for the same size
/// (bench/RESULTS.md, "Simulation slowdown when recording"). Throws PlotError naming the path.
void writePng(const std::string& path, int width, int height, int channels, const std::uint8_t* pixels);

}  // namespace furrow::plot
