#include "bed_file.h"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

namespace furrow {

namespace {

constexpr char kMagic[8] = {'F', 'U', 'R', 'R', 'O', 'W', 'S', 'T'};
constexpr std::uint32_t kVersion = 2;

std::uint64_t checksum(const std::vector<char>& bytes) {
    std::uint64_t value = 1469598103934665603ull;
    for (char c : bytes) {
        value ^= static_cast<unsigned char>(c);
        value *= 1099511628211ull;
    }
    return value;
}

struct Writer {
    std::vector<char> bytes;
    template <class T>
    void add(const T& v) {
        const char* p = reinterpret_cast<const char*>(&v);
        bytes.insert(bytes.end(), p, p + sizeof v);
    }
    template <class T>
    void array(const std::vector<T>& v) {
        add(static_cast<std::uint64_t>(v.size()));
        const char* p = reinterpret_cast<const char*>(v.data());
        bytes.insert(bytes.end(), p, p + v.size() * sizeof(T));
    }
};

struct Reader {
    const std::vector<char>& bytes;
    size_t at = 0;
    const std::string& path;
    std::uint32_t version = kVersion;
    void need(size_t size) {
        if (at + size > bytes.size()) throw StateFileError(path + ": truncated state file");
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
        if (size > bytes.size()) throw StateFileError(path + ": corrupt array length");
        need(size * sizeof(T));
        v.resize(size);
        std::memcpy(v.data(), bytes.data() + at, size * sizeof(T));
        at += size * sizeof(T);
    }
};

/// Whether the file being read has the fields added in format version `since`.
template <class Archive>
bool has(const Archive& a, std::uint32_t since) {
    if constexpr (std::is_same_v<Archive, Reader>) return a.version >= since;
    else return true;
}

template <class Archive, class S>
void fields(Archive& a, S& s) {
    auto scalar = [&](auto& v) {
        if constexpr (std::is_same_v<Archive, Writer>) a.add(v);
        else a.get(v);
    };
    scalar(s.grainCount);
    scalar(s.floorCount);
    scalar(s.plowDiskCount);
    for (auto* v : {&s.x, &s.y, &s.vx, &s.vy, &s.spin, &s.radius, &s.fx, &s.fy, &s.torque, &s.plowDiskArc,
                    &s.wallSpringStretch})
        a.array(*v);
    a.array(s.grainId);
    a.array(s.contactHistory);
    if (has(a, 2)) {  // version 2: the neighbour list's build references (exact resume)
        a.array(s.listReferenceX);
        a.array(s.listReferenceY);
        scalar(s.listReferencePlowX);
        scalar(s.listReferencePlowY);
        scalar(s.listBuilds);
    }
    scalar(s.plow);
    scalar(s.ledger);
    scalar(s.time);
    scalar(s.step);
    scalar(s.bedSurfaceHeight);
    scalar(s.bedPackingFraction);
    scalar(s.moundToeDistance);
    if (has(a, 2)) scalar(s.plowedSurfaceHeight);
    scalar(s.avalancheAngle);
}

}  // namespace

void saveState(const State& state, const std::string& path) {
    Writer w;
    fields(w, const_cast<State&>(state));
    const std::string partial = path + ".partial";
    {
        std::ofstream out(partial, std::ios::binary | std::ios::trunc);
        if (!out) throw StateFileError("cannot write " + partial + ": check that the folder exists and is writable");
        out.write(kMagic, sizeof kMagic);
        const std::uint32_t version = kVersion;
        const std::uint64_t size = w.bytes.size(), sum = checksum(w.bytes);
        out.write(reinterpret_cast<const char*>(&version), sizeof version);
        out.write(reinterpret_cast<const char*>(&size), sizeof size);
        out.write(w.bytes.data(), static_cast<std::streamsize>(w.bytes.size()));
        out.write(reinterpret_cast<const char*>(&sum), sizeof sum);
        out.flush();
        if (!out) throw StateFileError("failed writing " + partial + " (disk full?)");
    }
    if (std::rename(partial.c_str(), path.c_str()) != 0)
        throw StateFileError("cannot rename " + partial + " to " + path);
}

State loadState(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw StateFileError(path + ": cannot open state file");
    char magic[8];
    std::uint32_t version = 0;
    std::uint64_t size = 0;
    in.read(magic, sizeof magic);
    in.read(reinterpret_cast<char*>(&version), sizeof version);
    in.read(reinterpret_cast<char*>(&size), sizeof size);
    if (!in || std::memcmp(magic, kMagic, sizeof kMagic) != 0)
        throw StateFileError(path + ": not a furrow state file");
    if (version < 1 || version > kVersion)
        throw StateFileError(path + ": state file version " + std::to_string(version) + ", this furrow reads 1 to " +
                             std::to_string(kVersion));
    if (size > (1ull << 34)) throw StateFileError(path + ": corrupt header");
    std::vector<char> bytes(size);
    in.read(bytes.data(), static_cast<std::streamsize>(size));
    std::uint64_t sum = 0;
    in.read(reinterpret_cast<char*>(&sum), sizeof sum);
    if (!in) throw StateFileError(path + ": truncated state file");
    if (sum != checksum(bytes)) throw StateFileError(path + ": checksum mismatch (corrupt state file)");
    State state;
    Reader r{bytes, 0, path, version};
    fields(r, state);
    const size_t bodies = static_cast<size_t>(state.bodyCount());
    if (state.grainCount < 0 || state.x.size() != bodies || state.grainId.size() != static_cast<size_t>(state.grainCount))
        throw StateFileError(path + ": inconsistent body counts");
    return state;
}

}  // namespace furrow
