// furrow — the state hash that makes determinism testable, and the checks a state passes before use.
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "furrow/state.h"

namespace furrow {

namespace {

struct Fnv1a {
    std::uint64_t value = 1469598103934665603ull;
    void bytes(const void* data, size_t size) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (size_t i = 0; i < size; ++i) {
            value ^= p[i];
            value *= 1099511628211ull;
        }
    }
    template <class T>
    void add(const T& v) {
        bytes(&v, sizeof v);
    }
};

}  // namespace

void checkStateArrays(const State& s) {
    auto fail = [](const std::string& message) { throw StateError(message); };
    auto number = [](double v) {
        std::ostringstream out;
        out << v;
        return out.str();
    };
    if (s.grainCount < 0 || s.floorCount < 0 || s.plowDiskCount < 0)
        fail("negative body counts (grains " + std::to_string(s.grainCount) + ", floor " + std::to_string(s.floorCount) +
             ", plow disks " + std::to_string(s.plowDiskCount) + ")");
    const std::int64_t bodies = std::int64_t{s.grainCount} + s.floorCount + s.plowDiskCount;
    if (bodies > kMaxStateBodies)
        fail(std::to_string(bodies) + " bodies, more than the " + std::to_string(kMaxStateBodies) + " a state may hold");
    struct Named {
        const char* name;
        const std::vector<double>* values;
    };
    const Named perBody[] = {{"x", &s.x},         {"y", &s.y},           {"vx", &s.vx},
                             {"vy", &s.vy},       {"spin", &s.spin},     {"radius", &s.radius},
                             {"fx", &s.fx},       {"fy", &s.fy},         {"torque", &s.torque}};
    for (const auto& [name, values] : perBody)
        if (static_cast<std::int64_t>(values->size()) != bodies)
            fail(std::string("array ") + name + " has " + std::to_string(values->size()) + " entries for " +
                 std::to_string(bodies) + " bodies");
    if (s.grainId.size() != static_cast<size_t>(s.grainCount))
        fail("array grain_id has " + std::to_string(s.grainId.size()) + " entries for " + std::to_string(s.grainCount) +
             " grains");
    if (s.plowDiskArc.size() != static_cast<size_t>(s.plowDiskCount))
        fail("array plow_disk_arc has " + std::to_string(s.plowDiskArc.size()) + " entries for " +
             std::to_string(s.plowDiskCount) + " plow disks");
    auto noneOrPerGrain = [&](const char* name, size_t size) {
        if (size != 0 && size != static_cast<size_t>(s.grainCount))
            fail(std::string("array ") + name + " has " + std::to_string(size) + " entries for " +
                 std::to_string(s.grainCount) + " grains (0 or one per grain)");
    };
    noneOrPerGrain("wall_spring_stretch", s.wallSpringStretch.size());
    if (!s.gearHistory.empty() && s.gearHistory.size() != static_cast<size_t>(s.grainCount) * kGearHistoryRows)
        fail("array gear_history has " + std::to_string(s.gearHistory.size()) + " entries for " +
             std::to_string(s.grainCount) + " grains (0 or " + std::to_string(kGearHistoryRows) + " per grain)");
    noneOrPerGrain("list_reference_x", s.listReferenceX.size());
    noneOrPerGrain("list_reference_y", s.listReferenceY.size());
    noneOrPerGrain("quiet_steps", s.quietSteps.size());
    if (s.listReferenceX.size() != s.listReferenceY.size())
        fail("arrays list_reference_x and list_reference_y differ in length");
    if (s.listBuilds < 0) fail("list_builds = " + std::to_string(s.listBuilds) + " is negative");

    // Every value finite; positions bounded so that the neighbour grid stays small.
    auto finiteArray = [&](const char* name, const std::vector<double>& values) {
        for (size_t i = 0; i < values.size(); ++i)
            if (!std::isfinite(values[i])) fail(std::string(name) + "[" + std::to_string(i) + "] = " + number(values[i]) + " is not finite");
    };
    for (const auto& [name, values] : perBody) finiteArray(name, *values);
    finiteArray("plow_disk_arc", s.plowDiskArc);
    finiteArray("wall_spring_stretch", s.wallSpringStretch);
    finiteArray("gear_history", s.gearHistory);
    finiteArray("list_reference_x", s.listReferenceX);
    finiteArray("list_reference_y", s.listReferenceY);
    for (size_t i = 0; i < s.contactHistory.size(); ++i)
        if (!std::isfinite(s.contactHistory[i].springStretch))
            fail("contact_history[" + std::to_string(i) + "] has a non-finite spring stretch");
    auto bounded = [&](const char* name, const std::vector<double>& values) {
        for (size_t i = 0; i < values.size(); ++i)
            if (std::fabs(values[i]) > kMaxStateCoordinate)
                fail(std::string(name) + "[" + std::to_string(i) + "] = " + number(values[i]) + " is more than " +
                     number(kMaxStateCoordinate) + " d from the origin");
    };
    bounded("x", s.x);
    bounded("y", s.y);
    bounded("list_reference_x", s.listReferenceX);
    bounded("list_reference_y", s.listReferenceY);
    for (size_t i = 0; i < s.radius.size(); ++i)
        if (!(s.radius[i] > 0)) fail("radius[" + std::to_string(i) + "] = " + number(s.radius[i]) + " is not positive");

    // A sleeping grain does not move: its velocity and spin are exactly zero.
    for (size_t i = 0; i < s.quietSteps.size(); ++i) {
        if (s.quietSteps[i] < kAsleep)
            fail("quiet_steps[" + std::to_string(i) + "] = " + std::to_string(s.quietSteps[i]) +
                 " is not a step count (>= 0) or asleep (-1)");
        if (s.quietSteps[i] == kAsleep && (s.vx[i] != 0.0 || s.vy[i] != 0.0 || s.spin[i] != 0.0))
            fail("grain " + std::to_string(i) + " is asleep (quiet_steps = -1) but moves (vx = " + number(s.vx[i]) +
                 ", vy = " + number(s.vy[i]) + ", spin = " + number(s.spin[i]) + "); a sleeping grain's velocity is 0");
    }

    // Grain ids: a permutation of 0..grainCount-1 (outputs and the state hash are in id order).
    std::vector<char> seen(static_cast<size_t>(s.grainCount), 0);
    for (size_t i = 0; i < s.grainId.size(); ++i) {
        const std::int32_t id = s.grainId[i];
        if (id < 0 || id >= s.grainCount || seen[static_cast<size_t>(id)])
            fail("grain_id[" + std::to_string(i) + "] = " + std::to_string(id) + (id < 0 || id >= s.grainCount ? " is out of range" : " is repeated"));
        seen[static_cast<size_t>(id)] = 1;
    }

    const auto& plow = s.plow;
    const std::pair<const char*, double> plowValues[] = {{"plow.tip_x", plow.tipX},
                                                         {"plow.tip_y", plow.tipY},
                                                         {"plow.velocity_x", plow.velocityX},
                                                         {"plow.velocity_y", plow.velocityY},
                                                         {"plow.target_tip_y", plow.targetTipY},
                                                         {"plow.hold_start_time", plow.holdStartTime},
                                                         {"plow.blade_force_y", plow.bladeForceY}};
    for (const auto& [name, value] : plowValues)
        if (!std::isfinite(value)) fail(std::string(name) + " = " + number(value) + " is not finite");
    if (plow.phase != PlowPhase::lowering && plow.phase != PlowPhase::holding)
        fail("plow.phase = " + std::to_string(static_cast<int>(plow.phase)) + " is not a plow phase (0 lowering, 1 holding)");
    const auto& l = s.ledger;
    const std::pair<const char*, double> scalars[] = {{"ledger.initial_energy", l.initialEnergy},
                                                      {"ledger.injected_work", l.injectedWork},
                                                      {"ledger.collisional_dissipation", l.collisionalDissipation},
                                                      {"ledger.frictional_dissipation", l.frictionalDissipation},
                                                      {"ledger.last_injected_power", l.lastInjectedPower},
                                                      {"ledger.last_collisional_power", l.lastCollisionalPower},
                                                      {"ledger.last_frictional_power", l.lastFrictionalPower},
                                                      {"ledger.blade_damping_dissipation", l.bladeDampingDissipation},
                                                      {"ledger.last_blade_damping_power", l.lastBladeDampingPower},
                                                      {"time", s.time},
                                                      {"bed_surface_height", s.bedSurfaceHeight},
                                                      {"bed_packing_fraction", s.bedPackingFraction},
                                                      {"mound_toe_distance", s.moundToeDistance},
                                                      {"plowed_surface_height", s.plowedSurfaceHeight},
                                                      {"avalanche_angle", s.avalancheAngle},
                                                      {"list_reference_plow_x", s.listReferencePlowX},
                                                      {"list_reference_plow_y", s.listReferencePlowY}};
    for (const auto& [name, value] : scalars)
        if (!std::isfinite(value)) fail(std::string(name) + " = " + number(value) + " is not finite");
    if (s.time < 0 || s.step < 0)
        fail("time = " + number(s.time) + ", step = " + std::to_string(s.step) + ": must not be negative");
}

