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
//   float    one lane in single precision ([numerics] precision = "float"; below)
//   Float8   eight floats in an AVX2 register: twice the pairs per instruction
// Every back end has the same set: minOf/maxOf with the x86 rule, select, absOf, copySign, sqrtOf,
// roundToNearest, anyLane, and WideOps (loads from and stores to double arrays, gathers, the position
// difference, lane sums accumulated in WideOps<W>::Sum, lane maxima folded into WideOps<W>::Fold, a mask
// from one bit a lane: maskOfBits).
// Double8 and Float16 (AVX-512, at the end) exist only in the AVX-512 kernel's translation unit.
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

// The instruction set this translation unit is built for names an inline namespace around every wide
// type and everything written against them (wide.h, pair_law.h, pair_kernel.h): the AVX-512 kernel's unit
// (contacts_avx512.cpp, built with -mavx512f -mavx512dq -mavx512vl) defines it as isa_avx512 before its
// includes, so its copies of the inline functions and templates (e.g. contactLaw<false, Double4>) are other
// symbols than the AVX2 build's and the linker cannot hand an AVX-512 copy to a machine without it.
#ifndef FURROW_ISA_NAMESPACE
#define FURROW_ISA_NAMESPACE isa_default
#endif

namespace furrow {
inline namespace FURROW_ISA_NAMESPACE {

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

/// What the back ends without BodyRecords loads keep of them: nothing.
struct NoRecords {};

/// Loads, stores and broadcasts for a wide type W; lanes are consecutive pairs or bodies.
template <class W>
struct WideOps;

template <>
struct WideOps<double> {
    using Mask = bool;
    using Lane = double;  ///< one lane's type
    using Sum = double;  ///< what a run's lane sums accumulate in
    static constexpr bool bodyRecords = false;  ///< loadRecords, recordField (AVX-512 only)
    using Records = NoRecords;
    using Fold = double;  ///< what a run's lane maxima fold into (lane k holds the max of its lanes k)
    static constexpr int lanes = 1;
    /// The mask whose lane k is bit k of bits (activity.h's flag test).
    static bool maskOfBits(std::uint32_t bits) { return (bits & 1u) != 0; }
    static double splat(double value) { return value; }
    static double load(const double* p) { return *p; }
    /// A float buffer's value, widened (exactly).
    static double load(const float* p) { return static_cast<double>(*p); }
    static void store(double* p, double value) { *p = value; }
    /// base[index[0]]: the lane's value of a per-body array.
    static double gather(const double* base, const std::int32_t* index) { return base[*index]; }
    /// base[i] - base[j], minus `length` times the nearest integer of that over length (the periodic
    /// image; length 0: none).
    static double difference(const double* base, const std::int32_t* i, const std::int32_t* j, double length,
                             double invLength) {
        double d = base[*i] - base[*j];
        if (length > 0) d = d - length * roundToNearest(d * invLength);
        return d;
    }
    static void accumulate(double& sum, double value) { sum += value; }
    /// 1.0 where mask is set, else 0.0 (a contact count that sums like the rest).
    static double count(bool mask) { return mask ? 1.0 : 0.0; }
    /// Lanes whose index is at least first (e.g. the partner is a plow disk).
    static bool atLeast(const std::int32_t* index, std::int32_t first) { return *index >= first; }
    /// The lanes' sum, in lane order.
    static double sumLanes(double value) { return value; }
    static double maxLanes(double value) { return value; }
    static void foldMax(double& fold, double value) { fold = maxOf(fold, value); }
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
    using Lane = double;
    using Sum = Double4;
    using Fold = Double4;
    static constexpr bool bodyRecords = false;  ///< loadRecords, recordField (AVX-512 only)
    using Records = NoRecords;
    static constexpr int lanes = 4;
    static Double4Mask maskOfBits(std::uint32_t bits) {
        const __m256i lane = _mm256_set_epi64x(8, 4, 2, 1);
        return {_mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x(bits), lane), lane))};
    }
    static Double4 splat(double value) { return _mm256_set1_pd(value); }
    static Double4 load(const double* p) { return _mm256_loadu_pd(p); }
    /// Four values of a float buffer, widened (exactly).
    static Double4 load(const float* p) { return _mm256_cvtps_pd(_mm_loadu_ps(p)); }
    static void store(double* p, Double4 value) { _mm256_storeu_pd(p, value.v); }
    static Double4 gather(const double* base, const std::int32_t* index) {
        const __m128i lanes4 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(index));
        // The masked form: GCC 12 warns about the plain one's undefined source register.
        return _mm256_mask_i32gather_pd(_mm256_setzero_pd(), base, lanes4,
                                        _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), 8);
    }
    static Double4 difference(const double* base, const std::int32_t* i, const std::int32_t* j, double length,
                              double invLength) {
        Double4 d = gather(base, i) - gather(base, j);
        if (length > 0) d = d - Double4(length) * roundToNearest(d * Double4(invLength));
        return d;
    }
    static void accumulate(Double4& sum, Double4 value) { sum += value; }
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
    static void foldMax(Double4& fold, Double4 value) { fold = maxOf(fold, value); }
};

