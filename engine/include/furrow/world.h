// furrow — the public engine API: a model (parameters and derived constants), a state, and a step.
//
//   furrow::World world(scene);      // validates the scene, derives eta, dt, ...
//   world.prepareBed();              // drop and settle (or place explicit grains)
//   world.placePlow();               // blade above the measured surface, ready to lower
//   world.step(1000);                // velocity Verlet; observables of the last of these steps
//   world.observables().dragForce;
#pragma once

#include <atomic>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "furrow/params.h"
#include "furrow/simd.h"
#include "furrow/stability.h"
#include "furrow/state.h"

namespace furrow {

/// Which scene parameter an error is about, whatever SceneParams object held it: the byte offset of the
/// member in SceneParams, or for a listed grain its index and the member's offset in ExplicitGrain.
/// The engine names parameters by their C++ members; the scene file's key table maps a ParamField to
/// its key ("plow.angle", "grains.list[3].y") and line (io/scene_file.h, sceneKeyOf).
struct ParamField {
    std::ptrdiff_t offset = -1;  ///< into SceneParams, or into ExplicitGrain when grain >= 0; -1: none
    int grain = -1;              ///< index into grains.explicitGrains, or -1

    template <class Member>
    static ParamField of(const SceneParams& scene, const Member& member) {
        return {reinterpret_cast<const char*>(&member) - reinterpret_cast<const char*>(&scene), -1};
    }
    template <class Member>
    static ParamField ofGrain(const SceneParams& scene, int index, const Member& member) {
        const auto& grain = scene.grains.explicitGrains[static_cast<size_t>(index)];
        return {reinterpret_cast<const char*>(&member) - reinterpret_cast<const char*>(&grain), index};
    }
    bool known() const { return offset >= 0; }
};

/// A scene parameter out of range or inconsistent: what() names the member (C++ spelling), the value
/// and the rule with its fix; field() says which parameter it is, rule() is the message without the name.
class ParameterError : public std::runtime_error {
public:
    explicit ParameterError(const std::string& message) : std::runtime_error(message), rule_(message) {}
    ParameterError(ParamField field, const std::string& subject, std::string rule)
        : std::runtime_error(subject + ": " + rule), field_(field), rule_(std::move(rule)) {}
    ParamField field() const { return field_; }
    const std::string& rule() const { return rule_; }

private:
    ParamField field_;
    std::string rule_;
};

/// The integration blew up (non-finite values or overlaps past the guard). Names step, dt/tau, limit.
class BlowUpError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Throws ParameterError for the first out-of-range field of a scene.
void validateScene(const SceneParams& scene);

/// Immutable derived constants of a scene.
struct Model {
    SceneParams scene;
    double eta = 0;            ///< damping actually used (unit: m̄ sqrt(g / d))
    double tau = 0;            ///< collision time of two mean disks (unit: sqrt(d / g))
    double timeStep = 0;       ///< dt (unit: sqrt(d / g))
    double density = 0;        ///< areal density of grain material (unit: m̄ / d^2)
    StabilityLimits stability; ///< the time-step limits of the scene's contacts with its integrator (stabilityLimits)
    double maxGrainRadius = 0; ///< (unit: d)
    double minGrainRadius = 0; ///< (unit: d)
};

/// Builds the model; throws ParameterError on a bad scene.
Model makeModel(const SceneParams& scene);

/// Throws StateError unless the state passes checkStateArrays and fits the model's scene: bodies inside
/// the periodic domain (within the list skin of [0, L)), grain radii inside the scene's radius range
/// (the neighbour cells and the stability limit are sized from it), a plow only if the scene has one,
/// with its disks on the blade. World::restoreState calls it; readers call it to refuse a file early.
void checkStateFits(const State& state, const Model& model);

/// Everything measured at one step (MODEL.md, "Measurements"): the last step of each World::step call
/// (the energy ledger's integrals advance at every step; what only outputs read is not measured in between).
struct Observables {
    double time = 0;                 ///< (unit: sqrt(d / g))
    std::int64_t step = 0;
    double plowTipX = 0, plowTipY = 0;   ///< tip position, x not wrapped (unit: d)
    double bladeVelocityY = 0;       ///< the blade's vertical velocity (unit: sqrt(g d))
    /// The plow holds its target depth (PlowPhase::holding): the samples a steady state may use. The one
    /// "at depth" flag: timeseries.csv's at_depth column, the app's history, the fields' sampling.
    bool plowAtDepth = false;
    double liftForce = 0;            ///< F_L, vertical force of the grains on the plow (unit: m̄ g)
    double dragForce = 0;            ///< F_D, horizontal force opposing the motion (unit: m̄ g)
    double plowedMassArea = 0;       ///< grains between tip and mound toe above the plowed surface (unit: m̄)
    double plowedMassMomentum = 0;   ///< (1/v) sum m_i v_x,i (unit: m̄)
    double plowedMassGeometric = 0;  ///< ½ rho phi l² sin²α (1/tanα + 1/tanθ) (unit: m̄)
    double contactLength = 0;        ///< l, mound contact length on the front face (unit: d)
    double avalancheAngle = 0;       ///< theta of the slip face used by the geometric method (unit: degrees)
    double moundToeDistance = 0;     ///< tip to toe of the slip face, horizontally (unit: d)
    double plowedSurfaceHeight = 0;  ///< top of the bed the plow leaves behind (unit: d)
    double translationalKinetic = 0; ///< (unit: m̄ g d)
    double rotationalKinetic = 0;    ///< (unit: m̄ g d)
    double gravitational = 0;        ///< sum m g y (unit: m̄ g d)
    double elastic = 0;              ///< sum ½ k_n delta² (+ ½ k_t xi²) (unit: m̄ g d)
    /// Free blade only (else 0): ½ M_p v², and M_p g (y - y_hold) + ½ k_p (y - y_hold)², zero when released (unit: m̄ g d)
    double bladeKinetic = 0, bladePotential = 0;
    double injectedPower = 0;        ///< P_i, plow force times plow velocity; a free blade: its horizontal part only (unit: m̄ g sqrt(g d))
    double collisionalPower = 0;     ///< P_c (unit: m̄ g sqrt(g d))
    double frictionalPower = 0;      ///< P_f (unit: m̄ g sqrt(g d))
    double injectedWork = 0;         ///< integral of P_i since the ledger started (unit: m̄ g d)
    double collisionalDissipation = 0;
    double frictionalDissipation = 0;
    double sleepDissipation = 0;     ///< kinetic energy removed when grains fell asleep (adaptive activity) (unit: m̄ g d)
    double bladeDampingDissipation = 0;  ///< free blade: integral of the damper's power c_p v² (unit: m̄ g d)
    double energyResidual = 0;       ///< (E - E_0) - (W_i - D_c - D_f - D_sleep - D_blade) (unit: m̄ g d)
    double awakeFraction = 1;        ///< grains integrated at this step over all grains (1 with activity = "all")
    std::int64_t contactCount = 0;
    double maxOverlapFraction = 0;   ///< max over contacts of delta / smaller radius

