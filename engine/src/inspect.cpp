// furrow — read-only views of the last step's contacts, for coarse-graining and drawing.
#include <cmath>

#include "world_impl.h"

namespace furrow {

void World::setContactRecording(bool on) { impl_->recordContacts = on; }

void World::forEachContact(const std::function<void(const ContactRecord&)>& visit) const {
    const auto& impl = *impl_;
    const auto& state = impl.state;
    const auto& list = impl.list;
    if (!list.hasPairs) return;
    const double length = impl.model.scene.domain.length;
    const auto& forces = impl.pairForces;
    const auto& recording = impl.pairRecording;
    const auto& wall = impl.wall;
    const bool recorded = impl.lastStepRecorded && recording.collisionalPower.size() == list.partner.size();
    const bool wallRecorded = impl.lastStepRecorded && wall.collisionalPower.size() == static_cast<size_t>(state.grainCount);
    for (std::int32_t i = 0; i < state.grainCount; ++i) {
        for (std::int32_t p = list.start[i]; p < list.start[i + 1]; ++p) {
            // A contact separating with F_n clipped to zero still dissipates: keep it.
            const auto pair = static_cast<size_t>(p);
            if (forces.forceX(pair) == 0.0 && forces.forceY(pair) == 0.0 && forces.normalDamping(pair) == 0.0 &&
                (!recorded || (recording.collisionalPower[p] == 0.0 && recording.frictionalPower[p] == 0.0)))
                continue;
            const std::int32_t j = list.partner[p];
            double dx = state.x[i] - state.x[j];
            dx -= length * std::nearbyint(dx / length);
            const double dy = state.y[i] - state.y[j];
            const double distance = std::sqrt(dx * dx + dy * dy);
            ContactRecord c;
            c.bodyA = i;
            c.bodyB = j;
            c.forceX = forces.forceX(pair);
            c.forceY = forces.forceY(pair);
            c.normalX = dx / distance;
            c.normalY = dy / distance;
            c.overlap = state.radius[i] + state.radius[j] - distance;
            const double reach = state.radius[i] - 0.5 * c.overlap;
            c.contactX = state.x[i] - c.normalX * reach;
            c.contactY = state.y[i] - c.normalY * reach;
            if (recorded) {
                c.collisionalPower = recording.collisionalPower[p];
                c.frictionalPower = recording.frictionalPower[p];
            }
            visit(c);
        }
        if (wallRecorded && (wall.normalForce[i] != 0.0 || wall.normalDamping[i] != 0.0 ||
                             wall.tangentialForce[i] != 0.0 || wall.frictionalPower[i] != 0.0)) {
            ContactRecord c;
            c.bodyA = i;
            c.bodyB = -1;
            c.normalX = 0;
            c.normalY = 1;
            c.overlap = state.radius[i] - state.y[i];
            c.forceX = -wall.tangentialForce[i];  // t = (-1, 0) for the wall's normal +y
            c.forceY = wall.normalForce[i];
            c.contactX = state.x[i];
            c.contactY = state.y[i] - (state.radius[i] - 0.5 * c.overlap);
            c.collisionalPower = wall.collisionalPower[i];
            c.frictionalPower = wall.frictionalPower[i];
            visit(c);
        }
    }
}

void World::contactCounts(std::vector<std::int32_t>& counts) const {
    const auto& state = impl_->state;
    counts.assign(static_cast<size_t>(state.bodyCount()), 0);
    forEachContact([&](const ContactRecord& c) {
        ++counts[static_cast<size_t>(c.bodyA)];
        if (c.bodyB >= 0) ++counts[static_cast<size_t>(c.bodyB)];
    });
}

}  // namespace furrow
