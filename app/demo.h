// furrow — the teaching demos' own readouts (scenes without a plow: two disks colliding, a disk sliding
// until it rolls, a pile of disks spreading), measured step by step on the app's simulation thread and
// set against the analytic values of the engine (contact_law.h: analyzeCollision, rollingSpeed).
//
//   furrow::app::DemoTracker tracker(world);          // the kind comes from the world's scene
//   for (...) { world.step(); tracker.observe(world, sampleThisStep); }
//   tracker.readout().measuredRestitution;            // against tracker.readout().analyticRestitution
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "furrow/params.h"
#include "furrow/world.h"

namespace furrow::app {

/// What a scene without a plow teaches, from its shape (not its name, so a user's own scene gets the
/// same readouts): two listed grains without gravity or floor collide; one listed grain on a flat wall
/// slides until it rolls; any other scene without a plow is a pile (listed grains) or a bed settling.
enum class DemoKind { none, collision, rolling, pile };

/// none for a plow scene; otherwise the demo the scene's shape makes.
DemoKind demoKindOf(const SceneParams& scene);

/// "two-disk collision", "sliding to rolling", "pile", "" for none.
const char* demoTitle(DemoKind kind);

/// Simulated time per wall second a demo opens with (unit: sqrt(d / g) per second): slow enough to follow
/// (a disk slides to rolling in about v0 / (3 mu g) = 3.3 time units, a pyramid creeps apart in about 10).
/// The collision runs at this speed in flight and slower around the contact (DemoTracker::slowMotionLimit).
double demoSpeedLimit(DemoKind kind);

/// The measured and analytic numbers of a demo, and a bounded series for its plot. NaN: not measured yet.
struct DemoReadout {
    static constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
    DemoKind kind = DemoKind::none;

    // Collision (the first two grains): the engine's analytic pair (analyzeCollision with this pair's
    // stiffness, damping and reduced mass) against the last collision measured.
    double analyticRestitution = kUnknown;   ///< e, clipping included (dimensionless)
    double analyticContactTime = kUnknown;   ///< first touch to overlap 0 again (unit: sqrt(d / g))
    double approachSpeed = kUnknown;         ///< relative normal speed before the contact (unit: sqrt(g d))
    double separationSpeed = kUnknown;       ///< relative normal speed after it (unit: sqrt(g d))
    double measuredRestitution = kUnknown;   ///< separation / approach speed
    double measuredContactTime = kUnknown;   ///< overlap > 0, touch and release interpolated between steps (unit: sqrt(d / g))
    double overlap = 0;                      ///< the pair's overlap now (unit: d)
    bool inContact = false;

    // Rolling (the first grain): v against -omega r, both against the prediction from the start.
    double initialSpeed = kUnknown;          ///< v0 (unit: sqrt(g d))
    double predictedRollingSpeed = kUnknown; ///< rollingSpeed(v0, omega0, r): 2/3 v0 without initial spin (unit: sqrt(g d))
    double speed = kUnknown;                 ///< v now (unit: sqrt(g d))
    double rimSpeed = kUnknown;              ///< -omega r now: equal to v when the disk rolls (unit: sqrt(g d))
    double rollingTime = kUnknown;           ///< first time |v + omega r| < 1e-3 |v0| (unit: sqrt(d / g))

    // Pile: how far it has spread and sunk since the start (listed grains: the width of their base).
    double initialWidth = kUnknown, width = kUnknown;    ///< max(x + r) - min(x - r) over the grains (unit: d)
    double initialHeight = kUnknown, height = kUnknown;  ///< max(y + r) over the grains (unit: d)
    double kineticEnergy = 0;                            ///< translational + rotational (unit: m̄ g d)

    /// The plot: collision: relative normal speed (first, negative while approaching) and overlap (second);
    /// rolling: v (first) and -omega r (second); pile: top height (first) and base width (second, NaN for a bed).
    std::vector<double> time, first, second;
};

/// Measures a demo on a World, step by step (observe after every step: a collision's contact lasts about
/// 100 steps at dt = tau / 100). Knows nothing of drawing.
class DemoTracker {
public:
    /// Starts from the world as it is now (after prepareBed / placePlow); the kind from its scene.
    explicit DemoTracker(const World& world);
    /// After each step. sample: add a point to the plot series (a collision adds one at every step of its
    /// contact too, so the contact shows). The series stay below kCapacity points (halved when full).
    void observe(const World& world, bool sample);
    const DemoReadout& readout() const { return readout_; }
    /// The collision's slow motion: while the pair is within one contact time of touching, touching, or
    /// within one contact time of its release, the simulated time per wall second is at most this (the
    /// contact then lasts about 2 s on screen); +infinity otherwise and for other demos.
    double slowMotionLimit() const;

    static constexpr std::size_t kCapacity = 4096;

private:
    void observeCollision(const World& world, bool sample);
    void observeRolling(const World& world, bool sample);
    void observePile(const World& world, bool sample);
    void addSample(double time, double first, double second);

    DemoReadout readout_;
    std::size_t stride_ = 1, offered_ = 0;
    // Collision bookkeeping.
    double lastTime_ = 0, lastGap_ = 0, lastNormalSpeed_ = 0, touchTime_ = 0;
    bool touching_ = false, released_ = false;
    double initialSpin_ = 0, radius_ = 0;
};

}  // namespace furrow::app
