// The CUDA twins of the CPU kernels: every function here has the signature of the kern:: function of
// the same name (kernels/<family>.h), so the engine picks one or the other by the tensors' device and passes the
// same arguments (see SB_KERNEL in engine/op_support.h). The CPU kernel is each one's reference.
//
// Conventions shared by every family:
// - Tensor data pointers (x, y, w, gy, idx, offset, step, ...) are device pointers.
// - Small descriptive arrays passed as pointers (shape, strides of binary/where/copy_strided) are HOST
//   arrays: the kernels copy them into their launch parameters.
// - Segments: `len`, `start` (host) size the launch; the kernels read `d_len`, `d_start` (device).
//   SkelConvGeom likewise: host lists for checks and sizing, d_* lists inside the kernels.
// - All work goes to the default stream in order; nothing synchronises except functions returning a
//   host value (count_nonfinite). Errors of a launch are checked right after it (SB_CUDA_LAUNCH).
// - Deterministic: no floating-point atomics; every sum has a fixed order, so a run repeats its bits.
// - float, double (and int64_t where the CPU kernel has it) are instantiated, as on the CPU.
// In builds without nvcc each family's *_stub.cpp defines these and throws "[op] has no CUDA build".
// Parity with the CPU kernels: tests/cuda/test_cuda_*.cpp (tag [cuda]; they skip without a GPU).
#pragma once
#include <cstdint>

#include "kernels/adam.h"
#include "kernels/elementwise.h"
#include "kernels/gradient_penalty.h"
#include "kernels/index_linalg.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/random.h"
#include "kernels/reduce.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"
#include "kernels/segments.h"
#include "kernels/skeleton_conv.h"

namespace sb::kern::gpu {

// ---- elementwise, copies, conversions (kernels/cuda/elementwise.cu) -------------------------------
template <class T>
void unary(UnaryOp op, int64_t n, const T* x, T* y, double p);
template <class T>
void binary(BinaryOp op, int ndim, const int64_t* shape, const T* a, const int64_t* sa, const T* b,
            const int64_t* sb, T* out);
template <class T>
void where(int ndim, const int64_t* shape, const T* mask, const int64_t* sm, const T* a, const int64_t* sa,
           const T* b, const int64_t* sb, T* out);
template <class T>  // float, double, int64_t
void copy_strided(int ndim, const int64_t* shape, const T* src, const int64_t* ss, T* dst);
template <class T>  // float, double, int64_t
void copy_into_axis(int64_t outer, int64_t n_src, int64_t inner, const T* src, int64_t n_dst, int64_t dst_off, T* dst);
template <class S, class D>  // float->double, double->float
void convert(int64_t n, const S* src, D* dst);
// dst[i] = T(v) (no CPU twin: the CPU fills in Tensor::fill_). float, double, int64_t.
template <class T>
void fill(int64_t n, T* dst, double v);
// *offset += n on the device (no CPU twin: the CPU adds in ops::advance_offset).
void add_to_counter(int64_t* offset, int64_t n);
template <class T>
int64_t count_nonfinite(int64_t n, const T* x);  // synchronises (returns a host value)

// ---- reductions and scans (kernels/cuda/reduce.cu); indexing, linear algebra (cuda/index_linalg.cu) --
template <class T>
void sum_rows(int64_t rows, int64_t n, const T* x, T* y);
template <class T>
void max_rows(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax);  // argmax: device, may be null
template <class T>
void norm_rows(int64_t rows, int64_t n, const T* x, T* y);
template <class T>
void cumsum(int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y);
template <class T>
void index_select(int64_t outer, int64_t n_in, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y);
template <class T>
void index_add(int64_t outer, int64_t n_out, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y);
template <class T>
void cross3(int64_t outer, int64_t inner, const T* a, const T* b, T* c);
template <class T>
void matmul(int64_t batch, int64_t m, int64_t k, int64_t n, const T* a, const T* b, T* c);

// ---- skeleton convolution (kernels/cuda/skeleton_conv.cu) -----------------------------------------
template <class T>
void skeleton_conv_forward(const SkelConvGeom& g, const Segments& s, const T* x, const T* w, const T* b, T* y,
                           bool apply_act, T leaky_slope);
template <class T>
void skeleton_conv_backward_data(const SkelConvGeom& g, const Segments& s, const T* gy, const T* w, T* gx);
template <class T>
void skeleton_conv_backward_weight(const SkelConvGeom& g, const Segments& s, const T* x, const T* gy, T* gw, T* gb);
template <class T>
void skeleton_conv_double_backward(const SkelConvGeom& g, const Segments& s, const T* eps_in, const T* delta,
                                   const T* w, const T* u, T leaky_slope, T* gw, T* eps_out);
// ---- gradient penalty (kernels/cuda/gradient_penalty.cu) -------------------------------------------
template <class T>  // coef: device array (count); penalty: device (count); seed: device, may be null
void gradient_penalty_seed(int64_t C, const Segments& s, const T* g, const T* coef, T* penalty, T* seed);

// ---- modulation, resampling, padding, segment sums (cuda/modulate.cu, resample.cu, pad.cu, segment_reduce.cu)
template <class T>
void modulate_forward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* beta, T* out,
                      T* mean, T* rstd);
template <class T>
void modulate_backward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* gout,
                       const T* mean, const T* rstd, T* gh, T* ggamma, T* gbeta);
template <class T>
void resample_linear_forward(int64_t C, const Segments& in, const Segments& out, const T* x, T* y);
template <class T>
void resample_linear_adjoint(int64_t C, const Segments& in, const Segments& out, const T* gy, T* gx);
template <class T>
void reflect_pad_forward(int64_t C, const Segments& in, int64_t pad, const T* x, T* y);
template <class T>
void reflect_pad_adjoint(int64_t C, const Segments& in, int64_t pad, const T* gy, T* gx);
template <class T>
void segment_channel_sum(int64_t C, const Segments& s, bool per_segment, const T* x, T* y);
template <class T>
void segment_channel_broadcast(int64_t C, const Segments& s, bool per_segment, const T* v, T* x);

// ---- random numbers (kernels/cuda/random.cu) and the optimizer (kernels/cuda/adam.cu) --------------
// Philox with the CPU's counters: a GPU draw equals the CPU draw bit for bit (uniform) or to the
// rounding of the device's log/sqrt/cos (normal, computed in double then rounded to T).
template <class T>
void random_uniform(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset);
template <class T>
void random_normal(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset);
template <class T>
void adam_update(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, const AdamHyper& h);
// *step += 1 on the device (the CPU increments its step tensor in place).
void increment_step(int64_t* step);

}  // namespace sb::kern::gpu
