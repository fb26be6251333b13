// furrow — state files: a header, then the state field by field, each named, typed and counted.
#include "bed_file.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <type_traits>
#include <vector>

namespace furrow {

namespace {

constexpr char kMagic[8] = {'F', 'U', 'R', 'R', 'O', 'W', 'S', 'T'};
constexpr std::size_t kHeaderBytes = sizeof kMagic + sizeof(std::uint32_t) + sizeof(std::uint64_t);

std::uint64_t checksum(const char* bytes, std::size_t size) {
    std::uint64_t value = 1469598103934665603ull;
    for (std::size_t i = 0; i < size; ++i) {
        value ^= static_cast<unsigned char>(bytes[i]);
        value *= 1099511628211ull;
    }
    return value;
}

// ---------------------------------------------------------------------------------------------
// Version 3 and later: a list of records. Each record is
//   u8 name length, name (ASCII), u8 element kind, u64 element count, count * element bytes.
// A scalar is a record of count 1. Which records a version has is the table in stateRecords();
// a record added later names the version it appeared in, and an older file gets its default.

enum class Kind : std::uint8_t { f64 = 1, i32 = 2, i64 = 3, contact = 4 };

template <class T>
constexpr Kind kindOf() {
    if constexpr (std::is_enum_v<T>) return kindOf<std::underlying_type_t<T>>();
    else if constexpr (std::is_same_v<T, double>) return Kind::f64;
    else if constexpr (std::is_same_v<T, std::int32_t>) return Kind::i32;
    else if constexpr (std::is_same_v<T, std::int64_t>) return Kind::i64;
    else {
        static_assert(std::is_same_v<T, ContactHistory>);
        return Kind::contact;
    }
}

constexpr std::size_t elementBytes(Kind kind) {
    switch (kind) {
        case Kind::f64: return 8;
        case Kind::i32: return 4;
        case Kind::i64: return 8;
        case Kind::contact: return 16;  // idA, idB (i32), springStretch (f64)
    }
    return 0;
}

const char* kindName(Kind kind) {
    switch (kind) {
        case Kind::f64: return "float64";
        case Kind::i32: return "int32";
        case Kind::i64: return "int64";
        case Kind::contact: return "contact";
    }
    return "unknown";
}

/// The fields of a state file, in the order they are written. since: the format version that added
/// the field (a file of an older version is read with the field's default).
template <class Visit, class S>
void stateRecords(Visit&& visit, S& s) {
    visit("grain_count", s.grainCount, 3);
    visit("floor_count", s.floorCount, 3);
    visit("plow_disk_count", s.plowDiskCount, 3);
    visit("x", s.x, 3);
    visit("y", s.y, 3);
    visit("vx", s.vx, 3);
    visit("vy", s.vy, 3);
    visit("spin", s.spin, 3);
    visit("radius", s.radius, 3);
    visit("fx", s.fx, 3);
    visit("fy", s.fy, 3);
    visit("torque", s.torque, 3);
    visit("plow_disk_arc", s.plowDiskArc, 3);
    visit("wall_spring_stretch", s.wallSpringStretch, 3);
    visit("gear_history", s.gearHistory, 4);  // Gear integrator only; empty otherwise
    visit("grain_id", s.grainId, 3);
    visit("contact_history", s.contactHistory, 3);
    visit("list_reference_x", s.listReferenceX, 3);
    visit("list_reference_y", s.listReferenceY, 3);
    visit("list_reference_plow_x", s.listReferencePlowX, 3);
    visit("list_reference_plow_y", s.listReferencePlowY, 3);
    visit("list_builds", s.listBuilds, 3);
    // The plow, field by field (a free plow adds its own rows with since = its version).
    visit("plow.tip_x", s.plow.tipX, 3);
    visit("plow.tip_y", s.plow.tipY, 3);
    visit("plow.velocity_x", s.plow.velocityX, 3);
    visit("plow.velocity_y", s.plow.velocityY, 3);
    visit("plow.target_tip_y", s.plow.targetTipY, 3);
    visit("plow.phase", s.plow.phase, 3);  // int32: 0 lowering, 1 holding
    // The energy ledger, field by field.
    visit("ledger.initial_energy", s.ledger.initialEnergy, 3);
    visit("ledger.injected_work", s.ledger.injectedWork, 3);
    visit("ledger.collisional_dissipation", s.ledger.collisionalDissipation, 3);
    visit("ledger.frictional_dissipation", s.ledger.frictionalDissipation, 3);
    visit("ledger.last_injected_power", s.ledger.lastInjectedPower, 3);
    visit("ledger.last_collisional_power", s.ledger.lastCollisionalPower, 3);
    visit("ledger.last_frictional_power", s.ledger.lastFrictionalPower, 3);
    visit("ledger.sleep_dissipation", s.ledger.sleepDissipation, 5);  // adaptive activity
    visit("time", s.time, 3);
    visit("step", s.step, 3);
    visit("bed_surface_height", s.bedSurfaceHeight, 3);
    visit("bed_packing_fraction", s.bedPackingFraction, 3);
    visit("mound_toe_distance", s.moundToeDistance, 3);
    visit("plowed_surface_height", s.plowedSurfaceHeight, 3);
    visit("avalanche_angle", s.avalancheAngle, 3);
    // Version 5: adaptive activity's sleep state (empty: every grain awake).
    visit("quiet_steps", s.quietSteps, 5);
    // Version 6: the plow modes. Oscillating: the sine's time origin; free: the blade's force F(n) for the
    // next first kick (its vertical velocity v(n) is plow.velocity_y, in every version) and the damper's
    // ledger.
    visit("plow.hold_start_time", s.plow.holdStartTime, 6);
    visit("plow.blade_force_y", s.plow.bladeForceY, 6);
    visit("ledger.blade_damping_dissipation", s.ledger.bladeDampingDissipation, 6);
    visit("ledger.last_blade_damping_power", s.ledger.lastBladeDampingPower, 6);
}
static_assert(sizeof(PlowPhase) == sizeof(std::int32_t));

struct RecordWriter {
    std::vector<char> bytes;
    void raw(const void* data, std::size_t size) {
        if (size == 0) return;
        const char* p = static_cast<const char*>(data);
        bytes.insert(bytes.end(), p, p + size);
    }
    template <class T>
    void header(const char* name, std::uint64_t count) {
        const auto length = static_cast<std::uint8_t>(std::strlen(name));
        raw(&length, 1);
        raw(name, length);
        const Kind kind = kindOf<T>();
        raw(&kind, 1);
        raw(&count, sizeof count);
    }
    template <class T>
    void operator()(const char* name, const T& value, std::uint32_t) {
        header<T>(name, 1);
        raw(&value, sizeof value);
    }
    template <class T>
    void operator()(const char* name, const std::vector<T>& values, std::uint32_t) {
        header<T>(name, values.size());
        if constexpr (std::is_same_v<T, ContactHistory>) {
            for (const auto& h : values) {
                raw(&h.idA, 4);
                raw(&h.idB, 4);
                raw(&h.springStretch, 8);
            }
        } else {
            raw(values.data(), values.size() * sizeof(T));
        }
    }
};

struct Record {
    Kind kind;
    std::uint64_t count;
    const char* data;
    bool read = false;  ///< taken by a field of this reader's table
};

/// Splits a version-3 payload into its records; every count is checked against the bytes left
/// before anything is allocated.
struct Bytes {
    const char* ptr;
    std::size_t length;
    const char* data() const { return ptr; }
    std::size_t size() const { return length; }
    char operator[](std::size_t i) const { return ptr[i]; }
};

std::map<std::string, Record> splitRecords(const Bytes& bytes, const std::string& path) {
    std::map<std::string, Record> records;
    std::size_t at = 0;
    auto need = [&](std::size_t size, const std::string& what) {
        if (size > bytes.size() - at) throw StateFileError(path + ": truncated record " + what);
    };
    while (at < bytes.size()) {
        need(1, "name");
        const auto length = static_cast<std::uint8_t>(bytes[at++]);
        need(length, "name");
        std::string name(bytes.data() + at, length);
        at += length;
        need(1 + sizeof(std::uint64_t), "'" + name + "'");
        const auto kind = static_cast<Kind>(bytes[at++]);
        std::uint64_t count = 0;
        std::memcpy(&count, bytes.data() + at, sizeof count);
        at += sizeof count;
        const std::size_t element = elementBytes(kind);
        if (element == 0) throw StateFileError(path + ": record '" + name + "' has an unknown element type");
        if (count > (bytes.size() - at) / element)
            throw StateFileError(path + ": record '" + name + "' declares " + std::to_string(count) +
                                 " entries, more than the file holds");
        if (!records.emplace(name, Record{kind, count, bytes.data() + at, false}).second)
            throw StateFileError(path + ": record '" + name + "' appears twice");
        at += count * element;
    }
    return records;
}

struct RecordReader {
    std::map<std::string, Record>& records;
    const std::string& path;
    std::uint32_t version;

