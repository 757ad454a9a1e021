// Included LAST by a kernel file that is compiled once per SIMD width (kernels/cpu/simd.h): defines
// SB_ISA_NS (the namespace of this variant) and SB_SIMD_BYTES (its vector size), and switches the code
// generation of everything defined after this point to the variant's ISA. CMake compiles such a file
// again with -DSB_SIMD_ISA=1 (AVX2) and -DSB_SIMD_ISA=2 (AVX-512F); without it, the x86-64 baseline.
//
// Why a pragma and not -mavx2 on the command line: the standard-library and project headers included
// before this point define inline functions and templates (std::vector, std::fill, kernels/cpu/tiles.h)
// that every variant instantiates under the same name, and the linker keeps one copy of each for the
// whole program. Compiled with -mavx512f, that copy could carry AVX-512 instructions into the baseline
// path and crash a CPU without them. Under the pragma only the functions defined below it (the variant's
// own kernels, in its own namespace) use the wider ISA; the shared inline code stays baseline.
// FMA contraction stays off (-ffp-contract=off for the whole project), so no width fuses a multiply-add.
#pragma once

#ifndef SB_SIMD_ISA
#define SB_SIMD_ISA 0
#endif

#if SB_SIMD_ISA == 2
#pragma GCC target("avx512f")
#define SB_ISA_NS isa_avx512
#define SB_SIMD_BYTES 64
#elif SB_SIMD_ISA == 1
#pragma GCC target("avx2")
#define SB_ISA_NS isa_avx2
#define SB_SIMD_BYTES 32
#elif SB_SIMD_ISA == 0
#define SB_ISA_NS isa_sse2
#define SB_SIMD_BYTES 16
#else
#error "SB_SIMD_ISA must be 0 (baseline), 1 (AVX2) or 2 (AVX-512)"
#endif
