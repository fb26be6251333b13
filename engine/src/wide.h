// furrow — a thin wide-number layer: the contact law (pair_law.h) is written once against it.
//
// After Box2D v3's b2FloatW (src/contact_solver.c): a "wide" type holds one value per lane, and the
// law uses only the operations below, each of which is one IEEE operation per lane with the same
// rounding in every back end. With -ffp-contract=off (CMakeLists.txt: no fused multiply-add) the
// scalar and the AVX2 instantiations then give the same bits lane by lane (tests/test_contact_law.cpp).
//
// Back ends:
//   double   one lane, the plain type (its mask is bool)
//   Double4  four doubles in an AVX2 register (its mask is Double4Mask)
// A float back end (float, and an eight-lane Float8 on __m256) needs the same set of functions:
// minOf/maxOf with the x86 rule, select, absOf, copySign, sqrtOf, roundToNearest, anyLane, and the WideOps loads.
//
// minOf/maxOf follow the x86 instructions (minpd/maxpd), not std::min/std::max: maxOf(a, b) is
// (a > b ? a : b), so a NaN or a signed zero gives the same lane in every back end.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace furrow {

// ---------------------------------------------------------------------------------------------
// One lane: double.

inline double minOf(double a, double b) { return a < b ? a : b; }
inline double maxOf(double a, double b) { return a > b ? a : b; }
inline double select(bool mask, double ifTrue, double ifFalse) { return mask ? ifTrue : ifFalse; }
inline double absOf(double a) { return std::fabs(a); }
inline double copySign(double magnitude, double sign) { return std::copysign(magnitude, sign); }
inline double sqrtOf(double a) { return std::sqrt(a); }
inline bool anyLane(bool mask) { return mask; }
/// Round to the nearest integer, ties to even (the default rounding mode, as _MM_FROUND_TO_NEAREST_INT).
inline double roundToNearest(double a) { return std::nearbyint(a); }

/// Loads, stores and broadcasts for a wide type W; lanes are consecutive pairs or bodies.
template <class W>
struct WideOps;

template <>
struct WideOps<double> {
    using Mask = bool;
    static constexpr int lanes = 1;
    static double splat(double value) { return value; }
    static double load(const double* p) { return *p; }
    static void store(double* p, double value) { *p = value; }
    /// base[index[0]]: the lane's value of a per-body array.
    static double gather(const double* base, const std::int32_t* index) { return base[*index]; }
    /// 1.0 where mask is set, else 0.0 (a contact count that sums like the rest).
    static double count(bool mask) { return mask ? 1.0 : 0.0; }
    /// Lanes whose index is at least first (e.g. the partner is a plow disk).
    static bool atLeast(const std::int32_t* index, std::int32_t first) { return *index >= first; }
    /// The lanes' sum, in lane order.
    static double sumLanes(double value) { return value; }
    static double maxLanes(double value) { return value; }
};

#if defined(__AVX2__)
// ---------------------------------------------------------------------------------------------
// Four lanes: AVX2 doubles.

/// A lane mask: all bits set where true (as _mm256_cmp_pd gives it).
struct Double4Mask {
    __m256d bits;
};

struct Double4 {
    __m256d v;
    Double4() = default;
    Double4(__m256d value) : v(value) {}  // NOLINT: implicit from the register
    Double4(double value) : v(_mm256_set1_pd(value)) {}  // NOLINT: broadcast, as a scalar literal
};

