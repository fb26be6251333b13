// furrow — the plow: a rigid blade of fused small disks with imposed motion (MODEL.md, "The plow").
//
// Geometry: the tip is the blade's lower edge; disk k sits at arc s_k from the tip along
// (cos alpha, sin alpha). For alpha < 90° the upper edge is ahead of the tip (the plow moves to +x):
// the blade leans forward, the mound sits under its front face and pushes it up and back.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "world_impl.h"

namespace furrow {

void World::Impl::updatePlowDisks() {
    if (state.plowDiskCount == 0) return;
    const double length = model.scene.domain.length;
    const double alpha = model.scene.plow.angleOfAttack * std::numbers::pi / 180.0;
    const double c = std::cos(alpha), s = std::sin(alpha);
    const int first = state.firstPlowDisk();
    for (int k = 0; k < state.plowDiskCount; ++k) {
        const double arc = state.plowDiskArc[k];
        double px = state.plow.tipX + arc * c;
        px -= length * std::floor(px / length);
        state.x[first + k] = px;
        state.y[first + k] = state.plow.tipY + arc * s;
        state.vx[first + k] = state.plow.velocityX;
        state.vy[first + k] = state.plow.velocityY;
        state.spin[first + k] = 0.0;
    }
}

void World::Impl::movePlow() {
    if (state.plowDiskCount == 0) return;
    auto& plow = state.plow;
    const double dt = model.timeStep;
    plow.tipX += plow.velocityX * dt;
    plow.tipY += plow.velocityY * dt;
    // Moving towards the target height (down while lowering, up after a shallower target was set).
    const bool arrived = plow.velocityY < 0 ? plow.tipY <= plow.targetTipY : plow.tipY >= plow.targetTipY;
    if (plow.phase == PlowPhase::lowering && arrived) {
        plow.tipY = plow.targetTipY;
        plow.velocityY = 0.0;
        plow.phase = PlowPhase::holding;
    }
    updatePlowDisks();
}

namespace {

/// Applies edit to a copy of the plow's parameters, validates the scene with it, then keeps it:
/// a refused value leaves everything as it was.
template <class Edit>
void editPlowParams(Model& model, Edit edit) {
    SceneParams scene = model.scene;
    edit(scene.plow);
    validateScene(scene);
    model.scene.plow = scene.plow;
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
    if (impl.state.plowDiskCount == 0 || plow.tipY == plow.targetTipY) return;
    // Move there at the lowering speed, down or up, then hold.
    const double speed = impl.model.scene.plow.loweringSpeed;
    plow.phase = PlowPhase::lowering;
    plow.velocityY = plow.targetTipY < plow.tipY ? -speed : speed;
    impl.updatePlowDisks();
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
        plow.velocityY = 0.0;
        plow.phase = PlowPhase::holding;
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
