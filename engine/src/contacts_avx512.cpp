// furrow — the pair kernel built with AVX-512 (-mavx512f -mavx512dq -mavx512vl, CMakeLists.txt), run where
// the CPU has it (furrow/simd.h). The same templates as contacts.cpp's AVX2 kernel (pair_kernel.h) with
// Double8 and Float16 (wide.h); everything here lives in wide.h's isa_avx512 namespace, so no inline
// function built here can stand in for the AVX2 build's copy on a machine without AVX-512.
#if defined(__GNUC__) && !defined(__clang__)
// GCC 12's AVX-512 intrinsics pass _mm512_undefined_pd() as the unused source of their masked builtins
// (gathers, sqrt, max, roundscale, extract), which -Wmaybe-uninitialized reports once inlined: a false
// positive of the compiler's headers, not of this code (-Wuninitialized for _mm512_max_ps/_mm512_min_ps
// once the adaptive kernel inlines them).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#define FURROW_ISA_NAMESPACE isa_avx512
#include "pair_kernel.h"

namespace furrow {

namespace {

/// The chunk's pairs: Wide blocks, then at most one Half block (the same accumulators, so the sums are
/// the AVX2 run's), then the last pairs one lane at a time.
template <bool Spring, class Wide, class Half, class Scalar, bool Adaptive = false>
void chunkRun(const PairArrays<typename WideOps<Scalar>::Lane>& a, const MaterialParams& material, double eta,
              double timeStep, bool advanceHistory, std::int32_t begin, std::int32_t end, PairSums& sums) {
    PairLaneSums<Wide> wide;
    std::int32_t p = pairForcesRun<Wide, Spring, Adaptive>(a, contactLawConstants<Wide>(material, eta, timeStep, advanceHistory),
                                                 begin, end, wide);
    PairLaneSums<Half> half = wide.template handedOn<Half>();
    p = pairForcesRun<Half, Spring, Adaptive>(a, contactLawConstants<Half>(material, eta, timeStep, advanceHistory), p, end, half);
    half.addTo(sums);
    PairLaneSums<Scalar> tail;
    pairForcesRun<Scalar, Spring, Adaptive>(a, contactLawConstants<Scalar>(material, eta, timeStep, advanceHistory), p, end, tail);
    tail.addTo(sums);
}

}  // namespace

void pairForcesChunkAvx512(const PairArrays<double>& a, const MaterialParams& material, double eta, double timeStep,
                           bool advanceHistory, bool spring, std::int32_t begin, std::int32_t end, PairSums& sums) {
    if (spring) chunkRun<true, Double8, Double4, double>(a, material, eta, timeStep, advanceHistory, begin, end, sums);
    else chunkRun<false, Double8, Double4, double>(a, material, eta, timeStep, advanceHistory, begin, end, sums);
}

void pairForcesChunkAvx512(const PairArrays<float>& a, const MaterialParams& material, double eta, double timeStep,
                           bool advanceHistory, bool spring, std::int32_t begin, std::int32_t end, PairSums& sums) {
    if (spring) chunkRun<true, Float16, Float8, float>(a, material, eta, timeStep, advanceHistory, begin, end, sums);
    else chunkRun<false, Float16, Float8, float>(a, material, eta, timeStep, advanceHistory, begin, end, sums);
}

void pairForcesChunkAvx512Adaptive(const PairArrays<double>& a, const MaterialParams& material, double eta, double timeStep,
                                   bool advanceHistory, std::int32_t begin, std::int32_t end, PairSums& sums) {
    chunkRun<false, Double8, Double4, double, true>(a, material, eta, timeStep, advanceHistory, begin, end, sums);
}

void pairForcesChunkAvx512Adaptive(const PairArrays<float>& a, const MaterialParams& material, double eta, double timeStep,
                                   bool advanceHistory, std::int32_t begin, std::int32_t end, PairSums& sums) {
    chunkRun<false, Float16, Float8, float, true>(a, material, eta, timeStep, advanceHistory, begin, end, sums);
}

void gatherLinesAvx512(const GatherLineArrays& a, int begin, int end) {
    const std::int32_t* __restrict rowStart = a.rowStart;
    const std::int32_t* __restrict reverseStart = a.reverseStart;
    const std::int32_t* __restrict reversePair = a.reversePair;
    const double* lines = a.lines;
    const std::int32_t mask = a.mask;
    // (The slot as an unsigned 32-bit value: widened for free, where a signed one takes a sign extension.)
    auto line = [lines, mask](std::int32_t p) { return lines + 8 * static_cast<std::size_t>(static_cast<std::uint32_t>(p & mask)); };
    // -0.0 where the partner's term changes sign: all but F_t (lane 2) and the spare (lane 7).
    const __m512d partnerSign = _mm512_set_pd(0.0, -0.0, -0.0, -0.0, -0.0, 0.0, -0.0, -0.0);
    // Grain i's eight sums. The first four lines of a row and of a partner list are added without a
    // branch (masked loads of zero past the end: +0 and -0 change no sum, which starts at +0 and so is
    // never -0), so there is no loop exit to mispredict for the common lengths (1 to 4); longer lists
    // add the rest after.
    constexpr int kUnrolled = 4;
    // Lane masks of the first four entries of a list of `count`: byte k of presentBytes is 0xFF (all eight
    // lanes of load k) if k < count, else 0; load k's mask is that byte (a shift and a kmov). The bytes pass
    // through an empty asm statement, so that the compiler cannot see which masks are empty and turn the
    // masked loads back into branches on the count (GCC did, for the row's four).
    auto presentBytes = [](std::int32_t count) {
        const std::uint32_t present = std::min<std::uint32_t>(static_cast<std::uint32_t>(count), kUnrolled);
        auto bytes = static_cast<std::uint32_t>((std::uint64_t{1} << (8 * present)) - 1);
        asm("" : "+r"(bytes));
        return bytes;
    };
    auto laneMask = [](std::uint32_t bytes, int k) { return _cvtu32_mask8(bytes >> (8 * k)); };
    auto sums = [&](int i) {
        const std::int32_t rowFirst = rowStart[i], rowCount = rowStart[i + 1] - rowFirst;
        const std::int32_t reverseFirst = reverseStart[i], reverseCount = reverseStart[i + 1] - reverseFirst;
        __m512d sum = _mm512_setzero_pd();
        const std::uint32_t rowBytes = presentBytes(rowCount);
        // A row's lines are consecutive slots unless the ring wraps inside its first four.
        const std::int32_t rowSlot = rowFirst & mask;
        if (rowSlot <= mask - (kUnrolled - 1)) {
            const double* rowLines = lines + 8 * static_cast<std::size_t>(static_cast<std::uint32_t>(rowSlot));
            for (int k = 0; k < kUnrolled; ++k)
                sum = _mm512_add_pd(sum, _mm512_maskz_load_pd(laneMask(rowBytes, k), rowLines + 8 * k));
        } else {
            for (int k = 0; k < kUnrolled; ++k)
                sum = _mm512_add_pd(sum, _mm512_maskz_load_pd(laneMask(rowBytes, k), line(rowFirst + k)));
        }
        for (std::int32_t p = rowFirst + kUnrolled; p < rowFirst + rowCount; ++p) sum = _mm512_add_pd(sum, _mm512_load_pd(line(p)));
        if (reverseFirst + kUnrolled <= a.reverseEntries) {
            const std::uint32_t reverseBytes = presentBytes(reverseCount);
            for (int k = 0; k < kUnrolled; ++k) {
                const __mmask8 present = laneMask(reverseBytes, k);
                const __m512d partner = _mm512_maskz_load_pd(present, line(reversePair[reverseFirst + k]));
                sum = _mm512_add_pd(sum, _mm512_xor_pd(partner, partnerSign));
            }
            for (std::int32_t q = reverseFirst + kUnrolled; q < reverseFirst + reverseCount; ++q)
                sum = _mm512_add_pd(sum, _mm512_xor_pd(_mm512_load_pd(line(reversePair[q])), partnerSign));
        } else {  // the last entries of reversePair: no index to read past them
            for (std::int32_t q = reverseFirst; q < reverseFirst + reverseCount; ++q)
                sum = _mm512_add_pd(sum, _mm512_xor_pd(_mm512_load_pd(line(reversePair[q])), partnerSign));
        }
        return sum;
    };
    // Eight grains at a time: their sums transposed into one register a sum, then the outputs as the
    // scalar tail below forms them, lane by lane.
    int i = begin;
    for (; i + 8 <= end; i += 8) {
        __m512d grain[8];
        for (int k = 0; k < 8; ++k) grain[k] = sums(i + k);
        Double8 sum[8];
        WideOps<Double8>::transpose(grain, sum);
        const Double8 m = WideOps<Double8>::load(a.m + i), r = WideOps<Double8>::load(a.r + i);
        const Double8 torque = -r * sum[2];
        WideOps<Double8>::store(a.fx + i, sum[0]);
        WideOps<Double8>::store(a.fy + i, sum[1] - m * Double8(a.g));
        WideOps<Double8>::store(a.tq + i, torque);
        WideOps<Double8>::store(a.dampingForceX + i, sum[3]);
        WideOps<Double8>::store(a.dampingForceY + i, sum[4]);
        WideOps<Double8>::store(a.slidingForceX + i, sum[5]);
        WideOps<Double8>::store(a.slidingForceY + i, sum[6]);
        WideOps<Double8>::store(a.pairTorque + i, torque);
    }
    for (; i < end; ++i) {
        alignas(64) double total[8];
        _mm512_store_pd(total, sums(i));
        a.fx[i] = total[0];
        a.fy[i] = total[1] - a.m[i] * a.g;
        const double torque = -a.r[i] * total[2];
        a.tq[i] = torque;
        a.dampingForceX[i] = total[3];
        a.dampingForceY[i] = total[4];
        a.slidingForceX[i] = total[5];
        a.slidingForceY[i] = total[6];
        a.pairTorque[i] = torque;
    }
}

}  // namespace furrow
