// furrow tests — shared scene builders and measurements for the physics suite.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "furrow/contact_law.h"
#include "furrow/params.h"
#include "furrow/state.h"
#include "furrow/world.h"

namespace furrow::testing {

/// Index of the grain with this id in the (spatially sorted) state.
inline int indexOfGrain(const State& state, int id) {
    for (int i = 0; i < state.grainCount; ++i)
        if (state.grainId[i] == id) return i;
    throw std::logic_error("no grain with this id");
}

/// Relative difference |a / b - 1|.
inline double relativeError(double a, double b) { return std::fabs(a / b - 1.0); }

/// Two explicit disks and nothing else: no gravity, no floor, no plow, frictionless.
inline SceneParams twoDiskScene(double length = 20.0) {
    SceneParams scene;
    scene.name = "two-disk collision";
    scene.domain.length = length;
    scene.domain.gravity = 0.0;
    scene.domain.floor = FloorKind::none;
    scene.plow.enabled = false;
    scene.material.friction = 0.0;
    return scene;
}

/// The analytic collision of grains r1 and r2 in a scene (masses as the world has them: Model::density).
inline PairCollision analyticPair(const World& world, double r1, double r2) {
    const auto& scene = world.model().scene;
    const double m1 = diskMass(world.model().density, r1), m2 = diskMass(world.model().density, r2);
    const double reduced = r1 * r2 / (r1 + r2);
    return analyzeCollision(normalStiffness(scene.material.stiffness, reduced), normalDamping(world.model().eta, reduced),
                            m1 * m2 / (m1 + m2));
}

/// What a head-on collision of grains 0 and 1 measured, stepping one step at a time.
struct MeasuredCollision {
    double approachSpeed = 0;     ///< relative normal speed before contact
    double separationSpeed = 0;   ///< relative normal speed after contact
    double restitution = 0;       ///< separation / approach
    double touchTime = 0;         ///< first geometric contact, linearly interpolated between steps
    double releaseTime = 0;       ///< end of geometric overlap, linearly interpolated between steps
    double duration = 0;          ///< releaseTime - touchTime
    double maxEnergyDeviation = 0;  ///< max |E - E0| / E0 over the run (E: kinetic + elastic)
    double finalEnergyDeviation = 0;
    double finalVx0 = 0, finalVy0 = 0, finalVx1 = 0, finalVy1 = 0;  ///< final velocities of grain 0 and 1
    double finalX0 = 0, finalX1 = 0;  ///< final x of grains 0 and 1, wrapped into [0, L)
    int contacts = 0;             ///< number of distinct contact episodes
};

/// Steps until the pair has touched and separated, then `after` more steps. The disks move freely
/// outside contact, so between the last free step and the first overlapping one the gap closes
/// linearly: the crossing times are interpolated linearly.
inline MeasuredCollision measureCollision(World& world, std::int64_t maxSteps = 20000, int after = 20) {
    const double length = world.model().scene.domain.length;
    auto relative = [&](double& dx, double& dy, double& dvx, double& dvy) {
        const State& s = world.state();
        const int a = indexOfGrain(s, 0), b = indexOfGrain(s, 1);
        dx = s.x[a] - s.x[b];
        dx -= length * std::nearbyint(dx / length);
        dy = s.y[a] - s.y[b];
        dvx = s.vx[a] - s.vx[b];
        dvy = s.vy[a] - s.vy[b];
        return s.radius[a] + s.radius[b] - std::sqrt(dx * dx + dy * dy);
    };
    MeasuredCollision m;
    double dx, dy, dvx, dvy;
    double overlap = relative(dx, dy, dvx, dvy);
    m.approachSpeed = -(dvx * dx + dvy * dy) / std::sqrt(dx * dx + dy * dy);
    const double e0 = world.observables().totalEnergy();
    double time = world.state().time;
    bool touched = false, released = false;
    int remaining = after;
    for (std::int64_t n = 0; n < maxSteps && remaining > 0; ++n) {
        world.step(1);
        const double newTime = world.state().time;
        const double newOverlap = relative(dx, dy, dvx, dvy);
        if (overlap <= 0 && newOverlap > 0) {
            ++m.contacts;
            if (!touched) m.touchTime = time + (newTime - time) * (-overlap) / (newOverlap - overlap);
            touched = true;
        }
        if (touched && overlap > 0 && newOverlap <= 0) {
            m.releaseTime = time + (newTime - time) * overlap / (overlap - newOverlap);
            released = true;
        }
        const double energy = world.observables().totalEnergy();
        m.maxEnergyDeviation = std::max(m.maxEnergyDeviation, std::fabs(energy - e0) / e0);
        m.finalEnergyDeviation = (energy - e0) / e0;
        overlap = newOverlap;
        time = newTime;
        if (released) --remaining;
    }
    if (!released) throw std::runtime_error("the disks did not separate");
    m.separationSpeed = (dvx * dx + dvy * dy) / std::sqrt(dx * dx + dy * dy);
    m.restitution = m.separationSpeed / m.approachSpeed;
    m.duration = m.releaseTime - m.touchTime;
    const State& s = world.state();
    const int a = indexOfGrain(s, 0), b = indexOfGrain(s, 1);
    m.finalVx0 = s.vx[a];
    m.finalVy0 = s.vy[a];
    m.finalVx1 = s.vx[b];
    m.finalVy1 = s.vy[b];
    m.finalX0 = s.x[a] - length * std::floor(s.x[a] / length);
    m.finalX1 = s.x[b] - length * std::floor(s.x[b] / length);
    return m;
}

/// A small random bed on frozen grains with a 45° plow (sizes chosen per test).
inline SceneParams smallPlowScene(int grains, double length, double bladeLength, double tipDepth) {
    SceneParams scene;
    scene.name = "small plow";
    scene.grains.count = grains;
    scene.domain.length = length;
    scene.plow.bladeLength = bladeLength;
    scene.plow.tipDepth = tipDepth;
    scene.plow.speed = 4.0;
    scene.plow.angleOfAttack = 45.0;
    // Grains hit by the thin blade at v = 4 sink into it by most of its thickness (the grain-plow spring
    // is soft); the default guard of 0.5 stops such runs (the default scene also uses 1.0).
    scene.numerics.maxOverlapFraction = 1.0;
    scene.numerics.threads = 1;
    scene.preparation.settledKineticEnergy = 1e-3;
    return scene;
}

}  // namespace furrow::testing
