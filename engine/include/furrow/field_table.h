// furrow — the coarse-grained fields by name: one row per field a run writes (fields.csv, fields.vti)
// or the app and `furrow render` can show as a heatmap. The row says what the field is called on the
// command line and in the files, its caption and unit, how it is drawn by default (colour map, log
// scale), whether its samples need the contacts' powers recorded, and how its value in a cell is
// computed from CoarseGrainFields. The writers (io/field_output.cpp), the renderer's heatmap
// (app/render/snapshot.cpp), the app's heatmap list and `--field`'s help all read this table, so a new
// field is one row here.
//
//   for (const furrow::FieldInfo& f : furrow::fieldTable()) if (f.heatmap()) list.push_back(f.option);
//   const furrow::FieldInfo* pressure = furrow::findFieldOption("pressure");
//   double p = pressure->value(fields, fields.index(i, j));
//
// The colour map is given by name (a render::ColorMap name: viridis, magma, inferno, plasma, coolwarm),
// so this table stays free of drawing code.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>

#include "furrow/coarse_grain.h"

namespace furrow {

/// One coarse-grained field.
struct FieldInfo {
    const char* column;    ///< name in fields.csv and fields.vti; "" if not written (a sum of written ones)
    const char* option;    ///< name for --field and the app's heatmap list; "" if not offered as a heatmap
    const char* label;     ///< caption, e.g. "pressure"
    const char* unit;      ///< unit in the app's ASCII spelling, e.g. "m g / d"; "" if dimensionless
    const char* colorMap;  ///< colour map of its heatmap, by name
    bool logScale;         ///< heatmap on a logarithmic scale by default (heavy-tailed values)
    bool needsContacts;    ///< needs World::setContactRecording(true) on the sampled steps (contact powers)
    bool inCsv;            ///< a column of fields.csv (every written field is also an array of fields.vti)
    double (*value)(const CoarseGrainFields& fields, std::size_t cell);  ///< its value in a cell

    bool written() const { return column[0] != '\0'; }
    bool heatmap() const { return option[0] != '\0'; }
    /// "label [unit]" (or the label alone when dimensionless), for colour bars and tooltips.
    std::string caption() const;
};

/// Every field, in file order (fields.vti's arrays; fields.csv's columns are those with inCsv).
std::span<const FieldInfo> fieldTable();
/// The heatmap named `option` (as --field spells it); nullptr if there is none by that name.
const FieldInfo* findFieldOption(std::string_view option);
/// "none" and the heatmaps' option names, comma separated (for help texts and errors).
std::string fieldOptionNames();

}  // namespace furrow
