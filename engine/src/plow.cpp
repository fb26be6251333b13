// furrow — the plow: a rigid blade of fused small disks (MODEL.md, "The plow"): imposed motion, or at
// depth (plow.mode) an imposed vertical oscillation or a free vertical degree of freedom.
//
// Geometry: the tip is the blade's lower edge; disk k sits at arc s_k from the tip along
// (cos alpha, sin alpha). For alpha < 90° the upper edge is ahead of the tip (the plow moves to +x):
// the blade leans forward, the mound sits under its front face and pushes it up and back.
#include <algorithm>
#include <cmath>
#include <numbers>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "furrow/stability.h"
#include "world_impl.h"

namespace furrow {

void World::Impl::updatePlowDisks() {
    if (state.plowDiskCount == 0) return;
    const double length = model.scene.domain.length;
    const double alpha = model.scene.plow.angleOfAttack * std::numbers::pi / 180.0;
    const double c = std::cos(alpha), s = std::sin(alpha);
    const int first = state.firstPlowDisk();
    // Four disks at a time with AVX2 (the blade has hundreds and this runs on the calling thread at
    // every step), the same operations lane by lane (the same bits), the rest one by one.
    const double* __restrict arcs = state.plowDiskArc.data();
    double* __restrict x = state.x.data() + first;
    double* __restrict y = state.y.data() + first;
    double* __restrict vx = state.vx.data() + first;
    double* __restrict vy = state.vy.data() + first;
    double* __restrict spin = state.spin.data() + first;
    const double tipX = state.plow.tipX, tipY = state.plow.tipY;
    const double velocityX = state.plow.velocityX, velocityY = state.plow.velocityY;
    const int disks = state.plowDiskCount;
    int k = 0;
#if defined(__AVX2__)
    const __m256d tip = _mm256_set1_pd(tipX), tipHeight = _mm256_set1_pd(tipY), cosine = _mm256_set1_pd(c);
    const __m256d sine = _mm256_set1_pd(s), period = _mm256_set1_pd(length);
    const __m256d speedX = _mm256_set1_pd(velocityX), speedY = _mm256_set1_pd(velocityY), zero = _mm256_setzero_pd();
    for (; k + 4 <= disks; k += 4) {
        const __m256d arc = _mm256_loadu_pd(arcs + k);
        __m256d px = _mm256_add_pd(tip, _mm256_mul_pd(arc, cosine));
        px = _mm256_sub_pd(px, _mm256_mul_pd(period, _mm256_floor_pd(_mm256_div_pd(px, period))));
        _mm256_storeu_pd(x + k, px);
        _mm256_storeu_pd(y + k, _mm256_add_pd(tipHeight, _mm256_mul_pd(arc, sine)));
        _mm256_storeu_pd(vx + k, speedX);
        _mm256_storeu_pd(vy + k, speedY);
        _mm256_storeu_pd(spin + k, zero);
    }
#endif
    for (; k < disks; ++k) {
        const double arc = arcs[k];
        double px = tipX + arc * c;
        px -= length * std::floor(px / length);
        x[k] = px;
        y[k] = tipY + arc * s;
        vx[k] = velocityX;
        vy[k] = velocityY;
        spin[k] = 0.0;
    }
}

void World::Impl::movePlow() {
    if (state.plowDiskCount == 0) return;
    auto& plow = state.plow;
    const auto& params = model.scene.plow;
    const double dt = model.timeStep;
    releasedThisStep = false;
    const double newTime = state.time + dt;  // the time of x(n+1)
    plow.tipX += plow.velocityX * dt;
    const bool atDepth = plow.phase == PlowPhase::holding;
    if (atDepth && params.mode == PlowMode::oscillating) {
        // Imposed: y = y_hold + A sin(2 pi f (t - t_hold)), its velocity the exact derivative.
        const double omega = 2 * std::numbers::pi * params.frequency;
        const double phase = omega * (newTime - plow.holdStartTime);
        plow.tipY = plow.targetTipY + params.amplitude * std::sin(phase);
        plow.velocityY = params.amplitude * omega * std::cos(phase);
    } else if (atDepth && params.mode == PlowMode::free) {
        // The free blade's first kick and drift, as the grains' (kickDrift): v(n+1/2) = v(n) + a(n) dt/2,
        // y(n+1) = y(n) + v(n+1/2) dt (symplectic Euler: a whole kick, then the drift).
        plow.velocityY += plow.bladeForceY / params.bladeMass * firstKickTime();
        plow.tipY += plow.velocityY * dt;
    } else {
        plow.tipY += plow.velocityY * dt;
    }
    // Moving towards the target height (down while lowering, up after a shallower target was set).
    const bool arrived = plow.velocityY < 0 ? plow.tipY <= plow.targetTipY : plow.tipY >= plow.targetTipY;
    if (plow.phase == PlowPhase::lowering && arrived) {
        plow.tipY = plow.targetTipY;
        plow.velocityY = 0.0;
        plow.phase = PlowPhase::holding;
        plow.holdStartTime = newTime;
        plow.bladeForceY = 0.0;  // the free blade is released at rest; its force is summed after the contacts
        releasedThisStep = true;
    }
    updatePlowDisks();
}

double World::Impl::bladeLift() const {
    // The grains' vertical force on the blade, summed per disk then over disks (measure's order, so the
    // lift the blade feels is the lift reported).
    double lift = 0;
    const int first = state.firstPlowDisk();
    for (int k = 0; k < state.plowDiskCount; ++k) {
        const int b = first + k;
        double diskY = 0;
        for (std::int32_t q = list.reverseStart[b]; q < list.reverseStart[b + 1]; ++q) diskY -= pairForces.forceY(static_cast<size_t>(list.reversePair[q]));
        lift += diskY;
    }
    return lift;
}

bool World::Impl::bladeIsFree() const {
    return state.plowDiskCount > 0 && model.scene.plow.mode == PlowMode::free && state.plow.phase == PlowPhase::holding;
}

void World::Impl::kickBlade() {
    if (!bladeIsFree()) return;
    // F(n+1) = lift + weight + spring + damper; the damper acts on the velocity the force sees (v(n+1/2),
    // as the contacts' damping does), then the second half kick v(n+1) = v(n+1/2) + a(n+1) dt/2.
    auto& plow = state.plow;
    const auto& params = model.scene.plow;
    const double forceVelocity = plow.velocityY;
    const double damperForce = -params.springDamping * forceVelocity;
    plow.bladeForceY = bladeLift() - params.bladeMass * model.scene.domain.gravity -
                       params.springStiffness * (plow.tipY - plow.targetTipY) + damperForce;
    // Released at this step: the state at t(n+1) is the blade at rest at the hold height with its force,
    // so the next step starts velocity Verlet from there (no half kick before the first drift).
    if (!releasedThisStep) plow.velocityY += plow.bladeForceY / params.bladeMass * secondKickTime();
    releasedThisStep = false;
    // The damper's power with the full-step velocity, as P_c is booked (bookDissipation).
    bladeDampingPower = -damperForce * plow.velocityY;
    // The disks carry v(n+1) for bookDissipation's full-step relative velocities.
    const int first = state.firstPlowDisk();
    for (int k = 0; k < state.plowDiskCount; ++k) state.vy[first + k] = plow.velocityY;
}

void World::Impl::bladeEnergies(double& kinetic, double& potential) const {
    kinetic = potential = 0;
    if (!bladeIsFree()) return;
    const auto& params = model.scene.plow;
    const double v = state.plow.velocityY, rise = state.plow.tipY - state.plow.targetTipY;
    kinetic = 0.5 * params.bladeMass * v * v;
    potential = params.bladeMass * model.scene.domain.gravity * rise + 0.5 * params.springStiffness * rise * rise;
}

namespace {

/// Applies edit to a copy of the plow's parameters, validates the scene with it, then keeps it:
/// a refused value leaves everything as it was. The stability limits follow (a free blade's mass, spring
/// and damper are among them).
template <class Edit>
void editPlowParams(Model& model, Edit edit) {
    SceneParams scene = model.scene;
    edit(scene.plow);
    validateScene(scene);
    model.scene.plow = scene.plow;
    model.stability = stabilityLimits(model.scene, model.eta, model.density, model.minGrainRadius);
}

}  // namespace

void World::setPlowSpeed(double speed) {
    auto& impl = *impl_;
    editPlowParams(impl.model, [&](PlowParams& plow) { plow.speed = speed; });
    impl.state.plow.velocityX = speed;
    impl.updatePlowDisks();
}

void World::setTipDepth(double depth) {
    auto& impl = *impl_;
    editPlowParams(impl.model, [&](PlowParams& plow) { plow.tipDepth = depth; });
    auto& plow = impl.state.plow;
    plow.targetTipY = impl.state.bedSurfaceHeight - depth;
    if (impl.bladeIsFree()) {
        // The free blade stays free: its spring's reference (and the zero of its potential energy) moves.
        resetLedger();
        return;
    }
    if (impl.state.plowDiskCount == 0 || plow.tipY == plow.targetTipY) return;
    // Move there at the lowering speed, down or up, then hold.
    const double speed = impl.model.scene.plow.loweringSpeed;
    plow.phase = PlowPhase::lowering;
    plow.velocityY = plow.targetTipY < plow.tipY ? -speed : speed;
    impl.updatePlowDisks();
}

void World::setPlowMotion(double amplitude, double frequency, double bladeMass, double springStiffness, double springDamping) {
    auto& impl = *impl_;
    editPlowParams(impl.model, [&](PlowParams& plow) {
        plow.amplitude = amplitude;
        plow.frequency = frequency;
        plow.bladeMass = bladeMass;
        plow.springStiffness = springStiffness;
        plow.springDamping = springDamping;
    });
    if (impl.bladeIsFree()) resetLedger();  // the blade's energies are measured with the new M_p and k_p
}

void World::setLoweringSpeed(double speed) {
    auto& impl = *impl_;
    editPlowParams(impl.model, [&](PlowParams& plow) { plow.loweringSpeed = speed; });
    auto& plow = impl.state.plow;
    if (impl.state.plowDiskCount == 0 || plow.phase != PlowPhase::lowering) return;
    plow.velocityY = plow.velocityY < 0 ? -speed : speed;  // a move under way goes on at the new speed
    impl.updatePlowDisks();
}

void World::setAngleOfAttack(double degrees) {
    auto& impl = *impl_;
    editPlowParams(impl.model, [&](PlowParams& plow) { plow.angleOfAttack = degrees; });
    // The blade turns about its tip at once; grains it lands on are pushed out by the contact law
    // (the blow-up guard stops the run if that is too violent: turn in small steps).
    impl.updatePlowDisks();
    impl.list.valid = false;
}

void World::placePlow() {
    auto& impl = *impl_;
    auto& state = impl.state;
    const auto& params = impl.model.scene.plow;
    if (!params.enabled) return;
    if (state.plowDiskCount > 0) throw ParameterError("placePlow: the plow is already placed");

    // Disks along the blade, spaced by a fraction of their diameter (fused: neighbours overlap).
    const double spacing = params.diskSpacingFraction * params.diskDiameter;
    const int disks = std::max(2, static_cast<int>(std::ceil(params.bladeLength / spacing)) + 1);
    const int first = state.firstPlowDisk();
    state.plowDiskCount = disks;
    impl.resizeBodies(true);
    for (int k = 0; k < disks; ++k) {
        state.plowDiskArc[k] = params.bladeLength * k / (disks - 1);
        state.radius[first + k] = 0.5 * params.diskDiameter;
        state.fx[first + k] = state.fy[first + k] = state.torque[first + k] = 0.0;
    }

    // Start with the tip above the surface; raise further until no grain touches the blade.
    const double surface = impl.measureSurfaceHeight();
    state.bedSurfaceHeight = surface;
    state.plowedSurfaceHeight = surface;
    auto& plow = state.plow;
    plow.tipX = params.startX;
    plow.tipY = surface + params.startClearance;
    plow.targetTipY = surface - params.tipDepth;
    plow.velocityX = params.speed;
    plow.velocityY = -params.loweringSpeed;
    plow.phase = PlowPhase::lowering;
    plow.holdStartTime = 0;
    plow.bladeForceY = 0;
    const double length = impl.model.scene.domain.length;
    for (bool touching = true; touching;) {
        impl.updatePlowDisks();
        touching = false;
        for (int i = 0; i < state.grainCount && !touching; ++i)
            for (int k = 0; k < disks; ++k) {
                double dx = state.x[i] - state.x[first + k];
                dx -= length * std::nearbyint(dx / length);
                const double dy = state.y[i] - state.y[first + k];
                const double reach = state.radius[i] + state.radius[first + k];
                if (dx * dx + dy * dy < reach * reach) {
                    touching = true;
                    break;
                }
            }
        if (touching) plow.tipY += 0.5;
    }
    if (plow.tipY <= plow.targetTipY) {
        // Already below the target (a negative depth): hold where it is.
        plow.velocityY = 0.0;
        plow.phase = PlowPhase::holding;
        plow.holdStartTime = state.time;
        if (params.mode != PlowMode::fixed) plow.targetTipY = plow.tipY;  // oscillate about / release from here
    }
    // The blade touches nothing yet, so the grains' forces stay as they are (computed with the
    // half-step velocities); only the list (now with the blade) and the energies are refreshed.
    // A dry contact pass leaves spring histories untouched.
    impl.list.valid = false;
    impl.updatePlowDisks();
    impl.rebuild();
    impl.contactForces(false);
    impl.bookDissipation();
    impl.sumBodyEnergies();
    resetLedger();
}

}  // namespace furrow