    double totalEnergy() const {
        return translationalKinetic + rotationalKinetic + gravitational + elastic + bladeKinetic + bladePotential;
    }
};

/// One contact of the last step (for coarse-graining and drawing).
struct ContactRecord {
    std::int32_t bodyA = 0;        ///< always a dynamic grain
    std::int32_t bodyB = 0;        ///< a grain, a floor grain, a plow disk, or -1 for the flat wall
    double forceX = 0, forceY = 0; ///< force on A by B (unit: m̄ g); B feels the opposite
    double normalX = 0, normalY = 0;  ///< unit normal from B to A
    double contactX = 0, contactY = 0; ///< contact point: on the line of centres, mid-overlap (unit: d)
    double overlap = 0;            ///< delta (unit: d)
    double collisionalPower = 0;   ///< P_c of this contact, if recording (unit: m̄ g sqrt(g d))
    double frictionalPower = 0;    ///< P_f of this contact, if recording (unit: m̄ g sqrt(g d))
};

/// Progress of a long operation (preparation): done in [0, 1] and a short status.
using ProgressFn = std::function<void(double done, const std::string& status)>;

class World {
public:
    explicit World(const SceneParams& scene);
    ~World();
    World(World&&) noexcept;
    World& operator=(World&&) noexcept;

    /// Creates the floor and the grains: explicit ones as given, or a random bed dropped and settled
    /// until the mean kinetic energy per grain is below the threshold. Deterministic for a seed.
    void prepareBed(const ProgressFn& progress = {});
    /// Adds the blade with its tip startClearance above the measured surface, lowering towards
    /// tipDepth below it. Restarts the energy ledger.
    void placePlow();
    /// Advances n steps and measures the observables of the last. Throws BlowUpError when the guard
    /// fires; the state is then the failed one (do not continue from it), observables() still hold the
    /// last measured step's values (the end of the previous call, or a surface-profile step of this one).
    void step(std::int64_t n = 1);

