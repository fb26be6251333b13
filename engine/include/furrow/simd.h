// furrow — the pair kernel's instruction set, chosen at run time.
//
// The release build targets AVX2 (CMakeLists.txt: -mavx2 -mfma, no fused multiply-add). On x86-64 it also
// builds the pair kernel a second time with AVX-512 (eight doubles or sixteen floats per instruction,
// engine/src/contacts_avx512.cpp), and a World runs that one where the CPU has avx512f, avx512dq and
// avx512vl. Both give the same bits (docs/MODEL.md, "Precision"; tests/test_simd.cpp), so the choice is
// one of speed only. FURROW_SIMD=avx2 (or avx512, or auto) in the environment overrides it, e.g. to
// compare the two on one machine.
#pragma once

#include <string>

namespace furrow {

/// The instruction set of the pair kernel (the contact law over the Verlet list).
enum class SimdPath {
    scalar,  ///< one pair at a time (a build without AVX2)
    avx2,    ///< four doubles or eight floats per instruction (the build's default on x86-64)
    avx512,  ///< eight doubles or sixteen floats per instruction (where the CPU has it)
};

/// "scalar", "avx2" or "avx512".
const char* simdPathName(SimdPath path);
/// Pairs the contact law evaluates per instruction on the path, in double or (single) float.
int pairsPerInstruction(SimdPath path, bool single);
/// The path's name and width for people, e.g. "avx512, 16 pairs per instruction".
std::string pairKernelText(SimdPath path, bool single);
/// Whether this build and this CPU can run the path.
bool simdPathAvailable(SimdPath path);
/// The path a World constructed now runs: FURROW_SIMD if set ("auto", "avx2", "avx512"), else the widest
/// available. Throws std::invalid_argument naming the fix for another value or a path this CPU lacks.
SimdPath selectSimdPath();

}  // namespace furrow