/// The widest back end this build has for double.
using WideDouble = Double4;
#else
using WideDouble = double;
#endif

// ---------------------------------------------------------------------------------------------
// The float back ends ([numerics] precision = "float"): the law's arithmetic in single precision.
// What is float and what is not (docs/MODEL.md, "Precision"):
//   float   the law itself (distance, normal, overlap, normal and tangential forces, elastic energy),
//           evaluated eight pairs per instruction; its inputs (radii, velocities, spins) are rounded to
//           float once per evaluation into per-body copies (FloatPairInputs, world_impl.h) and gathered
//           eight at a time (adaptive activity gathers the doubles and rounds them: the same values),
//           the spring's stretch is loaded from double and rounded.
//   double  the positions and their differences: x_i - x_j is formed (and wrapped into the periodic
//           image) in double and only then rounded, because a float position near x = 500 d is good
//           only to ulp(500)/2 = 1.5e-5 d, a fifth of a resting overlap (~8e-5 d). The pair buffers hold
//           the float results (PairResults<float>, world_impl.h: store(float*, W)); their readers widen
//           them (load(const float*), exact), so the per-body sums, the powers and the ledger are double
//           arithmetic on them (the stretch is stored in double but was last computed in float), and the
//           lane sums of a run (elastic energy, injected power, contacts) add up in double
//           (WideOps<W>::Sum). The flat wall's law (integrate.cpp) stays double: it is one per grain.

inline float minOf(float a, float b) { return a < b ? a : b; }
inline float maxOf(float a, float b) { return a > b ? a : b; }
inline float select(bool mask, float ifTrue, float ifFalse) { return mask ? ifTrue : ifFalse; }
inline float absOf(float a) { return std::fabs(a); }
inline float copySign(float magnitude, float sign) { return std::copysign(magnitude, sign); }
inline float sqrtOf(float a) { return std::sqrt(a); }
inline float roundToNearest(float a) { return std::nearbyint(a); }

template <>
struct WideOps<float> {
    using Mask = bool;
    using Lane = float;
    using Sum = double;
    using Fold = float;
    static constexpr bool bodyRecords = false;  ///< loadRecords, recordField (AVX-512 only)
    using Records = NoRecords;
    static constexpr int lanes = 1;
    static bool maskOfBits(std::uint32_t bits) { return (bits & 1u) != 0; }
    static float splat(double value) { return static_cast<float>(value); }
    static float load(const double* p) { return static_cast<float>(*p); }
    static void store(double* p, float value) { *p = value; }
    static void store(float* p, float value) { *p = value; }
    static float gather(const double* base, const std::int32_t* index) { return static_cast<float>(base[*index]); }
    /// base[index[0]] of a float copy (FloatPairInputs).
    static float gather(const float* base, const std::int32_t* index) { return base[*index]; }
    /// base[i] - base[j] formed in double, minus `length` times the nearest integer of that over length
    /// (length 0: no periodic image), then rounded to float.
    static float difference(const double* base, const std::int32_t* i, const std::int32_t* j, double length,
                            double invLength) {
        double d = base[*i] - base[*j];
        if (length > 0) d = d - length * std::nearbyint(d * invLength);
        return static_cast<float>(d);
    }
    static float count(bool mask) { return mask ? 1.0f : 0.0f; }
    static bool atLeast(const std::int32_t* index, std::int32_t first) { return *index >= first; }
    static void accumulate(double& sum, float value) { sum += static_cast<double>(value); }
    static double sumLanes(double value) { return value; }
    static double maxLanes(float value) { return value; }
    static void foldMax(float& fold, float value) { fold = maxOf(fold, value); }
};

#if defined(__AVX2__)
/// A lane mask of eight floats: all bits set where true.
struct Float8Mask {
    __m256 bits;
};

struct Float8 {
    __m256 v;
    Float8() = default;
    Float8(__m256 value) : v(value) {}  // NOLINT: implicit from the register
    Float8(float value) : v(_mm256_set1_ps(value)) {}  // NOLINT: broadcast, as a scalar literal
};

