// furrow — the coarse-grained field table (furrow/field_table.h).
#include "furrow/field_table.h"

namespace furrow {

namespace {

/// The rows. Units as in CoarseGrainFields (MODEL.md, "Units"), spelt in ASCII for the renderer's font.
constexpr FieldInfo kFields[] = {
    {"phi", "packing", "packing fraction", "", "viridis", false, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.packingFraction[c]; }},
    {"density", "", "density", "m / d^2", "viridis", false, false, false,
     [](const CoarseGrainFields& f, std::size_t c) { return f.density[c]; }},
    {"vx", "", "velocity x", "sqrt(g d)", "coolwarm", false, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.velocityX[c]; }},
    {"vy", "", "velocity y", "sqrt(g d)", "coolwarm", false, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.velocityY[c]; }},
    {"shear_rate", "shear", "shear rate", "sqrt(g/d)", "magma", true, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.shearRate[c]; }},
    {"pressure", "pressure", "pressure", "m g / d", "plasma", false, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.pressure[c]; }},
    {"sigma_xx", "", "stress sigma_xx", "m g / d", "plasma", false, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.stressXX[c]; }},
    // The symmetric part: sigma_xy and sigma_yx differ by the contacts' couples.
    {"sigma_xy", "", "shear stress (sigma_xy + sigma_yx) / 2", "m g / d", "coolwarm", false, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return 0.5 * (f.stressXY[c] + f.stressYX[c]); }},
    {"sigma_yy", "", "stress sigma_yy", "m g / d", "plasma", false, false, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.stressYY[c]; }},
    {"collisional_power", "", "collisional power P_c", "m g sqrt(g d) / d^2", "inferno", true, true, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.collisionalPower[c]; }},
    {"frictional_power", "", "frictional power P_f", "m g sqrt(g d) / d^2", "inferno", true, true, true,
     [](const CoarseGrainFields& f, std::size_t c) { return f.frictionalPower[c]; }},
    {"", "dissipation", "dissipated power", "m g sqrt(g d) / d^2", "inferno", true, true, false,
     [](const CoarseGrainFields& f, std::size_t c) { return f.collisionalPower[c] + f.frictionalPower[c]; }},
};

}  // namespace

std::string FieldInfo::caption() const {
    std::string text = label;
    if (unit[0] != '\0') text += std::string(" [") + unit + "]";
    return text;
}

std::span<const FieldInfo> fieldTable() { return kFields; }

const FieldInfo* findFieldOption(std::string_view option) {
    if (option.empty()) return nullptr;
    for (const FieldInfo& f : kFields)
        if (option == f.option) return &f;
    return nullptr;
}

std::string fieldOptionNames() {
    std::string names = "none";
    for (const FieldInfo& f : kFields)
        if (f.heatmap()) names += std::string(", ") + f.option;
    return names;
}

}  // namespace furrow
