// For CPU-only builds: the kernels/cuda/*_stub.cpp files define every kern::gpu function (kernels.h)
// as a throw, so a CUDA tensor that reaches a kernel says "[op] has no CUDA build" instead of failing
// to link. SB_GPU_STUB names the op in the message.
#pragma once
#include "kernels/cuda/kernels.h"
#include "kernels/cuda_backend.h"

#define SB_GPU_STUB(op) ::sb::cuda::no_cuda_build(op)
