// furrow tests — crafting state files byte by byte, with a valid checksum, to test what the reader
// accepts beyond the checksum (shared by the state-file and command-line tests).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "furrow/state.h"

namespace furrow::testing {

/// FNV-1a, the state file's checksum.
inline std::uint64_t stateChecksum(const std::vector<char>& bytes) {
    std::uint64_t value = 1469598103934665603ull;
    for (char c : bytes) {
        value ^= static_cast<unsigned char>(c);
        value *= 1099511628211ull;
    }
    return value;
}

/// A whole state file around a payload: magic, version, the declared size, payload, checksum.
inline std::vector<char> wrapStatePayload(std::uint32_t version, const std::vector<char>& payload,
                                          std::uint64_t declaredSize = UINT64_MAX) {
    std::vector<char> file{'F', 'U', 'R', 'R', 'O', 'W', 'S', 'T'};
    auto add = [&](const void* p, size_t n) { file.insert(file.end(), static_cast<const char*>(p), static_cast<const char*>(p) + n); };
    const std::uint64_t size = declaredSize == UINT64_MAX ? payload.size() : declaredSize, sum = stateChecksum(payload);
    add(&version, sizeof version);
    add(&size, sizeof size);
    add(payload.data(), payload.size());
    add(&sum, sizeof sum);
    return file;
}

/// The payload of a state file as format version 2 wrote it (one fixed layout, the plow and the ledger
/// as whole structs): what a furrow before the versioned format reads.
inline std::vector<char> legacyV2Payload(const State& s) {
    std::vector<char> out;
    auto add = [&](const void* p, size_t n) { out.insert(out.end(), static_cast<const char*>(p), static_cast<const char*>(p) + n); };
    auto array = [&](const auto& v) {
        const std::uint64_t size = v.size();
        add(&size, sizeof size);
        if (size) add(v.data(), size * sizeof(v[0]));
    };
    add(&s.grainCount, 4);
    add(&s.floorCount, 4);
    add(&s.plowDiskCount, 4);
    for (const auto* v : {&s.x, &s.y, &s.vx, &s.vy, &s.spin, &s.radius, &s.fx, &s.fy, &s.torque, &s.plowDiskArc,
                          &s.wallSpringStretch})
        array(*v);
    array(s.grainId);
    array(s.contactHistory);
    array(s.listReferenceX);
    array(s.listReferenceY);
    add(&s.listReferencePlowX, 8);
    add(&s.listReferencePlowY, 8);
    add(&s.listBuilds, 8);
    const double plow[5] = {s.plow.tipX, s.plow.tipY, s.plow.velocityX, s.plow.velocityY, s.plow.targetTipY};
    add(plow, sizeof plow);
    const std::int32_t phase[2] = {static_cast<std::int32_t>(s.plow.phase), 0};
    add(phase, sizeof phase);
    const auto& l = s.ledger;
    const double ledger[7] = {l.initialEnergy,     l.injectedWork,         l.collisionalDissipation, l.frictionalDissipation,
                              l.lastInjectedPower, l.lastCollisionalPower, l.lastFrictionalPower};
    add(ledger, sizeof ledger);
    add(&s.time, 8);
    add(&s.step, 8);
    for (double v : {s.bedSurfaceHeight, s.bedPackingFraction, s.moundToeDistance, s.plowedSurfaceHeight, s.avalancheAngle})
        add(&v, 8);
    return out;
}

inline void writeStateBytes(const std::string& path, const std::vector<char>& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// The ways a state file with a valid checksum can still be wrong (issue 15, item 2): each a copy of
/// the state with one defect, and the word the refusal must name.
struct StateDefect {
    const char* what;
    const char* named;  ///< a word the refusal names
    void (*apply)(State&);
};

inline const std::vector<StateDefect>& stateDefects() {
    static const std::vector<StateDefect> defects = {
        {"a short x array", "array x", [](State& s) { s.x.pop_back(); }},
        {"an empty radius array", "array radius", [](State& s) { s.radius.clear(); }},
        {"a NaN coordinate", "y[", [](State& s) { s.y[s.grainCount / 2] = std::nan(""); }},
        {"a coordinate of 8.9e115", "y[", [](State& s) { s.y[0] = 8.9e115; }},
        {"a zero radius", "radius[", [](State& s) { s.radius[1] = 0.0; }},
        {"a repeated grain id", "grain_id[", [](State& s) { s.grainId[1] = s.grainId[0]; }},
        {"a negative grain count", "negative body counts", [](State& s) { s.grainCount = -5; }},
        {"2147483647 grains", "bodies", [](State& s) { s.grainCount = 2147483647 - s.floorCount - s.plowDiskCount; }},
        {"a short grain id array", "array grain_id", [](State& s) { s.grainId.pop_back(); }},
        {"a NaN plow tip", "plow.tip_y", [](State& s) { s.plow.tipY = std::nan(""); }},
        {"an unknown plow phase", "plow.phase", [](State& s) { s.plow.phase = static_cast<PlowPhase>(7); }},
    };
    return defects;
}

}  // namespace furrow::testing
