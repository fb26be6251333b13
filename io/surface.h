// furrow — the bed surface once per lap (surface.csv: lap, time, x, h, road) and its ripples in
// summary.json (issue 12: the washboard). Written by the run driver (io/run.cpp) for a plow that moves
// (plow.speed != 0); read back on resume, the space-time picture (`furrow render --surface`) and the app.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "furrow/analysis/ripples.h"
#include "furrow/state.h"
#include "furrow/params.h"

namespace furrow {

/// One lap's profile: column tops of the grains in the lab frame.
struct LapProfile {
    int lap = 0;               ///< 0: when the plow was placed; k: the tip has travelled k L
    double time = 0;           ///< (unit: sqrt(d / g))
    std::vector<double> height;  ///< h per column: the highest grain top (unit: d)
    std::vector<std::uint8_t> road;  ///< 1: the column is road, 0: under the blade or its mound (left out of the ripples)
};

/// The laps of a run, all on the same columns.
struct SurfaceRecord {
    double length = 0;         ///< the period L (unit: d)
    int columns = 0;           ///< a power of two (the FFT's): the first at least L / measurement.profile_bin_width
    std::vector<LapProfile> laps;

    double columnX(int i) const { return (i + 0.5) * length / columns; }
};

/// Columns for a scene: the first power of two (at least 8) whose columns are no wider than the profile bin width.
int surfaceColumns(const SceneParams& scene);
/// The lap the plow is in: floor(distance travelled / L) (0 before one lap; speed 0: always 0).
int lapOf(const State& state, const SceneParams& scene);
/// The profile of the state now, with the blade's window left out of the road: from 3 d behind the tip
/// to the blade's horizontal reach plus 5 d ahead of it.
LapProfile measureLap(const State& state, const SceneParams& scene, int lap, int columns);

/// surface.csv: header "lap,time,x,h,road", one row per column per lap.
std::string surfaceCsv(const SurfaceRecord& record);
/// Reads surface.csv (throws std::runtime_error naming the file and line on a malformed one).
SurfaceRecord readSurfaceCsv(const std::filesystem::path& path);

/// Per lap: the ripple measure of its road (after smoothing by run.ripple_smoothing) and the drift of the
/// pattern since the lap before (rippleDrift of the two smoothed profiles, signed along the plow's motion);
/// over the laps the growth of the amplitude and the mean drift, both from lap 1 on: the first pass rewrites
/// the prepared bed (lap 0), a jump in roughness below the onset as above it, and lap 0 and lap 1 are not
/// one pattern moved. A run long enough to saturate the ripples averages growth and saturation.
struct SurfaceRipples {
    std::vector<double> lap, time;
    std::vector<RippleMeasure> measures;
    std::vector<RippleDrift> drifts;   ///< drifts[i]: from lap i - 1 to lap i (drifts[0] invalid); shift along the motion
    RippleGrowth growth;
    double smoothing = 0;              ///< the Gaussian width used (unit: d)
    double lapTime = 0;                ///< L / |v| (unit: sqrt(d / g))
    double driftPerLap = 0;            ///< shift per lap of the stacked correlation of the pairs from lap 1 -> 2 on (stackedDrift) (unit: d / lap)
    double driftPerLapError = 0;       ///< its jackknife error over the pairs (three or more pairs; else 0)
    double driftCorrelation = 0;       ///< the pairs' mean normalised correlation at that shift (near 1: one pattern moving)
    int driftPairs = 0;                ///< pairs averaged
};
/// lapTime = L / |v|; smoothing: run.ripple_smoothing (unit: d); direction: the sign of the plow's speed
/// (drifts are positive along the plow's motion).
SurfaceRipples analyzeSurface(const SurfaceRecord& record, double lapTime, double smoothing = 0, double direction = 1);
/// summary.json's "ripples" object.
std::string ripplesJson(const SurfaceRipples& ripples);

/// The space-time picture: lap (up) against x, each lap's row coloured by h - that lap's road mean
/// (blue low, red high, symmetric range: the largest |h - mean| over the road of every lap), the blade's
/// window grey; written as PNG with the plot library's axes (furrow/plot). Throws plot::PlotError.
void writeSurfacePicture(const SurfaceRecord& record, const std::string& path, int width = 1200, int height = 800);

}  // namespace furrow
