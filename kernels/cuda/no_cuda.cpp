// For CPU-only builds (no nvcc), compiled in place of every kernels/cuda/*.cu: the one place a build
// without CUDA gets its CUDA entry points, all defined from the lists that declare them
// (kernels/kernel_list.h). Every kernel family's CUDA twin and every host-side entry point that needs a
// device throws "[op] has no CUDA build", so a CUDA tensor fails loudly instead of failing to link; the
// queries answer "no device" (compiled() and available() are false). Checked by the CPU-only link of the
// suite and by tests/kernels/test_no_cuda.cpp (every entry of every list, generated from the lists).
#include "base/check.h"
#include "kernels/adam.h"
#include "kernels/contact_loss.h"
#include "kernels/cuda/graph.h"
#include "kernels/cuda/profile.h"
#include "kernels/cuda_backend.h"
#include "kernels/elementwise.h"
#include "kernels/gradient_penalty.h"
#include "kernels/index_linalg.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/random.h"
#include "kernels/reduce.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"
#include "kernels/skeleton_conv.h"

namespace sb::cuda {

[[noreturn]] void no_cuda_build(const char* op) { SB_FAIL("[{}] has no CUDA build", op); }

SB_DEFINE_NO_CUDA_ENTRIES(SB_CUDA_RUNTIME_ENTRIES)
SB_DEFINE_NO_CUDA_ENTRIES(SB_CUDA_GRAPH_ENTRIES)

namespace profile {
SB_DEFINE_NO_CUDA_ENTRIES(SB_CUDA_PROFILE_ENTRIES)
}  // namespace profile

}  // namespace sb::cuda

namespace sb::kern::gpu {

SB_DEFINE_NO_CUDA_KERNELS(SB_ADAM_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_CONTACT_LOSS_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_ELEMENTWISE_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_GRADIENT_PENALTY_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_INDEX_LINALG_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_MODULATE_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_PAD_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_RANDOM_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_REDUCE_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_RESAMPLE_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_SEGMENT_REDUCE_KERNELS)
SB_DEFINE_NO_CUDA_KERNELS(SB_SKELETON_CONV_KERNELS)

}  // namespace sb::kern::gpu