inline Float8 operator+(Float8 a, Float8 b) { return _mm256_add_ps(a.v, b.v); }
inline Float8 operator-(Float8 a, Float8 b) { return _mm256_sub_ps(a.v, b.v); }
inline Float8 operator*(Float8 a, Float8 b) { return _mm256_mul_ps(a.v, b.v); }
inline Float8 operator/(Float8 a, Float8 b) { return _mm256_div_ps(a.v, b.v); }
inline Float8 operator-(Float8 a) { return _mm256_xor_ps(a.v, _mm256_set1_ps(-0.0f)); }
inline Float8& operator+=(Float8& a, Float8 b) { return a = a + b; }
inline Float8& operator-=(Float8& a, Float8 b) { return a = a - b; }
inline Float8Mask operator<(Float8 a, Float8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LT_OQ)}; }
inline Float8Mask operator>(Float8 a, Float8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_GT_OQ)}; }
inline Float8Mask operator<=(Float8 a, Float8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LE_OQ)}; }
inline Float8Mask operator>=(Float8 a, Float8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_GE_OQ)}; }
inline Float8Mask operator&&(Float8Mask a, Float8Mask b) { return {_mm256_and_ps(a.bits, b.bits)}; }
inline Float8Mask operator||(Float8Mask a, Float8Mask b) { return {_mm256_or_ps(a.bits, b.bits)}; }
inline Float8Mask operator!(Float8Mask a) {
    return {_mm256_xor_ps(a.bits, _mm256_castsi256_ps(_mm256_set1_epi32(-1)))};
}

inline Float8 minOf(Float8 a, Float8 b) { return _mm256_min_ps(a.v, b.v); }
inline Float8 maxOf(Float8 a, Float8 b) { return _mm256_max_ps(a.v, b.v); }
inline Float8 select(Float8Mask mask, Float8 ifTrue, Float8 ifFalse) {
    return _mm256_blendv_ps(ifFalse.v, ifTrue.v, mask.bits);
}
inline Float8 absOf(Float8 a) { return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), a.v); }
inline Float8 copySign(Float8 magnitude, Float8 sign) {
    const __m256 signBit = _mm256_set1_ps(-0.0f);
    return _mm256_or_ps(_mm256_andnot_ps(signBit, magnitude.v), _mm256_and_ps(signBit, sign.v));
}
inline Float8 sqrtOf(Float8 a) { return _mm256_sqrt_ps(a.v); }
inline bool anyLane(Float8Mask mask) { return _mm256_movemask_ps(mask.bits) != 0; }
inline Float8 roundToNearest(Float8 a) { return _mm256_round_ps(a.v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC); }

/// Two Double4 halves (lanes 0-3, 4-7) rounded to one Float8, and back.
inline Float8 narrow(Double4 low, Double4 high) {
    return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm256_cvtpd_ps(low.v)), _mm256_cvtpd_ps(high.v), 1);
}
inline Double4 widenLow(Float8 a) { return _mm256_cvtps_pd(_mm256_castps256_ps128(a.v)); }
inline Double4 widenHigh(Float8 a) { return _mm256_cvtps_pd(_mm256_extractf128_ps(a.v, 1)); }

template <>
struct WideOps<Float8> {
    using Mask = Float8Mask;
    using Lane = float;
    using Sum = Double4;
    using Fold = Float8;
    static constexpr bool bodyRecords = false;  ///< loadRecords, recordField (AVX-512 only)
    using Records = NoRecords;
    static constexpr int lanes = 8;
    static Float8Mask maskOfBits(std::uint32_t bits) {
        const __m256i lane = _mm256_set_epi32(128, 64, 32, 16, 8, 4, 2, 1);
        return {_mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(static_cast<int>(bits)), lane), lane))};
    }
    static Float8 splat(double value) { return _mm256_set1_ps(static_cast<float>(value)); }
    static Float8 load(const double* p) { return narrow(WideOps<Double4>::load(p), WideOps<Double4>::load(p + 4)); }
    static void store(double* p, Float8 value) {
        WideOps<Double4>::store(p, widenLow(value));
        WideOps<Double4>::store(p + 4, widenHigh(value));
    }
    static void store(float* p, Float8 value) { _mm256_storeu_ps(p, value.v); }
    static Float8 gather(const double* base, const std::int32_t* index) {
        return narrow(WideOps<Double4>::gather(base, index), WideOps<Double4>::gather(base, index + 4));
    }
    /// Eight lanes of a float copy (FloatPairInputs) in one gather.
    static Float8 gather(const float* base, const std::int32_t* index) {
        const __m256i lanes8 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index));
        return _mm256_mask_i32gather_ps(_mm256_setzero_ps(), base, lanes8, _mm256_castsi256_ps(_mm256_set1_epi32(-1)), 4);
    }
    static Float8 difference(const double* base, const std::int32_t* i, const std::int32_t* j, double length,
                             double invLength) {
        auto half = [&](int k) {
            Double4 d = WideOps<Double4>::gather(base, i + k) - WideOps<Double4>::gather(base, j + k);
            if (length > 0) d = d - Double4(length) * roundToNearest(d * Double4(invLength));
            return d;
        };
        return narrow(half(0), half(4));
    }
    static Float8 count(Float8Mask mask) { return _mm256_and_ps(mask.bits, _mm256_set1_ps(1.0f)); }
    static Float8Mask atLeast(const std::int32_t* index, std::int32_t first) {
        const __m256i lanes8 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index));
        const __m256i below = _mm256_cmpgt_epi32(_mm256_set1_epi32(first), lanes8);
        return !Float8Mask{_mm256_castsi256_ps(below)};
    }
    static void accumulate(Double4& sum, Float8 value) { sum = (sum + widenLow(value)) + widenHigh(value); }
    static double sumLanes(Double4 value) { return WideOps<Double4>::sumLanes(value); }
    static double maxLanes(Float8 value) {
        alignas(32) float lane[8];
        _mm256_store_ps(lane, value.v);
        float largest = lane[0];
        for (int k = 1; k < 8; ++k) largest = maxOf(largest, lane[k]);
        return largest;
    }
    static void foldMax(Float8& fold, Float8 value) { fold = maxOf(fold, value); }
};