    const Model& model() const;
    const State& state() const;
    const Observables& observables() const;

    /// A full copy of the state, including spring-model contact histories.
    State captureState() const;
    /// Replaces the state (a saved bed or checkpoint) and measures its observables. A state from
    /// captureState continues bit-identically (its neighbour list is rebuilt as it was); one
    /// without list references gets a fresh list at the next step.
    void restoreState(const State& state);
    /// Makes the next step rebuild (and sort) the neighbour list.
    void requestRebuild();
    /// Restarts the energy ledger at the current total energy.
    void resetLedger();
    /// Changes the worker thread count (results do not depend on it).
    void setThreads(int threads);
    /// The pair kernel's instruction set, chosen when the World was made (furrow/simd.h: AVX-512 where the
    /// CPU has it, else AVX2; FURROW_SIMD overrides). Results do not depend on it.
    SimdPath simdPath() const;
    /// Core sharing: while *flag is true (set from any thread), each parallel stage runs on the
    /// stepping thread alone and the other threads sleep, so a program drawing on the CPU (the app's
    /// window under software GL) does not stall a stage on a descheduled worker. Results do not
    /// change. flag must outlive the World; nullptr ends it.
    void setCoreSharingFlag(const std::atomic<bool>* flag);
    /// Whether the stepping loops may run on the stepping thread alone where the pool's timing finds that
    /// faster on a shared machine (true, the default), or every loop runs on all threads (false: tests
    /// and benchmarks of the parallel stages). Results do not depend on it.
    void setLoopTuning(bool tuning);
    /// The stepping loops that could run on several threads (threads > 1) since the World was made or
    /// setThreads: how many did, and how many ran on the stepping thread alone (the pool's own choice
    /// on a shared machine, or the core-sharing flag). For benchmarks: says which mode a figure timed.
    struct LoopCounts {
        std::int64_t parallel = 0, solo = 0;
    };
    LoopCounts loopCounts() const;

    // Live changes, applied from the next step (the app's controls). Each validates like the scene
    // file and throws ParameterError on a bad value, leaving everything as it was.
    /// Horizontal plow speed v (unit: sqrt(g d)).
    void setPlowSpeed(double speed);
    /// Target tip depth below the bed surface (unit: d); the plow moves there at the lowering speed (a
    /// free blade at depth keeps moving freely: only its spring's reference height changes, and the
    /// energy ledger restarts).
    void setTipDepth(double depth);
    /// Oscillating plow: amplitude A (unit: d) and frequency f (unit: sqrt(g / d)), from the next step
    /// (the sine keeps its time origin). Free blade: mass M_p (unit: m̄), spring k_p (unit: m̄ g / d)
    /// and damper c_p (unit: m̄ sqrt(g / d)); the ledger restarts.
    void setPlowMotion(double amplitude, double frequency, double bladeMass, double springStiffness, double springDamping);
    /// Vertical speed of the moves setTipDepth starts, and of one under way (unit: sqrt(g d)).
    void setLoweringSpeed(double speed);
    /// Angle of attack (unit: degrees, 0 < alpha < 180); the blade turns about its tip at once.
    void setAngleOfAttack(double degrees);
    /// Contact law (friction, damping, stiffness, tangential model). The bed is kept: a new stiffness
    /// changes tau and so dt; a model switch starts spring histories from zero.
    void setMaterial(const MaterialParams& material);
    /// dt / tau (dimensionless); may be past the stability limit (the guard watches).
    void setTimeStepOverTau(double timeStepOverTau);

    /// Makes the following steps store each contact's dissipated powers (a little slower).
    void setContactRecording(bool on);
    /// Calls visit for every contact of the last step, grains in index order. Powers are zero unless
    /// recording was on during that step (it may be off again when this is called). x of the contact
    /// point is not wrapped.
    void forEachContact(const std::function<void(const ContactRecord&)>& visit) const;
    /// Contacts per body at the last step (index as in State; the flat wall is not a body).
    void contactCounts(std::vector<std::int32_t>& counts) const;

    /// Measured bed surface: median over columns of the highest grain top (unit: d).
    double measureSurfaceHeight() const;

    /// The pair stage alone, as a step runs it (the contact law on every listed pair at the current
    /// positions and velocities, in the scene's precision; spring histories not advanced); returns the
    /// listed pairs (0, doing nothing, while there is no list: before the first step). For the kernel's
    /// benchmark (bench/bench_step.cpp): the state and its trajectory do not change, but forEachContact
    /// reports these forces until the next step.
    std::int64_t evaluatePairForces();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace furrow
