// furrow — the teaching demos' readouts (see demo.h).
#include "demo.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "furrow/contact_law.h"

namespace furrow::app {

DemoKind demoKindOf(const SceneParams& scene) {
    if (scene.plow.enabled) return DemoKind::none;
    const auto& listed = scene.grains.explicitGrains;
    if (listed.size() == 2 && scene.domain.gravity == 0 && scene.domain.floor == FloorKind::none) return DemoKind::collision;
    if (listed.size() == 1 && scene.domain.floor == FloorKind::flatWall) return DemoKind::rolling;
    return DemoKind::pile;
}

const char* demoTitle(DemoKind kind) {
    switch (kind) {
        case DemoKind::collision: return "two-disk collision";
        case DemoKind::rolling: return "sliding to rolling";
        case DemoKind::pile: return "pile";
        case DemoKind::none: break;
    }
    return "";
}

double demoSpeedLimit(DemoKind kind) {
    switch (kind) {
        case DemoKind::collision: return 1.0;
        case DemoKind::rolling: return 0.5;
        case DemoKind::pile: return 1.0;
        case DemoKind::none: break;
    }
    return 0.0;
}

namespace {
/// The mass the engine gives a grain of radius r (Model::density, grainDensity) (unit: m̄).
double massOf(const World& world, double radius) { return diskMass(world.model().density, radius); }
}  // namespace

DemoTracker::DemoTracker(const World& world) {
    readout_.kind = demoKindOf(world.model().scene);
    const State& s = world.state();
    lastTime_ = s.time;
    if (readout_.kind == DemoKind::collision && s.grainCount >= 2) {
        // The engine's analytic pair: the law's own stiffness and damping for this reduced radius, the
        // engine's masses.
        const double r0 = s.radius[0], r1 = s.radius[1];
        const double reduced = r0 * r1 / (r0 + r1);
        const double m0 = massOf(world, r0), m1 = massOf(world, r1);
        const PairCollision pair = analyzeCollision(normalStiffness(world.model().scene.material.stiffness, reduced),
                                                    normalDamping(world.model().eta, reduced), m0 * m1 / (m0 + m1));
        readout_.analyticRestitution = pair.restitution;
        readout_.analyticContactTime = pair.contactDuration;
        observeCollision(world, true);
    } else if (readout_.kind == DemoKind::rolling && s.grainCount >= 1) {
        radius_ = s.radius[0];
        initialSpin_ = s.spin[0];
        readout_.initialSpeed = s.vx[0];
        readout_.predictedRollingSpeed = rollingSpeed(s.vx[0], s.spin[0], radius_);
        observeRolling(world, true);
    } else if (readout_.kind == DemoKind::pile) {
        observePile(world, true);
        readout_.initialWidth = readout_.width;
        readout_.initialHeight = readout_.height;
    }
}

void DemoTracker::observe(const World& world, bool sample) {
    switch (readout_.kind) {
        case DemoKind::collision: observeCollision(world, sample); break;
        case DemoKind::rolling: observeRolling(world, sample); break;
        case DemoKind::pile: observePile(world, sample); break;
        case DemoKind::none: break;
    }
}

double DemoTracker::slowMotionLimit() const {
    const double contact = readout_.analyticContactTime;
    if (readout_.kind != DemoKind::collision || !(contact > 0)) return std::numeric_limits<double>::infinity();
    // Within one contact time of the contact, at the speed the pair closes or opens.
    const bool near = touching_ || std::fabs(lastGap_) <= std::fabs(lastNormalSpeed_) * contact;
    return near ? contact / 2.0 : std::numeric_limits<double>::infinity();
}

void DemoTracker::addSample(double time, double first, double second) {
    if (offered_++ % stride_ != 0) return;
    readout_.time.push_back(time), readout_.first.push_back(first), readout_.second.push_back(second);
    if (readout_.time.size() < kCapacity) return;
    // Full: keep every other point and take half as many from now on (as the app's SampleHistory).
    for (auto* v : {&readout_.time, &readout_.first, &readout_.second}) {
        for (std::size_t i = 0; 2 * i < v->size(); ++i) (*v)[i] = (*v)[2 * i];
        v->resize((v->size() + 1) / 2);
    }
    offered_ = stride_ + 1;
    stride_ *= 2;
}

void DemoTracker::observeCollision(const World& world, bool sample) {
    const State& s = world.state();
    if (s.grainCount < 2) return;
    const double length = world.model().scene.domain.length;
    double dx = s.x[1] - s.x[0];
    dx -= length * std::nearbyint(dx / length);  // the nearest periodic image
    const double dy = s.y[1] - s.y[0];
    const double distance = std::hypot(dx, dy);
    const double gap = distance - (s.radius[0] + s.radius[1]);
    // Relative normal speed, positive when the pair separates.
    const double normalSpeed = ((s.vx[1] - s.vx[0]) * dx + (s.vy[1] - s.vy[0]) * dy) / distance;
    auto crossing = [&] { return lastTime_ + (s.time - lastTime_) * lastGap_ / (lastGap_ - gap); };  // gap = 0, linearly
    if (!touching_ && gap <= 0 && s.time > lastTime_ && lastGap_ > 0) {
        // First touch: the approach speed is the free flight's (no force acts before it).
        touching_ = true;
        released_ = false;
        touchTime_ = crossing();
        readout_.approachSpeed = -lastNormalSpeed_;
        readout_.separationSpeed = readout_.measuredRestitution = readout_.measuredContactTime = DemoReadout::kUnknown;
    } else if (touching_ && gap > 0) {
        touching_ = false;
        released_ = true;
        readout_.measuredContactTime = crossing() - touchTime_;
    } else if (released_) {
        // The first step after the release is in free flight: its speed is the separation speed.
        readout_.separationSpeed = normalSpeed;
        readout_.measuredRestitution = normalSpeed / readout_.approachSpeed;
        released_ = false;
    }
    readout_.overlap = std::max(0.0, -gap);
    readout_.inContact = touching_;
    if (sample || touching_) addSample(s.time, normalSpeed, readout_.overlap);
    lastTime_ = s.time, lastGap_ = gap, lastNormalSpeed_ = normalSpeed;
}

void DemoTracker::observeRolling(const World& world, bool sample) {
    const State& s = world.state();
    if (s.grainCount < 1) return;
    readout_.speed = s.vx[0];
    readout_.rimSpeed = -s.spin[0] * radius_;
    const double slip = readout_.speed - readout_.rimSpeed;  // the contact point's speed, v + omega r
    if (std::isnan(readout_.rollingTime) && std::fabs(slip) < 1e-3 * std::max(std::fabs(readout_.initialSpeed), 1e-9))
        readout_.rollingTime = s.time;
    if (sample) addSample(s.time, readout_.speed, readout_.rimSpeed);
}

void DemoTracker::observePile(const World& world, bool sample) {
    if (!sample) return;  // nothing here needs every step
    const State& s = world.state();
    if (s.grainCount < 1) return;
    const bool listed = !world.model().scene.grains.explicitGrains.empty();
    const double length = world.model().scene.domain.length;
    double left = 1e300, right = -1e300, top = -1e300, kinetic = 0;
    for (int i = 0; i < s.grainCount; ++i) {
        const auto k = static_cast<std::size_t>(i);
        double dx = s.x[k] - s.x[0];
        dx -= length * std::nearbyint(dx / length);  // measured from grain 0 across the period
        left = std::min(left, dx - s.radius[k]);
        right = std::max(right, dx + s.radius[k]);
        top = std::max(top, s.y[k] + s.radius[k]);
        const double m = massOf(world, s.radius[k]);
        kinetic += 0.5 * m * (s.vx[k] * s.vx[k] + s.vy[k] * s.vy[k]) +
                   0.5 * kDiskInertiaFactor * m * s.radius[k] * s.radius[k] * s.spin[k] * s.spin[k];
    }
    readout_.width = listed ? right - left : DemoReadout::kUnknown;
    readout_.height = top;
    readout_.kineticEnergy = kinetic;
    addSample(s.time, readout_.height, readout_.width);
}

}  // namespace furrow::app