/// The widest back end this build has for float.
using WideFloat = Float8;
#else
using WideFloat = float;
#endif

#if defined(__AVX512F__) && defined(__AVX512DQ__) && defined(__AVX512VL__)
// ---------------------------------------------------------------------------------------------
// The AVX-512 back ends (built only in contacts_avx512.cpp, run where the CPU has AVX-512: furrow/simd.h):
// eight doubles (Double8) and sixteen floats (Float16) per instruction, with the same IEEE operation per
// lane as Double4 and Float8 (vminpd/vmaxpd, vsqrtpd, vrndscalepd to nearest even: the same rules), so a
// lane gives the same bits in either width. A wide block is two (four) narrower blocks side by side, and
// its lane sums fold into the narrower back end's accumulators in their order (Sum = Double4, Fold =
// Double4 / Float8: accumulate and foldMax add the lower half first), so a run's sums are those of the
// AVX2 run over the same pairs, bit for bit.

/// A lane mask of eight doubles: one bit per lane (an AVX-512 mask register).
struct Double8Mask {
    __mmask8 bits;
};

struct Double8 {
    __m512d v;
    Double8() = default;
    Double8(__m512d value) : v(value) {}  // NOLINT: implicit from the register
    Double8(double value) : v(_mm512_set1_pd(value)) {}  // NOLINT: broadcast, as a scalar literal
};

inline Double8 operator+(Double8 a, Double8 b) { return _mm512_add_pd(a.v, b.v); }
inline Double8 operator-(Double8 a, Double8 b) { return _mm512_sub_pd(a.v, b.v); }
inline Double8 operator*(Double8 a, Double8 b) { return _mm512_mul_pd(a.v, b.v); }
inline Double8 operator/(Double8 a, Double8 b) { return _mm512_div_pd(a.v, b.v); }
inline Double8 operator-(Double8 a) { return _mm512_xor_pd(a.v, _mm512_set1_pd(-0.0)); }
inline Double8& operator+=(Double8& a, Double8 b) { return a = a + b; }
inline Double8& operator-=(Double8& a, Double8 b) { return a = a - b; }
inline Double8Mask operator<(Double8 a, Double8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_LT_OQ)}; }
inline Double8Mask operator>(Double8 a, Double8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_GT_OQ)}; }
inline Double8Mask operator<=(Double8 a, Double8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_LE_OQ)}; }
inline Double8Mask operator>=(Double8 a, Double8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_GE_OQ)}; }
inline Double8Mask operator&&(Double8Mask a, Double8Mask b) { return {static_cast<__mmask8>(a.bits & b.bits)}; }
inline Double8Mask operator||(Double8Mask a, Double8Mask b) { return {static_cast<__mmask8>(a.bits | b.bits)}; }
inline Double8Mask operator!(Double8Mask a) { return {static_cast<__mmask8>(~a.bits)}; }