std::uint64_t stateHash(const State& state) {
    Fnv1a hash;
    const int n = state.grainCount;
    std::vector<int> indexOfId(static_cast<size_t>(n), -1);
    for (int i = 0; i < n; ++i)
        if (state.grainId[i] >= 0 && state.grainId[i] < n) indexOfId[state.grainId[i]] = i;
    hash.add(n);
    for (int id = 0; id < n; ++id) {
        const int i = indexOfId[id];
        if (i < 0) continue;
        for (const auto* v : {&state.x, &state.y, &state.vx, &state.vy, &state.spin, &state.fx, &state.fy, &state.torque,
                              &state.radius})
            hash.add((*v)[i]);
    }
    // The Gear history (only in Gear runs, so a velocity-Verlet state hashes as it always did).
    if (state.gearHistory.size() == static_cast<size_t>(n) * kGearHistoryRows)
        for (int k = 0; k < kGearHistoryRows; ++k)
            for (int id = 0; id < n; ++id)
                if (indexOfId[id] >= 0) hash.add(state.gearHistory[static_cast<size_t>(k) * n + indexOfId[id]]);
    hash.add(state.time);
    hash.add(state.step);
    hash.add(state.plow.tipX);
    hash.add(state.plow.tipY);
    hash.add(state.plow.velocityY);
    hash.add(state.plow.holdStartTime);
    hash.add(state.plow.bladeForceY);
    hash.add(state.ledger.injectedWork);
    hash.add(state.ledger.collisionalDissipation);
    hash.add(state.ledger.frictionalDissipation);
    hash.add(state.ledger.bladeDampingDissipation);
    // Adaptive activity (absent from "all" states, whose hashes stay as they were).
    if (state.quietSteps.size() == static_cast<size_t>(n) && n > 0) {
        for (int id = 0; id < n; ++id)
            if (indexOfId[id] >= 0) hash.add(state.quietSteps[indexOfId[id]]);
        hash.add(state.ledger.sleepDissipation);
    }
    return hash.value;
}

}  // namespace furrow
