// For CPU-only builds (no nvcc), compiled in place of kernels/cuda/<family>.cu: every CUDA twin of every
// kernel family, defined from the family's one list (kernels/kernel_list.h) as a throw
// "[op] has no CUDA build", so a CUDA tensor that reaches a kernel fails loudly instead of failing to link.
// The runtime entry points (memory, copies) are kernels/cuda/runtime_stub.cpp. Checked by the CPU-only
// link of the suite and by tests/kernels/test_no_cuda.cpp (every family's twin throws, naming its op).
#include "kernels/adam.h"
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

namespace sb::kern::gpu {

SB_DEFINE_NO_CUDA_KERNELS(SB_ADAM_KERNELS)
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
