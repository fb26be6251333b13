// furrow — the state hash that makes determinism testable.
#include <cstring>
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
    hash.add(state.time);
    hash.add(state.step);
    hash.add(state.plow.tipX);
    hash.add(state.plow.tipY);
    hash.add(state.plow.velocityY);
    hash.add(state.ledger.injectedWork);
    hash.add(state.ledger.collisionalDissipation);
    hash.add(state.ledger.frictionalDissipation);
    return hash.value;
}

}  // namespace furrow
