// furrow — adaptive activity's helpers shared by the stages (the layer itself: world_impl.h, Activity).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "wide.h"
#include "world_impl.h"

namespace furrow {

/// Calls run(begin, end) for each run [begin, end) of consecutive grains of a chunk's awake grains, made
/// with its awake list (Activity::chunkRuns), so a stage can treat each run as a range.
template <class Run>
void forEachRun(const GrainRuns& runs, Run&& run) {
    const std::int32_t* bound = runs.bounds.data();
    for (size_t k = 0; k < runs.bounds.size(); k += 2) run(bound[k], bound[k + 1]);
}

/// A grain's quiet counter after a step at this speed (v, w r): one more step below the sleep speed,
/// up to the hold time, or 0 (sleepStage from v(n), the kick's loop from v(n+1)).
inline std::int32_t quietStepsAfter(double vx, double vy, double rollingSpeed, double quietSpeed2, std::int32_t quiet,
                                    std::int32_t hold) {
    const double speed2 = vx * vx + vy * vy + rollingSpeed * rollingSpeed;
    return speed2 < quietSpeed2 ? std::min(quiet + 1, hold) : 0;
}

/// A lane mask from one bool per lane.
template <class W>
typename WideOps<W>::Mask laneMask(const bool* lane);

template <>
inline bool laneMask<double>(const bool* lane) {
    return lane[0];
}

template <>
inline bool laneMask<float>(const bool* lane) {
    return lane[0];
}

#if defined(__AVX2__)
template <>
inline Double4Mask laneMask<Double4>(const bool* lane) {
    return {_mm256_castsi256_pd(_mm256_set_epi64x(lane[3] ? -1 : 0, lane[2] ? -1 : 0, lane[1] ? -1 : 0, lane[0] ? -1 : 0))};
}

template <>
inline Float8Mask laneMask<Float8>(const bool* lane) {
    return {_mm256_castsi256_ps(_mm256_set_epi32(lane[7] ? -1 : 0, lane[6] ? -1 : 0, lane[5] ? -1 : 0, lane[4] ? -1 : 0,
                                                 lane[3] ? -1 : 0, lane[2] ? -1 : 0, lane[1] ? -1 : 0, lane[0] ? -1 : 0))};
}
#endif

#if defined(__AVX512F__) && defined(__AVX512DQ__) && defined(__AVX512VL__)
template <>
inline Double8Mask laneMask<Double8>(const bool* lane) {
    unsigned bits = 0;
    for (int k = 0; k < 8; ++k) bits |= lane[k] ? 1u << k : 0u;
    return {static_cast<__mmask8>(bits)};
}

template <>
inline Float16Mask laneMask<Float16>(const bool* lane) {
    unsigned bits = 0;
    for (int k = 0; k < 16; ++k) bits |= lane[k] ? 1u << k : 0u;
    return {static_cast<__mmask16>(bits)};
}
#endif

/// The awake bits of a word of eight lanes' flags (a byte a lane): bit k set if lane k's byte has
/// Activity::kAwake. Bit 0 of byte k lands on bit 56 + k; the product's other terms land on distinct
/// bits below 56 or past 63, so nothing carries into the top byte.
inline std::uint32_t awakeBitsOfWord(std::uint64_t word) {
    static_assert(Activity::kAwake == 1, "the awake flag is bit 0 of a lane's byte");
    return static_cast<std::uint32_t>(((word & 0x0101010101010101ull) * 0x0102040810204080ull) >> 56);
}

/// The lanes of pairs [p, p + lanes) whose law is evaluated (an awake or fresh end) and whose results
/// are summed (an awake end). Returns whether any lane is evaluated.
/// The lanes' flags (of both ends, OR-ed) go into 64-bit words, a byte a lane, and the awake bits come out
/// of a word by one multiplication: no array of bools, whose bytes GCC spilled in the AVX-512 kernel and
/// read back as wider words (a failed store-to-load forwarding once a block: ~16 % of that kernel's
/// samples on the mound).
template <class W>
bool pairActivityLanes(const std::uint8_t* flags, const std::int32_t* row, const std::int32_t* partner,
                       typename WideOps<W>::Mask& summed) {
    constexpr int lanes = WideOps<W>::lanes;
    std::uint64_t any = 0;
    std::uint32_t awake = 0;
    for (int first = 0; first < lanes; first += 8) {
        std::uint64_t word = 0;
        for (int k = 0; k < 8 && first + k < lanes; ++k)
            word |= std::uint64_t{static_cast<std::uint8_t>(flags[row[first + k]] | flags[partner[first + k]])} << (8 * k);
        any |= word;
        awake |= awakeBitsOfWord(word) << first;
    }
    summed = WideOps<W>::maskOfBits(awake);
    return any != 0;
}

/// The same from the pairs' own flags at pairs [p, p + lanes) (Activity::pairFlags: both ends' flags
/// OR-ed, a byte a pair): one load of eight bytes a word, where the above loads two indices and two
/// flags a lane.
template <class W>
bool pairActivityLanes(const std::uint8_t* pairFlags, std::int32_t p, typename WideOps<W>::Mask& summed) {
    constexpr int lanes = WideOps<W>::lanes;
    std::uint64_t any = 0;
    std::uint32_t awake = 0;
    for (int first = 0; first < lanes; first += 8) {
        std::uint64_t word = 0;
        if constexpr (lanes >= 8) {
            std::memcpy(&word, pairFlags + p + first, 8);
        } else {
            for (int k = 0; k < lanes; ++k) word |= std::uint64_t{pairFlags[p + k]} << (8 * k);
        }
        any |= word;
        awake |= awakeBitsOfWord(word) << first;
    }
    summed = WideOps<W>::maskOfBits(awake);
    return any != 0;
}

/// The lanes of grains [i, i + lanes) that are awake.
template <class W>
typename WideOps<W>::Mask awakeLanes(const std::uint8_t* flags, int i) {
    constexpr int lanes = WideOps<W>::lanes;
    bool awake[lanes];
    for (int k = 0; k < lanes; ++k) awake[k] = (flags[i + k] & Activity::kAwake) != 0;
    return laneMask<W>(awake);
}

}  // namespace furrow