inline Double4 operator+(Double4 a, Double4 b) { return _mm256_add_pd(a.v, b.v); }
inline Double4 operator-(Double4 a, Double4 b) { return _mm256_sub_pd(a.v, b.v); }
inline Double4 operator*(Double4 a, Double4 b) { return _mm256_mul_pd(a.v, b.v); }
inline Double4 operator/(Double4 a, Double4 b) { return _mm256_div_pd(a.v, b.v); }
inline Double4 operator-(Double4 a) { return _mm256_xor_pd(a.v, _mm256_set1_pd(-0.0)); }
inline Double4& operator+=(Double4& a, Double4 b) { return a = a + b; }
inline Double4& operator-=(Double4& a, Double4 b) { return a = a - b; }
inline Double4Mask operator<(Double4 a, Double4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LT_OQ)}; }
inline Double4Mask operator>(Double4 a, Double4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)}; }
inline Double4Mask operator<=(Double4 a, Double4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LE_OQ)}; }
inline Double4Mask operator>=(Double4 a, Double4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_GE_OQ)}; }
inline Double4Mask operator&&(Double4Mask a, Double4Mask b) { return {_mm256_and_pd(a.bits, b.bits)}; }
inline Double4Mask operator||(Double4Mask a, Double4Mask b) { return {_mm256_or_pd(a.bits, b.bits)}; }
inline Double4Mask operator!(Double4Mask a) {
    return {_mm256_xor_pd(a.bits, _mm256_castsi256_pd(_mm256_set1_epi64x(-1)))};
}

inline Double4 minOf(Double4 a, Double4 b) { return _mm256_min_pd(a.v, b.v); }
inline Double4 maxOf(Double4 a, Double4 b) { return _mm256_max_pd(a.v, b.v); }
inline Double4 select(Double4Mask mask, Double4 ifTrue, Double4 ifFalse) {
    return _mm256_blendv_pd(ifFalse.v, ifTrue.v, mask.bits);
}
inline Double4 absOf(Double4 a) { return _mm256_andnot_pd(_mm256_set1_pd(-0.0), a.v); }
inline Double4 copySign(Double4 magnitude, Double4 sign) {
    const __m256d signBit = _mm256_set1_pd(-0.0);
    return _mm256_or_pd(_mm256_andnot_pd(signBit, magnitude.v), _mm256_and_pd(signBit, sign.v));
}
inline Double4 sqrtOf(Double4 a) { return _mm256_sqrt_pd(a.v); }
inline bool anyLane(Double4Mask mask) { return _mm256_movemask_pd(mask.bits) != 0; }
inline Double4 roundToNearest(Double4 a) { return _mm256_round_pd(a.v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }

template <>
struct WideOps<Double4> {
    using Mask = Double4Mask;
    static constexpr int lanes = 4;
    static Double4 splat(double value) { return _mm256_set1_pd(value); }
    static Double4 load(const double* p) { return _mm256_loadu_pd(p); }
    static void store(double* p, Double4 value) { _mm256_storeu_pd(p, value.v); }
    static Double4 gather(const double* base, const std::int32_t* index) {
        const __m128i lanes4 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(index));
        // The masked form: GCC 12 warns about the plain one's undefined source register.
        return _mm256_mask_i32gather_pd(_mm256_setzero_pd(), base, lanes4,
                                        _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), 8);
    }
    static Double4 count(Double4Mask mask) { return _mm256_and_pd(mask.bits, _mm256_set1_pd(1.0)); }
    static Double4Mask atLeast(const std::int32_t* index, std::int32_t first) {
        const __m128i lanes4 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(index));
        const __m128i below = _mm_cmpgt_epi32(_mm_set1_epi32(first), lanes4);
        return !Double4Mask{_mm256_castsi256_pd(_mm256_cvtepi32_epi64(below))};
    }
    static double sumLanes(Double4 value) {
        alignas(32) double lane[4];
        _mm256_store_pd(lane, value.v);
        return ((lane[0] + lane[1]) + lane[2]) + lane[3];
    }
    static double maxLanes(Double4 value) {
        alignas(32) double lane[4];
        _mm256_store_pd(lane, value.v);
        return maxOf(maxOf(maxOf(lane[0], lane[1]), lane[2]), lane[3]);
    }
};

/// The widest back end this build has for double.
using WideDouble = Double4;
#else
using WideDouble = double;
#endif

}  // namespace furrow