inline Double8 minOf(Double8 a, Double8 b) { return _mm512_min_pd(a.v, b.v); }
inline Double8 maxOf(Double8 a, Double8 b) { return _mm512_max_pd(a.v, b.v); }
inline Double8 select(Double8Mask mask, Double8 ifTrue, Double8 ifFalse) {
    return _mm512_mask_blend_pd(mask.bits, ifFalse.v, ifTrue.v);
}
inline Double8 absOf(Double8 a) { return _mm512_andnot_pd(_mm512_set1_pd(-0.0), a.v); }
inline Double8 copySign(Double8 magnitude, Double8 sign) {
    const __m512d signBit = _mm512_set1_pd(-0.0);
    return _mm512_or_pd(_mm512_andnot_pd(signBit, magnitude.v), _mm512_and_pd(signBit, sign.v));
}
inline Double8 sqrtOf(Double8 a) { return _mm512_sqrt_pd(a.v); }
inline bool anyLane(Double8Mask mask) { return mask.bits != 0; }
inline Double8 roundToNearest(Double8 a) {
    return _mm512_roundscale_pd(a.v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
}
inline Double4 lowHalf(Double8 a) { return _mm512_castpd512_pd256(a.v); }
inline Double4 highHalf(Double8 a) { return _mm512_extractf64x4_pd(a.v, 1); }

template <>
struct WideOps<Double8> {
    using Mask = Double8Mask;
    using Lane = double;
    using Sum = Double4;   ///< as two Double4 blocks: lanes 0-3, then 4-7
    using Fold = Double4;
    static constexpr bool bodyRecords = true;
    /// The lanes' bodies' BodyRecords, transposed: field f of lane k's body in field[f] lane k.
    struct Records {
        Double8 field[8];
    };
    static void loadRecords(const double* records, const std::int32_t* index, Records& out) {
        transposeRecords(records, index, out.field);
    }
    static Double8 recordField(const Records& r, int f) { return r.field[f]; }
    static Double8Mask maskOfBits(std::uint32_t bits) { return {static_cast<__mmask8>(bits)}; }
    /// The same fields (BodyRecords' first seven) from the bodies' arrays, if the lanes' bodies lie within
    /// eight consecutive ones (the row ends of a block: a row holds 2.5 pairs on average): one load and
    /// one permutation a field instead of eight records and a transposition. Returns false otherwise.
    /// (The loads read only up to the last lane's body, so nothing past the arrays' end.)
    static bool loadNearRecords(const double* const (&fields)[7], const std::int32_t* index, Records& out) {
        const std::int32_t first = index[0], span = index[7] - first;
        if (span >= 8) return false;
        const __m512i lane = _mm512_cvtepi32_epi64(
            _mm256_sub_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(index)), _mm256_set1_epi32(first)));
        const __mmask8 present = _cvtu32_mask8((2u << span) - 1);
        for (int f = 0; f < 7; ++f)
            out.field[f] = _mm512_permutexvar_pd(lane, _mm512_maskz_loadu_pd(present, fields[f] + first));
        return true;
    }
    /// The same fields of the partners (the j ends) from the bodies' arrays, if they lie within two windows
    /// of eight consecutive bodies: the eight after the block's first row grain (`firstRow`; its column's
    /// neighbours above) and the eight from the smallest partner outside those (the next column's): two
    /// loads and one two-source permutation a field instead of a gather (eight loads). Returns false
    /// otherwise. (The loads stop before `bodies`, the arrays' size.)
    static bool loadPartnerWindows(const double* const (&fields)[7], const std::int32_t* index, std::int32_t firstRow,
                                   std::int32_t bodies, Records& out) {
        const __m256i j = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index));
        const __m256i eight = _mm256_set1_epi32(8);
        const std::int32_t baseA = firstRow + 1;
        const __m256i offsetA = _mm256_sub_epi32(j, _mm256_set1_epi32(baseA));
        const __mmask8 inA = _mm256_cmp_epu32_mask(offsetA, eight, _MM_CMPINT_LT);
        auto present = [bodies](std::int32_t base) {  // the window's bodies before the arrays' end
            const std::int32_t room = bodies - base;
            return _cvtu32_mask8(room >= 8 ? 0xFFu : (1u << room) - 1u);
        };
        if (_cvtmask8_u32(inA) == 0xFFu) {
            const __m512i lane = _mm512_cvtepi32_epi64(offsetA);
            const __mmask8 loadA = present(baseA);
            for (int f = 0; f < 7; ++f) out.field[f] = _mm512_permutexvar_pd(lane, _mm512_maskz_loadu_pd(loadA, fields[f] + baseA));
            return true;
        }
        // The smallest partner outside window A (its lanes set to the largest int32 first).
        const __m256i other = _mm256_mask_blend_epi32(inA, j, _mm256_set1_epi32(0x7FFFFFFF));
        __m256i least = _mm256_min_epi32(other, _mm256_permute2x128_si256(other, other, 1));
        least = _mm256_min_epi32(least, _mm256_shuffle_epi32(least, _MM_SHUFFLE(1, 0, 3, 2)));
        least = _mm256_min_epi32(least, _mm256_shuffle_epi32(least, _MM_SHUFFLE(2, 3, 0, 1)));
        const std::int32_t baseB = _mm256_cvtsi256_si32(least);
        const __m256i offsetB = _mm256_sub_epi32(j, _mm256_set1_epi32(baseB));
        const __mmask8 inB = _mm256_cmp_epu32_mask(offsetB, eight, _MM_CMPINT_LT);
        if (_cvtmask8_u32(_kor_mask8(inA, inB)) != 0xFFu) return false;
        // Lanes in window A take their offset in it (0-7), the others 8 + their offset in window B.
        const __m512i lane = _mm512_cvtepi32_epi64(_mm256_mask_blend_epi32(inA, _mm256_add_epi32(offsetB, eight), offsetA));
        const __mmask8 loadA = present(baseA), loadB = present(baseB);
        for (int f = 0; f < 7; ++f)
            out.field[f] = _mm512_permutex2var_pd(_mm512_maskz_loadu_pd(loadA, fields[f] + baseA), lane,
                                                  _mm512_maskz_loadu_pd(loadB, fields[f] + baseB));
        return true;
    }
    /// Field f of the i ends minus that of the j ends, minus length times its nearest integer over length
    /// (the periodic image; length 0: none), as difference() forms it.
    static Double8 recordDifference(const Records& i, const Records& j, int f, double length, double invLength) {
        return minimumImage(i.field[f] - j.field[f], length, invLength);
    }
    /// d minus length times its nearest integer over length (the periodic image; length 0: d).
    static Double8 minimumImage(Double8 d, double length, double invLength) {
        if (length > 0) d = d - Double8(length) * roundToNearest(d * Double8(invLength));
        return d;
    }
    /// The eight lanes' bodies' records of eight doubles (64-byte aligned, BodyRecords), transposed:
    /// field f of lane k's body in out[f] lane k.
    static void transposeRecords(const double* records, const std::int32_t* index, Double8 out[8]) {
        __m512d row[8];
        for (int k = 0; k < 8; ++k) row[k] = _mm512_load_pd(records + 8 * static_cast<std::ptrdiff_t>(index[k]));
        transpose(row, out);
    }
    /// The gather's lines of the eight lanes' pairs p + k (GatherRecords, pair_kernel.h's
    /// storeGatherLines) from the pairs' stored results (F_x, F_y, F_t, n_x, n_y, F_n - k_n delta): the
    /// seven terms and 0 transposed into one line a lane, at slot (p + k) & mask.
    static void storeGatherLines(double* lines, std::int32_t p, std::int32_t mask, const Double8 (&result)[6]) {
        const Double8 tangential = result[2], damping = result[5];
        const __m512d fields[8] = {result[0].v,
                                   result[1].v,
                                   tangential.v,
                                   (damping * result[3]).v,
                                   (damping * result[4]).v,
                                   (-(tangential * result[4])).v,
                                   (tangential * result[3]).v,
                                   _mm512_setzero_pd()};
        Double8 line[8];
        transpose(fields, line);
        // The eight slots are consecutive unless the ring wraps inside them (once a lap of the ring).
        const std::int32_t first = p & mask;
        if (first <= mask - 7) {
            double* out = lines + 8 * static_cast<std::ptrdiff_t>(first);
            for (int k = 0; k < 8; ++k) _mm512_store_pd(out + 8 * k, line[k].v);
        } else {
            for (int k = 0; k < 8; ++k) _mm512_store_pd(lines + 8 * static_cast<std::ptrdiff_t>((p + k) & mask), line[k].v);
        }
    }
    /// An 8 x 8 transposition: value f of row[k] to value k of out[f] (24 shuffles).
    static void transpose(const __m512d (&row)[8], Double8 out[8]) {
        __m512d t[8];
        for (int k = 0; k < 4; ++k) {
            t[2 * k] = _mm512_unpacklo_pd(row[2 * k], row[2 * k + 1]);      // fields 0 2 4 6 of lanes 2k, 2k+1
            t[2 * k + 1] = _mm512_unpackhi_pd(row[2 * k], row[2 * k + 1]);  // fields 1 3 5 7
        }
        for (int odd = 0; odd < 2; ++odd) {
            const __m512d u0 = _mm512_shuffle_f64x2(t[odd], t[2 + odd], 0x88);      // fields (0|1), (4|5) of lanes 0-3
            const __m512d u1 = _mm512_shuffle_f64x2(t[odd], t[2 + odd], 0xDD);      // fields (2|3), (6|7) of lanes 0-3
            const __m512d u2 = _mm512_shuffle_f64x2(t[4 + odd], t[6 + odd], 0x88);  // the same of lanes 4-7
            const __m512d u3 = _mm512_shuffle_f64x2(t[4 + odd], t[6 + odd], 0xDD);
            out[0 + odd] = _mm512_shuffle_f64x2(u0, u2, 0x88);
            out[4 + odd] = _mm512_shuffle_f64x2(u0, u2, 0xDD);
            out[2 + odd] = _mm512_shuffle_f64x2(u1, u3, 0x88);
            out[6 + odd] = _mm512_shuffle_f64x2(u1, u3, 0xDD);
        }
    }
    static constexpr int lanes = 8;
    static Double8 splat(double value) { return _mm512_set1_pd(value); }
    static Double8 load(const double* p) { return _mm512_loadu_pd(p); }
    static Double8 load(const float* p) { return _mm512_cvtps_pd(_mm256_loadu_ps(p)); }
    static void store(double* p, Double8 value) { _mm512_storeu_pd(p, value.v); }
    static Double8 gather(const double* base, const std::int32_t* index) {
        return _mm512_i32gather_pd(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(index)), base, 8);
    }
    static Double8 difference(const double* base, const std::int32_t* i, const std::int32_t* j, double length,
                              double invLength) {
        return minimumImage(gather(base, i) - gather(base, j), length, invLength);
    }
    static void accumulate(Double4& sum, Double8 value) { sum = (sum + lowHalf(value)) + highHalf(value); }
    static Double8 count(Double8Mask mask) { return _mm512_maskz_mov_pd(mask.bits, _mm512_set1_pd(1.0)); }
    static Double8Mask atLeast(const std::int32_t* index, std::int32_t first) {
        const __m256i lanes8 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index));
        return {_mm256_cmp_epi32_mask(lanes8, _mm256_set1_epi32(first), _MM_CMPINT_NLT)};
    }
    static double sumLanes(Double4 value) { return WideOps<Double4>::sumLanes(value); }
    static void foldMax(Double4& fold, Double8 value) { fold = maxOf(maxOf(fold, lowHalf(value)), highHalf(value)); }
    static double maxLanes(Double4 value) { return WideOps<Double4>::maxLanes(value); }
};