    /// The record of a field, or null for a field the file's version does not have yet.
    const Record* find(const char* name, Kind kind, std::uint32_t since) {
        auto it = records.find(name);
        if (it == records.end()) {
            if (version < since) return nullptr;
            throw StateFileError(path + ": state file version " + std::to_string(version) + " lacks the field '" + name + "'");
        }
        if (it->second.kind != kind)
            throw StateFileError(path + ": field '" + name + "' is " + kindName(it->second.kind) + ", expected " + kindName(kind));
        it->second.read = true;  // a record left unread at the end is unknown to this reader
        return &it->second;
    }
    template <class T>
    void operator()(const char* name, T& value, std::uint32_t since) {
        const Record* record = find(name, kindOf<T>(), since);
        if (!record) return;
        if (record->count != 1)
            throw StateFileError(path + ": field '" + name + "' has " + std::to_string(record->count) + " values, expected 1");
        std::memcpy(&value, record->data, sizeof value);
    }
    template <class T>
    void operator()(const char* name, std::vector<T>& values, std::uint32_t since) {
        const Record* record = find(name, kindOf<T>(), since);
        if (!record) return;
        values.resize(record->count);  // bounded by the file's size (splitRecords)
        if constexpr (std::is_same_v<T, ContactHistory>) {
            for (std::size_t i = 0; i < values.size(); ++i) {
                const char* p = record->data + 16 * i;
                std::memcpy(&values[i].idA, p, 4);
                std::memcpy(&values[i].idB, p + 4, 4);
                std::memcpy(&values[i].springStretch, p + 8, 8);
            }
        } else if (!values.empty()) {
            std::memcpy(values.data(), record->data, values.size() * sizeof(T));
        }
    }
};

// ---------------------------------------------------------------------------------------------
// Versions 1 and 2 (read only): one fixed layout, the plow and the ledger stored as whole structs.
// These are their layouts as they were, frozen here so that PlowState and EnergyLedger may grow.

struct PlowStateV2 {
    double tipX, tipY, velocityX, velocityY, targetTipY;
    std::int32_t phase;
};
struct EnergyLedgerV2 {
    double initialEnergy, injectedWork, collisionalDissipation, frictionalDissipation, lastInjectedPower,
        lastCollisionalPower, lastFrictionalPower;
};
static_assert(sizeof(PlowStateV2) == 48 && sizeof(EnergyLedgerV2) == 56);

struct LegacyReader {
    const Bytes& bytes;
    const std::string& path;
    std::size_t at = 0;
    void need(std::size_t size) {
        if (size > bytes.size() - at) throw StateFileError(path + ": truncated state file");
    }
    template <class T>
    void get(T& v) {
        need(sizeof v);
        std::memcpy(&v, bytes.data() + at, sizeof v);
        at += sizeof v;
    }
    template <class T>
    void array(std::vector<T>& v) {
        std::uint64_t size = 0;
        get(size);
        if (size > (bytes.size() - at) / sizeof(T)) throw StateFileError(path + ": corrupt array length");
        v.resize(size);
        if (size > 0) std::memcpy(v.data(), bytes.data() + at, size * sizeof(T));
        at += size * sizeof(T);
    }
};

State readLegacy(const Bytes& bytes, const std::string& path, std::uint32_t version) {
    State s;
    LegacyReader r{bytes, path};
    r.get(s.grainCount);
    r.get(s.floorCount);
    r.get(s.plowDiskCount);
    for (auto* v : {&s.x, &s.y, &s.vx, &s.vy, &s.spin, &s.radius, &s.fx, &s.fy, &s.torque, &s.plowDiskArc,
                    &s.wallSpringStretch})
        r.array(*v);
    r.array(s.grainId);
    static_assert(sizeof(ContactHistory) == 16);
    r.array(s.contactHistory);
    if (version >= 2) {  // version 2: the neighbour list's build references (exact resume)
        r.array(s.listReferenceX);
        r.array(s.listReferenceY);
        r.get(s.listReferencePlowX);
        r.get(s.listReferencePlowY);
        r.get(s.listBuilds);
    }
    PlowStateV2 plow{};
    r.get(plow);
    s.plow = {plow.tipX, plow.tipY, plow.velocityX, plow.velocityY, plow.targetTipY, static_cast<PlowPhase>(plow.phase)};
    EnergyLedgerV2 l{};
    r.get(l);
    s.ledger = {l.initialEnergy, l.injectedWork, l.collisionalDissipation, l.frictionalDissipation, l.lastInjectedPower,
                l.lastCollisionalPower, l.lastFrictionalPower};
    r.get(s.time);
    r.get(s.step);
    r.get(s.bedSurfaceHeight);
    r.get(s.bedPackingFraction);
    r.get(s.moundToeDistance);
    if (version >= 2) r.get(s.plowedSurfaceHeight);
    r.get(s.avalancheAngle);
    if (r.at != bytes.size()) throw StateFileError(path + ": " + std::to_string(bytes.size() - r.at) + " bytes past the state");
    return s;
}

}  // namespace

std::vector<char> stateFileBytes(const State& state) {
    RecordWriter w;
    stateRecords(w, state);
    const std::uint32_t version = kStateFileVersion;
    const std::uint64_t size = w.bytes.size(), sum = checksum(w.bytes.data(), w.bytes.size());
    std::vector<char> file(kHeaderBytes + w.bytes.size() + sizeof sum);
    char* at = file.data();
    std::memcpy(at, kMagic, sizeof kMagic);
    std::memcpy(at + sizeof kMagic, &version, sizeof version);
    std::memcpy(at + sizeof kMagic + sizeof version, &size, sizeof size);
    if (!w.bytes.empty()) std::memcpy(at + kHeaderBytes, w.bytes.data(), w.bytes.size());
    std::memcpy(at + kHeaderBytes + w.bytes.size(), &sum, sizeof sum);
    return file;
}

bool hasStateFileMagic(const std::string& bytes) {
    return bytes.size() >= sizeof kMagic && std::memcmp(bytes.data(), kMagic, sizeof kMagic) == 0;
}

State parseStateFile(const std::vector<char>& file, const std::string& path) {
    if (file.size() < kHeaderBytes || std::memcmp(file.data(), kMagic, sizeof kMagic) != 0)
        throw StateFileError(path + ": not a furrow state file");
    std::uint32_t version = 0;
    std::uint64_t size = 0;
    std::memcpy(&version, file.data() + sizeof kMagic, sizeof version);
    std::memcpy(&size, file.data() + sizeof kMagic + sizeof version, sizeof size);
    if (version < 1 || version > kStateFileVersion)
        throw StateFileError(path + ": state file version " + std::to_string(version) + "; this furrow reads versions 1 to " +
                             std::to_string(kStateFileVersion) +
                             (version > kStateFileVersion ? " (written by a newer furrow)" : ""));
    // The declared payload against the bytes there are, before anything is allocated.
    const std::size_t available = file.size() - kHeaderBytes;
    if (available < sizeof(std::uint64_t) || size != available - sizeof(std::uint64_t))
        throw StateFileError(path + ": the header declares " + std::to_string(size) + " bytes of state, the file holds " +
                             std::to_string(available >= 8 ? available - 8 : 0) + " (truncated or corrupt state file)");
    const char* payload = file.data() + kHeaderBytes;
    std::uint64_t sum = 0;
    std::memcpy(&sum, payload + size, sizeof sum);
    if (sum != checksum(payload, size)) throw StateFileError(path + ": checksum mismatch (corrupt state file)");
    const Bytes bytes{payload, static_cast<std::size_t>(size)};
    State state;
    if (version < 3) {
        state = readLegacy(bytes, path, version);
    } else {
        auto records = splitRecords(bytes, path);
        RecordReader reader{records, path, version};
        stateRecords(reader, state);
        for (const auto& [name, record] : records)
            if (!record.read)
                throw StateFileError(path + ": state file version " + std::to_string(version) +
                                     " has a field this furrow does not know ('" + name + "')");
    }
    try {
        checkStateArrays(state);
    } catch (const StateError& error) {
        throw StateFileError(path + ": state file version " + std::to_string(version) + ": " + error.what());
    }
    return state;
}

void saveState(const State& state, const std::string& path) {
    const std::vector<char> file = stateFileBytes(state);
    const std::string partial = path + ".partial";
    {
        std::ofstream out(partial, std::ios::binary | std::ios::trunc);
        if (!out) throw StateFileError("cannot write " + partial + ": check that the folder exists and is writable");
        out.write(file.data(), static_cast<std::streamsize>(file.size()));
        out.flush();
        if (!out) throw StateFileError("failed writing " + partial + " (disk full?)");
    }
    if (std::rename(partial.c_str(), path.c_str()) != 0)
        throw StateFileError("cannot rename " + partial + " to " + path);
}

State loadState(const std::string& path) {
    std::error_code ec;
    const auto fileSize = std::filesystem::file_size(path, ec);
    if (ec) throw StateFileError(path + ": cannot open state file (" + ec.message() + ")");
    if (fileSize > kMaxStateFileBytes)
        throw StateFileError(path + ": " + std::to_string(fileSize) + " bytes, larger than any state furrow writes");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw StateFileError(path + ": cannot open state file");
    std::vector<char> file(static_cast<std::size_t>(fileSize));
    if (!file.empty()) in.read(file.data(), static_cast<std::streamsize>(file.size()));
    if (static_cast<std::uint64_t>(in.gcount()) != fileSize) throw StateFileError(path + ": cannot read the state file");
    return parseStateFile(file, path);
}

}  // namespace furrow
