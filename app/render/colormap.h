// furrow — colour maps for grains and fields, computed (no vendored tables).
//
// viridis, magma, inferno, plasma (van der Walt & Smith, matplotlib 2015) are perceptually uniform;
// here each channel is the degree-6 least-squares polynomial fit of the published 256-entry tables
// (coefficients after M. Zucconi / mattz, "Colormap polynomials"), within 0.02 of the tables (the largest deviations at the ends).
// coolwarm (Moreland 2009) is diverging, for signed quantities (spin); linear between its published
// control colours, so only approximately uniform.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace furrow::render {

enum class ColorMap { viridis, magma, inferno, plasma, coolwarm };

struct Rgb {
    float r = 0, g = 0, b = 0;  ///< each in [0, 1]
};

namespace detail {
struct Polynomial {
    std::array<Rgb, 7> c;  ///< c[k] multiplies t^k
};
inline constexpr Polynomial kViridis{{{{0.2777273272234177f, 0.005407344544966578f, 0.3340998053353061f},
                                       {0.1050930431085774f, 1.404613529898575f, 1.384590162594685f},
                                       {-0.3308618287255563f, 0.214847559468213f, 0.09509516302823659f},
                                       {-4.634230498983486f, -5.799100973351585f, -19.33244095627987f},
                                       {6.228269936347081f, 14.17993336680509f, 56.69055260068105f},
                                       {4.776384997670288f, -13.74514537774601f, -65.35303263337234f},
                                       {-5.435455855934631f, 4.645852612178535f, 26.3124352495832f}}}};
inline constexpr Polynomial kMagma{{{{-0.002136485053939582f, -0.000749655052795221f, -0.005386127855323933f},
                                     {0.2516605407371642f, 0.6775232436837668f, 2.494026599312351f},
                                     {8.353717279216625f, -3.577719514958484f, 0.3144679030132573f},
                                     {-27.66873308576866f, 14.26473078096533f, -13.64921318813922f},
                                     {52.17613981234068f, -27.94360607168351f, 12.94416944238394f},
                                     {-50.76852536473588f, 29.04658282127291f, 4.23415299384598f},
                                     {18.65570506591883f, -11.48977351997711f, -5.601961508734096f}}}};
inline constexpr Polynomial kInferno{{{{0.0002189403691192265f, 0.001651004631001012f, -0.01948089843709184f},
                                       {0.1065134194856116f, 0.5639564367884091f, 3.932712388889277f},
                                       {11.60249308247187f, -3.972853965665698f, -15.9423941062914f},
                                       {-41.70399613139459f, 17.43639888205313f, 44.35414519872813f},
                                       {77.162935699427f, -33.40235894210092f, -81.80730925738993f},
                                       {-71.31942824499214f, 32.62606426397723f, 73.20951985803202f},
                                       {25.13112622477341f, -12.24266895238567f, -23.07032500287172f}}}};
inline constexpr Polynomial kPlasma{{{{0.05873234392399702f, 0.02333670892565664f, 0.5433401826748754f},
                                      {2.176514634195958f, 0.2383834171260182f, 0.7539604599784036f},
                                      {-2.689460476458034f, -7.455851135738909f, 3.110799939717086f},
                                      {6.130348345893603f, 42.3461881477227f, -28.51885465332158f},
                                      {-11.10743619062271f, -82.66631109428045f, 60.13984767418263f},
                                      {10.02306557647065f, 71.41361770095349f, -54.07218655560067f},
                                      {-3.658713842777788f, -22.93153465461149f, 18.19190778539828f}}}};
/// Moreland's cool-warm control colours at t = 0, 1/4, 1/2, 3/4, 1 (sRGB / 255).
inline constexpr std::array<Rgb, 5> kCoolWarm{{{59 / 255.f, 76 / 255.f, 192 / 255.f},
                                               {141 / 255.f, 176 / 255.f, 254 / 255.f},
                                               {221 / 255.f, 221 / 255.f, 221 / 255.f},
                                               {244 / 255.f, 154 / 255.f, 123 / 255.f},
                                               {180 / 255.f, 4 / 255.f, 38 / 255.f}}};

inline Rgb evaluate(const Polynomial& p, float t) {
    Rgb out = p.c[6];
    for (int k = 5; k >= 0; --k) {
        out.r = out.r * t + p.c[static_cast<size_t>(k)].r;
        out.g = out.g * t + p.c[static_cast<size_t>(k)].g;
        out.b = out.b * t + p.c[static_cast<size_t>(k)].b;
    }
    return {std::clamp(out.r, 0.f, 1.f), std::clamp(out.g, 0.f, 1.f), std::clamp(out.b, 0.f, 1.f)};
}
}  // namespace detail

/// The colour of t in [0, 1] (clamped) in a map.
inline Rgb colorAt(ColorMap map, float t) {
    t = std::clamp(t, 0.f, 1.f);
    switch (map) {
        case ColorMap::viridis: return detail::evaluate(detail::kViridis, t);
        case ColorMap::magma: return detail::evaluate(detail::kMagma, t);
        case ColorMap::inferno: return detail::evaluate(detail::kInferno, t);
        case ColorMap::plasma: return detail::evaluate(detail::kPlasma, t);
        case ColorMap::coolwarm: {
            const float s = t * 4.f;
            const int k = std::min(3, static_cast<int>(s));
            const float f = s - static_cast<float>(k);
            const Rgb a = detail::kCoolWarm[static_cast<size_t>(k)], b = detail::kCoolWarm[static_cast<size_t>(k) + 1];
            return {a.r + (b.r - a.r) * f, a.g + (b.g - a.g) * f, a.b + (b.b - a.b) * f};
        }
    }
    return {};
}

/// A 256-entry RGBA8 table of a map (the renderer's 1D lookup texture).
inline std::array<std::uint8_t, 256 * 4> colorTable(ColorMap map) {
    std::array<std::uint8_t, 256 * 4> table{};
    for (int i = 0; i < 256; ++i) {
        const Rgb c = colorAt(map, static_cast<float>(i) / 255.f);
        const auto at = static_cast<size_t>(i) * 4;
        table[at + 0] = static_cast<std::uint8_t>(c.r * 255.f + 0.5f);
        table[at + 1] = static_cast<std::uint8_t>(c.g * 255.f + 0.5f);
        table[at + 2] = static_cast<std::uint8_t>(c.b * 255.f + 0.5f);
        table[at + 3] = 255;
    }
    return table;
}

inline const char* colorMapName(ColorMap map) {
    switch (map) {
        case ColorMap::viridis: return "viridis";
        case ColorMap::magma: return "magma";
        case ColorMap::inferno: return "inferno";
        case ColorMap::plasma: return "plasma";
        case ColorMap::coolwarm: return "coolwarm";
    }
    return "?";
}

/// Parses a map name; false if unknown.
inline bool parseColorMap(std::string_view name, ColorMap& map) {
    for (ColorMap m : {ColorMap::viridis, ColorMap::magma, ColorMap::inferno, ColorMap::plasma, ColorMap::coolwarm})
        if (name == colorMapName(m)) {
            map = m;
            return true;
        }
    return false;
}

}  // namespace furrow::render