/// A lane mask of sixteen floats: one bit per lane.
struct Float16Mask {
    __mmask16 bits;
};

struct Float16 {
    __m512 v;
    Float16() = default;
    Float16(__m512 value) : v(value) {}  // NOLINT: implicit from the register
    Float16(float value) : v(_mm512_set1_ps(value)) {}  // NOLINT: broadcast, as a scalar literal
};

inline Float16 operator+(Float16 a, Float16 b) { return _mm512_add_ps(a.v, b.v); }
inline Float16 operator-(Float16 a, Float16 b) { return _mm512_sub_ps(a.v, b.v); }
inline Float16 operator*(Float16 a, Float16 b) { return _mm512_mul_ps(a.v, b.v); }
inline Float16 operator/(Float16 a, Float16 b) { return _mm512_div_ps(a.v, b.v); }
inline Float16 operator-(Float16 a) { return _mm512_xor_ps(a.v, _mm512_set1_ps(-0.0f)); }
inline Float16& operator+=(Float16& a, Float16 b) { return a = a + b; }
inline Float16& operator-=(Float16& a, Float16 b) { return a = a - b; }
inline Float16Mask operator<(Float16 a, Float16 b) { return {_mm512_cmp_ps_mask(a.v, b.v, _CMP_LT_OQ)}; }
inline Float16Mask operator>(Float16 a, Float16 b) { return {_mm512_cmp_ps_mask(a.v, b.v, _CMP_GT_OQ)}; }
inline Float16Mask operator<=(Float16 a, Float16 b) { return {_mm512_cmp_ps_mask(a.v, b.v, _CMP_LE_OQ)}; }
inline Float16Mask operator>=(Float16 a, Float16 b) { return {_mm512_cmp_ps_mask(a.v, b.v, _CMP_GE_OQ)}; }
inline Float16Mask operator&&(Float16Mask a, Float16Mask b) { return {static_cast<__mmask16>(a.bits & b.bits)}; }
inline Float16Mask operator||(Float16Mask a, Float16Mask b) { return {static_cast<__mmask16>(a.bits | b.bits)}; }
inline Float16Mask operator!(Float16Mask a) { return {static_cast<__mmask16>(~a.bits)}; }

