// furrow — what the renderer draws: a plain, GL-free copy of the state (RenderSnapshot), and the code
// that builds one from a World and (optionally) the coarse-grained fields.
//
//   furrow::render::SnapshotSettings settings;     // what to colour by, which field, camera
//   auto camera = furrow::render::defaultCamera(world, 16.0 / 9.0);
//   auto snap = furrow::render::makeSnapshot(world, settings, camera, &fields);   // no GL here
//   renderer.draw(snap, 1280, 720);                // app/render/renderer.h
//
// The snapshot owns copies of everything (floats, lab frame), so the physics can step on while it is
// drawn. Coordinates are the engine's (unit: d), x increasing in the plow's direction of motion, y up.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "colormap.h"
#include "furrow/coarse_grain.h"
#include "furrow/field_table.h"
#include "furrow/world.h"

namespace furrow::render {

/// What the grains are coloured by.
enum class GrainColoring {
    uniform,       ///< one sand colour
    speedLab,      ///< |v| in the lab frame (unit: sqrt(g d))
    speedPlow,     ///< |v - v_plow| in the plow frame (unit: sqrt(g d))
    spin,          ///< angular velocity, counter-clockwise positive (unit: sqrt(g / d))
    contactForce,  ///< sum of |F| over the grain's contacts (unit: m̄ g)
    contactCount,  ///< number of contacts
    size,          ///< diameter (unit: d)
    awake,         ///< adaptive activity: 1 awake (integrated), 0 asleep
};

/// Names used on the command line ("speed", "speed-plow", ...); false if unknown.
bool parseGrainColoring(const std::string& name, GrainColoring& coloring);
/// The accepted names, comma separated (for help texts and errors).
std::string grainColoringNames();
/// A heatmap by its --field name (the field table's option, furrow/field_table.h): "none" gives nullptr.
/// False if no field has that name.
bool parseField(const std::string& name, const FieldInfo*& field);

/// The visible part of the plane.
struct Camera {
    double centerX = 0, centerY = 0;  ///< world point at the centre of the image (unit: d)
    double width = 60;                ///< visible width; the height follows the image's aspect ratio (unit: d)
};

/// How values map to colours (for the grains or the field) and the colour bar's caption.
struct ColorScale {
    ColorMap map = ColorMap::viridis;
    float low = 0, high = 1;   ///< values at the ends of the map (low > 0 with log)
    bool log = false;          ///< logarithmic mapping
    std::string label;         ///< caption with units, e.g. "pressure P [m g / d]"
};

/// A coarse-grained field on its grid, placed in the lab frame. value is NaN where there is no material.
struct FieldImage {
    int nx = 0, ny = 0;
    double originX = 0, originY = 0;  ///< lower-left corner in the lab frame (x may lie outside [0, L)) (unit: d)
    double cellSize = 1;              ///< (unit: d)
    std::vector<float> value;         ///< nx * ny values, index j * nx + i
    ColorScale scale;
};

/// A polyline in the lab frame (unit: d), drawn with an arrow head every few d.
struct Polyline {
    std::vector<float> x, y;
};

/// Everything the renderer needs for one frame.
struct RenderSnapshot {
    double domainLength = 60;  ///< periodic length L (unit: d); images are drawn where the view needs them
    double time = 0;           ///< (unit: sqrt(d / g))
    std::int64_t step = 0;
    std::string caption;       ///< scene name, shown after the time stamp

    // Dynamic grains (SoA; x may lie slightly outside [0, L) between list rebuilds).
    std::vector<float> grainX, grainY, grainRadius, grainValue;
    bool grainsUniform = true;  ///< draw grains in one colour (grainValue unused)
    ColorScale grainScale;

    std::vector<float> floorX, floorY, floorRadius;  ///< frozen floor grains
    bool flatWall = false;                            ///< a flat wall at y = 0

    bool hasPlow = false;
    std::vector<float> plowX, plowY, plowRadius;  ///< the blade's disks, x not wrapped
    double plowTipX = 0, plowTipY = 0;           ///< (unit: d)

    std::optional<FieldImage> field;     ///< heatmap under the plow and the streamlines
    std::vector<Polyline> streamlines;   ///< plow-frame streamlines, drawn in the lab frame

    Camera camera;
};

/// Options for makeSnapshot.
struct SnapshotSettings {
    GrainColoring coloring = GrainColoring::uniform;
    std::optional<ColorMap> grainMap;          ///< default: viridis (coolwarm for spin)
    std::optional<double> grainLow, grainHigh; ///< default: from the values (robust range)
    const FieldInfo* field = nullptr;          ///< the heatmap, a row of fieldTable(); nullptr: none
    std::optional<ColorMap> fieldMap;          ///< default: the field's (FieldInfo::colorMap)
    std::optional<bool> fieldLog;              ///< default: the field's (FieldInfo::logScale: heavy-tailed ones)
    std::optional<double> fieldLow, fieldHigh;
    bool streamlines = false;
    int streamlineSeeds = 16;                  ///< seeds on a vertical line ahead of the plow, from a blade height below the tip to the surface
    double emptyPackingFraction = 0.25;        ///< field cells below this phi are left blank
    std::string caption;
};

/// A camera showing the bed from the floor to above the blade, the plow left of centre and the mound
/// ahead of it. aspect = width / height of the image. Follows the plow: call it every frame.
Camera defaultCamera(const World& world, double aspect);

/// A plow-frame coarse-graining grid covering what the camera sees (clipped to one period L), for the
/// heatmap and the streamlines. cellSize and width as in CoarseGrainSettings.
CoarseGrainSettings fieldGridFor(const World& world, const Camera& camera, double aspect, double cellSize, double width);

/// Builds a snapshot. fields (plow frame, from a CoarseGrainer) are needed for a field or streamlines.
RenderSnapshot makeSnapshot(const World& world, const SnapshotSettings& settings, const Camera& camera,
                            const CoarseGrainFields* fields = nullptr);

/// Streamlines of a plow-frame velocity field (RK2 on the bilinear interpolant), in the frame's
/// coordinates; seeds at x = seedX for y in (yLow, yHigh), integrated downstream until the flow stops,
/// the material ends or the line leaves the grid.
std::vector<Polyline> traceStreamlines(const CoarseGrainFields& fields, double seedX, double yLow, double yHigh, int seeds,
                                       double emptyPackingFraction);

}  // namespace furrow::render
