// furrow — the coarse-grained fields of a run ([fields]): the recorder that samples them in blocks
// during the run (checkpointed in fields.state), and the end of the run that averages the blocks inside
// the steady-state window into fields.csv and fields.vti.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "field_output.h"
#include "furrow/coarse_grain.h"
#include "furrow/world.h"
#include "scene_file.h"
#include "timeseries.h"

namespace furrow {

/// The coarse-grained fields of a run ([fields]): samples go into blocks of consecutive samples, so that
/// the blocks inside the steady-state window (known only at the end) can be picked, and so that a
/// checkpoint can save them (fields.state) and a resumed run continue them.
class FieldRecorder {
public:
    FieldRecorder(const FieldsParams& params, const CoarseGrainSettings& grid, std::int64_t samplesPerBlock, double length)
        : params_(params), grid_(grid), samplesPerBlock_(std::max<std::int64_t>(1, samplesPerBlock)), length_(length) {
        CoarseGrainer check(grid_);  // throws std::invalid_argument on a bad grid
    }

    /// Whether the sample at the world's current state counts (start time, or the steady state).
    bool wanted(const World& world, const RunParams& run, bool plow) const {
        const State& state = world.state();
        const double eps = 1e-9;
        if (params_.start) return state.time >= *params_.start - eps;
        if (run.steadyStateEnd && state.time > *run.steadyStateEnd + eps) return false;
        if (run.steadyStateStart) return state.time >= *run.steadyStateStart - eps;
        return !plow || world.observables().plowAtDepth;
    }

    void sample(const World& world) {
        if (blocks_.empty() || blocks_.back().samples() >= samplesPerBlock_) {
            blocks_.emplace_back();
            blocks_.back().firstTime = world.state().time;
            blocks_.back().live = std::make_unique<CoarseGrainer>(grid_);
        }
        auto& block = blocks_.back();
        block.live->sample(world);
        block.lastTime = world.state().time;
    }

    /// Every block's time averages (for the checkpoint and the end).
    std::vector<FieldBlock> blocks() const {
        std::vector<FieldBlock> out;
        for (const auto& b : blocks_) {
            FieldBlock block{b.firstTime, b.lastTime, combineFields({b.frozen, b.live->fields()}, length_)};
            out.push_back(std::move(block));
        }
        return out;
    }

    std::string checkpointBytes(std::int64_t step) const { return fieldBlocksBytes(grid_, step, samplesPerBlock_, blocks()); }

    /// Continues from a checkpoint's blocks (the last one keeps filling).
    void restore(const FieldBlockFile& file) {
        blocks_.clear();
        samplesPerBlock_ = file.samplesPerBlock;
        for (const auto& b : file.blocks) {
            blocks_.emplace_back();
            blocks_.back().firstTime = b.firstTime;
            blocks_.back().lastTime = b.lastTime;
            blocks_.back().frozen = b.fields;
            blocks_.back().live = std::make_unique<CoarseGrainer>(grid_);
        }
    }

    const CoarseGrainSettings& grid() const { return grid_; }
    std::int64_t samplesPerBlock() const { return samplesPerBlock_; }

private:
    struct Block {
        double firstTime = 0, lastTime = 0;
        CoarseGrainFields frozen;  ///< samples before a resume
        std::unique_ptr<CoarseGrainer> live;
        std::int64_t samples() const { return frozen.samples + live->sampleCount(); }
    };
    FieldsParams params_;
    CoarseGrainSettings grid_;
    std::int64_t samplesPerBlock_;
    double length_;
    std::vector<Block> blocks_;
};

/// Writes fields.csv and fields.vti from the blocks in the steady-state window (or all of them if the
/// scene gives a start time) and returns summary.json's "fields" object.
std::string finishFields(const FieldRecorder& recorder, const Scene& scene, const Series& series,
                         const std::filesystem::path& out);

}  // namespace furrow
