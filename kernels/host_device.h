// SB_HOST_DEVICE marks inline functions that both backends compile: plain C++ for the CPU kernels,
// __host__ __device__ under nvcc (kernels/philox_core.h, kernels/elementwise_formulas.h).
#pragma once
#if defined(__CUDACC__)
#define SB_HOST_DEVICE __host__ __device__
#else
#define SB_HOST_DEVICE
#endif
