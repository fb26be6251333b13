// furrow — the coarse-grained fields of a run (see field_recorder.h).
#include "field_recorder.h"

#include <sstream>

#include "command.h"
#include "json_text.h"
#include "rheology.h"
#include "summary.h"

namespace fs = std::filesystem;

namespace furrow {

namespace {

const char* frameName(CoarseGrainFrame frame) { return frame == CoarseGrainFrame::plow ? "plow" : "lab"; }

}  // namespace

std::string finishFields(const FieldRecorder& recorder, const Scene& scene, const Series& series, const fs::path& out) {
    const auto blocks = recorder.blocks();
    const auto& f = scene.run.fields;
    const auto& time = series.column("time");
    std::vector<size_t> picked;
    std::string selection;
    if (f.start) {
        selection = "from the given start t = " + jsonNumber(*f.start);
        for (size_t k = 0; k < blocks.size(); ++k) picked.push_back(k);
    } else {
        const SteadyWindow window = steadyWindow(scene, series);
        const double from = window.valid() ? time[window.begin] : 0.0;
        const double to = window.valid() ? time[window.end - 1] : 0.0;
        const double eps = 1e-9;
        for (size_t k = 0; k < blocks.size(); ++k)
            if (window.valid() && blocks[k].firstTime >= from - eps && blocks[k].lastTime <= to + eps) picked.push_back(k);
        if (!picked.empty()) {
            selection = "steady state: the sample blocks inside the window from t = " + jsonNumber(from);
        } else {
            for (size_t k = 0; k < blocks.size(); ++k) picked.push_back(k);
            selection = blocks.empty() ? "no samples (the plow never reached its depth?)"
                                       : "every sample with the plow at depth (no sample block lies inside the steady window)";
        }
    }
    std::vector<CoarseGrainFields> chosen;
    for (size_t k : picked) chosen.push_back(blocks[k].fields);
    const double first = picked.empty() ? 0.0 : blocks[picked.front()].firstTime;
    const double last = picked.empty() ? 0.0 : blocks[picked.back()].lastTime;
    const size_t used = picked.size();
    const CoarseGrainFields fields = chosen.empty() ? CoarseGrainer(recorder.grid()).fields()
                                                    : combineFields(chosen, scene.params.domain.length);
    const ShearBand band = fieldsShearBand(fields, scene.params.plow.enabled ? scene.params.plow.speed : 0.0);
    try {
        writeFieldsCsv(fields, (out / "fields.csv").string());
        writeFieldsVti(fields, (out / "fields.vti").string());
        // The local rheology (mu, I per cell) beside them: io/rheology.h.
        writeRheologyCsv(fields, scene.params.grains.polydispersity, RheologyThresholds{}, (out / "rheology.csv").string());
        // The shear band under the mound (plow frame only): io/rheology.h.
        if (!band.columns.empty()) writeShearBandCsv(band, (out / "shear_band.csv").string());
    } catch (const FieldFileError& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    const auto& g = recorder.grid();
    std::ostringstream json;
    json << "{\"csv\": \"fields.csv\", \"vti\": \"fields.vti\", \"rheology_csv\": \"rheology.csv\", \"samples\": " << fields.samples
         << ", \"blocks_used\": " << used << ", \"blocks\": " << blocks.size()
         << ", \"first_sample_time\": " << jsonNumber(first) << ", \"last_sample_time\": " << jsonNumber(last)
         << ", \"selection\": " << jsonString(selection) << ", \"frame\": \"" << frameName(g.frame) << "\""
         << ", \"kernel\": \"" << (g.kernel == CoarseGrainKernel::gaussian ? "gaussian" : "lucy") << "\""
         << ", \"width\": " << jsonNumber(g.width) << ", \"sample_interval\": " << f.sampleInterval
         << ", \"grid\": {\"origin_x\": " << jsonNumber(g.originX) << ", \"origin_y\": " << jsonNumber(g.originY)
         << ", \"cell_size\": " << jsonNumber(g.cellSize) << ", \"nx\": " << g.nx << ", \"ny\": " << g.ny
         << ", \"x_relative_to\": \"" << (g.frame == CoarseGrainFrame::plow ? "plow tip" : "lab origin") << "\"}";
    if (!band.columns.empty()) {
        // The band's width is read through the kernel: a step reads as kernelWidthFloor(w) wide.
        json << ", \"shear_band\": {\"csv\": \"shear_band.csv\", \"columns\": " << band.validColumns;
        if (band.valid())
            json << ", \"mean_width\": " << jsonNumber(band.meanWidth) << ", \"width_spread\": " << jsonNumber(band.widthSpread)
                 << ", \"min_width\": " << jsonNumber(band.minWidth) << ", \"max_width\": " << jsonNumber(band.maxWidth)
                 << ", \"x_low\": " << jsonNumber(band.xLow) << ", \"x_high\": " << jsonNumber(band.xHigh)
                 << ", \"centre_slope\": " << (band.centreLine.valid ? jsonNumber(band.centreLine.slope) : "null");
        json << ", \"kernel_width_floor\": "
             << (g.kernel == CoarseGrainKernel::gaussian ? jsonNumber(kernelWidthFloor(g.width)) : "null") << "}";
    }
    json << "}";
    return json.str();
}

}  // namespace furrow
