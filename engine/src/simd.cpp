// furrow — the pair kernel's instruction set (furrow/simd.h).
#include "furrow/simd.h"

#include <cstdlib>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "wide.h"

namespace furrow {

const char* simdPathName(SimdPath path) {
    switch (path) {
        case SimdPath::scalar: return "scalar";
        case SimdPath::avx2: return "avx2";
        case SimdPath::avx512: return "avx512";
    }
    return "scalar";
}

int pairsPerInstruction(SimdPath path, bool single) {
    const int doubles = path == SimdPath::avx512 ? 8 : path == SimdPath::avx2 ? 4 : 1;
    return path == SimdPath::scalar ? 1 : doubles * (single ? 2 : 1);
}

std::string pairKernelText(SimdPath path, bool single) {
    const int lanes = pairsPerInstruction(path, single);
    return std::string(simdPathName(path)) + ", " + std::to_string(lanes) + (lanes > 1 ? " pairs" : " pair") +
           " per instruction";
}

bool simdPathAvailable(SimdPath path) {
    constexpr bool hasAvx2 = !std::is_same_v<WideDouble, double>;
    switch (path) {
        case SimdPath::scalar: return !hasAvx2;
        case SimdPath::avx2: return hasAvx2;
        case SimdPath::avx512:
#if defined(FURROW_AVX512_KERNEL)
            // (libgcc's check includes the operating system's support for the AVX-512 registers.)
            return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                   __builtin_cpu_supports("avx512vl");
#else
            return false;
#endif
    }
    return false;
}

SimdPath selectSimdPath() {
    const SimdPath widest = simdPathAvailable(SimdPath::avx512) ? SimdPath::avx512
                            : simdPathAvailable(SimdPath::avx2) ? SimdPath::avx2
                                                                : SimdPath::scalar;
    const char* env = std::getenv("FURROW_SIMD");
    if (!env || !*env) return widest;
    const std::string value = env;
    if (value == "auto") return widest;
    for (SimdPath path : {SimdPath::avx2, SimdPath::avx512}) {
        if (value != simdPathName(path)) continue;
        if (!simdPathAvailable(path))
            throw std::invalid_argument("FURROW_SIMD=" + value + ": " +
                                        (path == SimdPath::avx512 ? "this CPU or build has no AVX-512 (avx512f, avx512dq, avx512vl)"
                                                                  : "this build has no AVX2 kernel") +
                                        "; unset FURROW_SIMD or set it to auto or " + simdPathName(widest));
        return path;
    }
    throw std::invalid_argument("FURROW_SIMD=" + value + " is not a kernel path: use auto, avx2 or avx512 (or unset it)");
}

}  // namespace furrow
