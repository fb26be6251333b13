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

}  // namespace furrow