inline Float16 minOf(Float16 a, Float16 b) { return _mm512_min_ps(a.v, b.v); }
inline Float16 maxOf(Float16 a, Float16 b) { return _mm512_max_ps(a.v, b.v); }
inline Float16 select(Float16Mask mask, Float16 ifTrue, Float16 ifFalse) {
    return _mm512_mask_blend_ps(mask.bits, ifFalse.v, ifTrue.v);
}
inline Float16 absOf(Float16 a) { return _mm512_andnot_ps(_mm512_set1_ps(-0.0f), a.v); }
inline Float16 copySign(Float16 magnitude, Float16 sign) {
    const __m512 signBit = _mm512_set1_ps(-0.0f);
    return _mm512_or_ps(_mm512_andnot_ps(signBit, magnitude.v), _mm512_and_ps(signBit, sign.v));
}
inline Float16 sqrtOf(Float16 a) { return _mm512_sqrt_ps(a.v); }
inline bool anyLane(Float16Mask mask) { return mask.bits != 0; }
inline Float16 roundToNearest(Float16 a) {
    return _mm512_roundscale_ps(a.v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
}

/// Two Double8 halves (lanes 0-7, 8-15) rounded to one Float16; eight-lane and four-lane parts of one.
inline Float16 narrow(Double8 low, Double8 high) {
    return _mm512_insertf32x8(_mm512_castps256_ps512(_mm512_cvtpd_ps(low.v)), _mm512_cvtpd_ps(high.v), 1);
}
inline Float8 lowHalf(Float16 a) { return _mm512_castps512_ps256(a.v); }
inline Float8 highHalf(Float16 a) { return _mm512_extractf32x8_ps(a.v, 1); }
template <int Quarter>
inline Double4 widenQuarter(Float16 a) {
    return _mm256_cvtps_pd(_mm512_extractf32x4_ps(a.v, Quarter));
}

template <>
struct WideOps<Float16> {
    /// The gather's lines (WideOps<Double8>::storeGatherLines) of the sixteen lanes' pairs, from their
    /// float results widened (exactly): the terms are double products, as the gather forms them.
    static void storeGatherLines(double* lines, std::int32_t p, std::int32_t mask, const Float16 (&result)[6]) {
        Double8 low[6], high[6];
        for (int t = 0; t < 6; ++t) {
            low[t] = _mm512_cvtps_pd(_mm512_castps512_ps256(result[t].v));
            high[t] = _mm512_cvtps_pd(_mm512_extractf32x8_ps(result[t].v, 1));
        }
        WideOps<Double8>::storeGatherLines(lines, p, mask, low);
        WideOps<Double8>::storeGatherLines(lines, p + 8, mask, high);
    }
    using Mask = Float16Mask;
    using Lane = float;
    using Sum = Double4;  ///< as four Double4 quarters, in lane order (two Float8 blocks)
    using Fold = Float8;  ///< as two Float8 blocks
    static constexpr int lanes = 16;
    static constexpr bool bodyRecords = true;
    /// Lanes 0-7 and 8-15's BodyRecords (doubles), transposed; a field is rounded to float as it is read
    /// (as FloatPairInputs rounds it), a position difference is formed in double and then rounded.
    struct Records {
        Double8 low[8], high[8];
    };
    static void loadRecords(const double* records, const std::int32_t* index, Records& out) {
        WideOps<Double8>::transposeRecords(records, index, out.low);
        WideOps<Double8>::transposeRecords(records, index + 8, out.high);
    }
    static Float16 recordField(const Records& r, int f) { return narrow(r.low[f], r.high[f]); }
    static Float16Mask maskOfBits(std::uint32_t bits) { return {static_cast<__mmask16>(bits)}; }
    static Float16 recordDifference(const Records& i, const Records& j, int f, double length, double invLength) {
        auto half = [&](Double8 a, Double8 b) {
            Double8 d = a - b;
            if (length > 0) d = d - Double8(length) * roundToNearest(d * Double8(invLength));
            return d;
        };
        return narrow(half(i.low[f], j.low[f]), half(i.high[f], j.high[f]));
    }
    static Float16 splat(double value) { return _mm512_set1_ps(static_cast<float>(value)); }
    static Float16 load(const double* p) { return narrow(WideOps<Double8>::load(p), WideOps<Double8>::load(p + 8)); }
    static void store(double* p, Float16 value) {
        WideOps<Double8>::store(p, _mm512_cvtps_pd(lowHalf(value).v));
        WideOps<Double8>::store(p + 8, _mm512_cvtps_pd(highHalf(value).v));
    }
    static void store(float* p, Float16 value) { _mm512_storeu_ps(p, value.v); }
    static Float16 gather(const double* base, const std::int32_t* index) {
        return narrow(WideOps<Double8>::gather(base, index), WideOps<Double8>::gather(base, index + 8));
    }
    static Float16 gather(const float* base, const std::int32_t* index) {
        return _mm512_i32gather_ps(_mm512_loadu_si512(index), base, 4);
    }
    static Float16 difference(const double* base, const std::int32_t* i, const std::int32_t* j, double length,
                              double invLength) {
        return narrow(WideOps<Double8>::difference(base, i, j, length, invLength),
                      WideOps<Double8>::difference(base, i + 8, j + 8, length, invLength));
    }
    static Float16 count(Float16Mask mask) { return _mm512_maskz_mov_ps(mask.bits, _mm512_set1_ps(1.0f)); }
    static Float16Mask atLeast(const std::int32_t* index, std::int32_t first) {
        return {_mm512_cmp_epi32_mask(_mm512_loadu_si512(index), _mm512_set1_epi32(first), _MM_CMPINT_NLT)};
    }
    static void accumulate(Double4& sum, Float16 value) {
        sum = (((sum + widenQuarter<0>(value)) + widenQuarter<1>(value)) + widenQuarter<2>(value)) + widenQuarter<3>(value);
    }
    static double sumLanes(Double4 value) { return WideOps<Double4>::sumLanes(value); }
    static void foldMax(Float8& fold, Float16 value) { fold = maxOf(maxOf(fold, lowHalf(value)), highHalf(value)); }
    static double maxLanes(Float8 value) { return WideOps<Float8>::maxLanes(value); }
};
#endif

}  // namespace FURROW_ISA_NAMESPACE
}  // namespace furrow
