// The engine's differentiable ops. Each op checks its inputs ("[op] expected ..., got ..."), runs the
// kernel for the tensors' device (kernels/cpu or kernels/cuda), and records a backward written with
// these same ops, so every gradient can be differentiated again (create_graph). Fused ops (skeleton
// conv, modulation, gradient penalty, contact loss) keep a composite version built from basic ops: the test oracle,
// and the fallback for derivatives of higher order than the fused kernels provide.
#pragma once
#include <functional>
#include <optional>
#include <vector>

#include "engine/autograd.h"
#include "engine/conv_topology.h"
#include "engine/segments.h"
#include "engine/tensor.h"
#include "kernels/modulate.h"

namespace sb::ops {

// ---- elementwise (broadcasting binary ops follow numpy rules) -----------------------------------
Tensor add(const Tensor& a, const Tensor& b);
Tensor sub(const Tensor& a, const Tensor& b);
Tensor mul(const Tensor& a, const Tensor& b);
Tensor div(const Tensor& a, const Tensor& b);
Tensor add(const Tensor& a, double s);
Tensor mul(const Tensor& a, double s);
Tensor rsub(double s, const Tensor& a);  // s - a
Tensor neg(const Tensor& x);
Tensor abs(const Tensor& x);
Tensor exp(const Tensor& x);
Tensor log(const Tensor& x);
Tensor sqrt(const Tensor& x);
Tensor square(const Tensor& x);
Tensor pow(const Tensor& x, double p);
Tensor sigmoid(const Tensor& x);
Tensor tanh(const Tensor& x);
Tensor leaky_relu(const Tensor& x, double slope);
Tensor clamp_min(const Tensor& x, double lo);
Tensor reciprocal_or_zero(const Tensor& x);  // 1/x, 0 where x == 0
// where(mask, a, b): mask holds 0/1 (no gradient flows into it).
Tensor where(const Tensor& mask, const Tensor& a, const Tensor& b);
// Constants (never differentiable): 0/1 step, leaky_relu's derivative, sign.
Tensor step_gt(const Tensor& x, double threshold);
Tensor leaky_mask(const Tensor& x, double slope);
Tensor sign(const Tensor& x);

// ---- reductions ----------------------------------------------------------------------------------
Tensor sum(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim = false);
Tensor sum(const Tensor& x);  // all elements -> scalar
// The weighted sums of x and w (same element count) over `rows` equal rows of their flat elements: the bits
// of sum(reshape(mul(x, w), {rows, -1}), {1}) in one kernel, shape (rows); weighted_sum is the scalar
// sum(mul(x, w)) (rows = 1). Their backward is a broadcast product (no copy).
Tensor weighted_row_sums(const Tensor& x, const Tensor& w, int64_t rows);
Tensor weighted_sum(const Tensor& x, const Tensor& w);
Tensor mean(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim = false);
Tensor mean(const Tensor& x);
Tensor max(const Tensor& x, int64_t axis, bool keepdim = false);  // gradient to the first maximum
// L2 norm over one axis; its gradient is 0 where the norm is 0 (PyTorch's convention, SPEC §7).
Tensor norm_over(const Tensor& x, int64_t axis, bool keepdim = false);
// Sums a broadcast gradient back to `shape` (the adjoint of expand).
Tensor sum_to(const Tensor& x, const Shape& shape);

// ---- shape and indexing (views share storage) -----------------------------------------------------
Tensor reshape(const Tensor& x, const Shape& shape);  // one -1 allowed
Tensor permute(const Tensor& x, const std::vector<int64_t>& dims);
Tensor transpose(const Tensor& x, int64_t a, int64_t b);
Tensor slice(const Tensor& x, int64_t axis, int64_t start, int64_t end, int64_t step = 1);
Tensor expand(const Tensor& x, const Shape& shape);
Tensor unsqueeze(const Tensor& x, int64_t axis);
Tensor squeeze(const Tensor& x, int64_t axis);
Tensor concat(const std::vector<Tensor>& xs, int64_t axis);
Tensor index_select(const Tensor& x, int64_t axis, const Tensor& index);  // index: int64 1-d
// The adjoint of index_select: zeros of size n along axis, x[j] added at index[j].
Tensor index_add(const Tensor& x, int64_t axis, const Tensor& index, int64_t n);
// The adjoint of slice: zeros of `shape` with x written at [start : end : step] along axis.
Tensor slice_scatter(const Tensor& x, const Shape& shape, int64_t axis, int64_t start, int64_t step);
Tensor cumsum(const Tensor& x, int64_t axis, bool reverse = false);
Tensor contiguous(const Tensor& x, bool force_copy = false);
Tensor cast(const Tensor& x, DType dtype);

// ---- linear algebra and geometry -------------------------------------------------------------------
Tensor matmul(const Tensor& a, const Tensor& b);                     // (..., m, k) x (..., k, n), batch dims broadcast
Tensor cross(const Tensor& a, const Tensor& b, int64_t axis);        // axis of size 3
Tensor normalize(const Tensor& x, int64_t axis, double eps = 1e-8);  // x / max(||x||, eps)

// ---- ragged time-series ops (segments.h) ---------------------------------------------------------
Tensor reflect_pad(const Tensor& x, int64_t pad, const Segs& segs);
Tensor reflect_pad_adjoint(const Tensor& g, int64_t pad, const Segs& segs);  // segs: the unpadded table
Tensor resample_linear(const Tensor& x, const Segs& in, const Segs& out);
Tensor resample_linear_adjoint(const Tensor& g, const Segs& in, const Segs& out);
// Sum over frames per channel: per_segment -> (count, C), else (C) over all segments.
Tensor segment_channel_sum(const Tensor& x, const Segs& segs, bool per_segment);
// Its adjoint: broadcast (count, C) or (C) over the frames of each segment.
Tensor segment_channel_broadcast(const Tensor& v, const Segs& segs, bool per_segment, const Shape& like_shape);
// x alpha_k + y (1 - alpha_k) over each segment k of ragged x, y (alike): the critic's interpolates in one
// kernel (engine/ops_segment_mix.cpp). alpha has one entry per segment, or one for all; the bits of
// add(mul(x, a), mul(y, rsub(1, a))) with a = alpha broadcast over each segment's frames and channels.
Tensor segment_mix(const Tensor& x, const Tensor& y, const Tensor& alpha, const Segs& segs);
Tensor segment_mix_composite(const Tensor& x, const Tensor& y, const Tensor& alpha, const Segs& segs);  // its oracle

// ---- random numbers (Philox, kernels/random.h) ----------------------------------------------------
// `offset` is a one-element int64 tensor: the draw's counter offset. The caller advances it
// (advance_offset) so a replayed step can draw fresh numbers without host reads of device data.
Tensor random_normal(const Shape& shape, uint64_t seed, uint64_t stream, const Tensor& offset,
                     DType dtype = DType::F32);
Tensor random_uniform(const Shape& shape, uint64_t seed, uint64_t stream, const Tensor& offset,
                      DType dtype = DType::F32);
void advance_offset(const Tensor& offset, int64_t n);

// ---- fused skeleton convolution (SPEC §4) ----------------------------------------------------------
// y = act(conv(reflectpad(x), W (.) M) + b) per segment; b may be undefined; act = leaky_relu(slope) when
// given. x: ragged (Cin per frame); W: (Cout, Cin, k) dense storage, entries outside the mask ignored.
Tensor skeleton_conv(const Tensor& x, const Tensor& w, const Tensor& b, const Topology& topo, const Segs& segs,
                     std::optional<double> leaky_slope = std::nullopt);
// The same function from basic ops (reflect_pad, slice, matmul, mul by the mask): the oracle.
Tensor skeleton_conv_composite(const Tensor& x, const Tensor& w, const Tensor& b, const Topology& topo,
                               const Segs& segs, std::optional<double> leaky_slope = std::nullopt);
// The conv's adjoints as ops (used by its backward; each differentiable again). A ConvAct with y defined
// makes them read gy as gy (.) leaky_mask(y, slope): the derivative of the forward's leaky epilogue, read
// from the forward's output (piecewise constant, so y is a constant of every order).
struct ConvAct {
  Tensor y;  // undefined: gy as is
  double slope = 0.0;
  Tensor through(const Tensor& g) const;  // g (.) leaky_mask(y, slope), or g
};
Tensor skeleton_conv_backward_data(const Tensor& gy, const Tensor& w, const Topology& topo, const Segs& segs,
                                   const Shape& x_shape, const ConvAct& act = {});
Tensor skeleton_conv_backward_weight(const Tensor& x, const Tensor& gy, const Topology& topo, const Segs& segs,
                                     const ConvAct& act = {});
// The weight gradient (Cout*Cin*k, row-major) followed by the bias gradient (Cout) in one flat tensor: one
// kernel for both.
Tensor skeleton_conv_backward_params(const Tensor& x, const Tensor& gy, const Topology& topo, const Segs& segs,
                                     const ConvAct& act = {});

// ---- fused modulation (SPEC §6) ---------------------------------------------------------------------
// out = N(h) (.) (1 + gamma) + beta (one_plus) or N(h) (.) gamma + beta (FiLM); N per desc.norm.
// With batch norm at inference pass running statistics (mean, rstd of shape (C)) and use_given_stats.
struct ModulateOptions {
  kern::NormKind norm = kern::NormKind::None;
  bool one_plus = true;
  double eps = 1e-5;
  Tensor given_mean, given_rstd;  // batch norm inference only
};
Tensor modulate(const Tensor& h, const Tensor& gamma, const Tensor& beta, const Segs& segs,
                const ModulateOptions& opt = {});
Tensor modulate_composite(const Tensor& h, const Tensor& gamma, const Tensor& beta, const Segs& segs,
                          const ModulateOptions& opt = {});
// Batch statistics of h per channel over all segments and frames (for running averages): mean, rstd.
std::pair<Tensor, Tensor> batch_statistics(const Tensor& h, const Segs& segs, double eps);

// ---- fused critic gradient penalty (SPEC §7) -------------------------------------------------------
// The critic: layers l = 1..n, u_l = conv_l(a_{l-1}) + b_l, a_l = leaky(u_l) for l < n, D = u_n (one
// channel). For x (the interpolates, treated as a constant) returns
//   sum_k coef[k] * (1/L_k) sum_t (||dD/dx[:,t]||_2 - 1)^2    (a scalar)
// with gradients with respect to the weights W_l (the biases get none: phi' is piecewise constant).
struct CriticLayer {
  Tensor w, b;
  Topology topo;
};
Tensor critic_gradient_penalty(const Tensor& x, const std::vector<CriticLayer>& layers, double slope, const Segs& segs,
                               const std::vector<double>& coef);
// The same quantity by autograd of autograd through the composite ops: the oracle.
Tensor critic_gradient_penalty_composite(const Tensor& x, const std::vector<CriticLayer>& layers, double slope,
                                         const Segs& segs, const std::vector<double>& coef);
// The critic's forward as the GP's composite sees it (used by the composite and by tests).
Tensor critic_forward(const Tensor& x, const std::vector<CriticLayer>& layers, double slope, const Segs& segs,
                      bool fused = true);

// ---- fused contact loss (SPEC §7) ------------------------------------------------------------------
// For features F (C = 6 (J + nc + 1) channels, ragged over segs: motion k = segment k) of skeletons that
// share one tree (parents, parents[i] < i; contacts: the contact joints in contact order) with their own
// offsets ((count, J, 3), segment k's), returns the scalar
//   scale * sum_k contact_loss_k,  contact_loss_k as model::contact_loss (model/net/kinematics.h) computes it
// in one forward kernel and, for the gradient with respect to F, one backward kernel (kernels/contact_loss.h).
// The root's begin position cancels in every velocity and takes no part. `composite` evaluates the same
// scalar from basic ops; a backward that is itself recorded (create_graph) differentiates it instead, so
// the loss stays differentiable to every order.
struct ContactLossSpec {
  std::vector<int> parents, contacts;
  bool paper_form = false;
  bool rows_layout = true;
};
Tensor fused_contact_loss(const Tensor& features, const Segs& segs, const Tensor& offsets, const ContactLossSpec& spec,
                          double scale, std::function<Tensor(const Tensor& features)> composite);

}  // namespace sb::ops

namespace sb {
inline Tensor operator+(const Tensor& a, const Tensor& b) { return ops::add(a, b); }
inline Tensor operator-(const Tensor& a, const Tensor& b) { return ops::sub(a, b); }
inline Tensor operator*(const Tensor& a, const Tensor& b) { return ops::mul(a, b); }
inline Tensor operator/(const Tensor& a, const Tensor& b) { return ops::div(a, b); }
inline Tensor operator+(const Tensor& a, double s) { return ops::add(a, s); }
inline Tensor operator+(double s, const Tensor& a) { return ops::add(a, s); }
inline Tensor operator-(const Tensor& a, double s) { return ops::add(a, -s); }
inline Tensor operator-(double s, const Tensor& a) { return ops::rsub(s, a); }
inline Tensor operator*(const Tensor& a, double s) { return ops::mul(a, s); }
inline Tensor operator*(double s, const Tensor& a) { return ops::mul(a, s); }
inline Tensor operator/(const Tensor& a, double s) { return ops::mul(a, 1.0 / s); }
inline Tensor operator-(const Tensor& a) { return ops::neg(a); }
}  // namespace sb
