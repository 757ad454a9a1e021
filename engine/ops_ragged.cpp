// Ragged time-series ops: reflect padding, linear resampling, per-channel sums over segments, each paired
// with its adjoint op so backward formulas are ops again (engine/ops.h, kernels/pad.h, resample.h).
#include "engine/op_support.h"
#include "kernels/pad.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"

namespace sb::ops {

using detail::dispatch_float;

namespace {
Segs padded(const Segs& s, int64_t pad) {
  std::vector<int64_t> len(s->len);
  for (auto& l : len) l += 2 * pad;
  return make_segments(std::move(len));
}
}  // namespace

Tensor reflect_pad(const Tensor& x, int64_t pad, const Segs& segs) {
  const int64_t C = ragged_channels("reflect_pad", x, segs);
  Segs ps = padded(segs, pad);
  Tensor xc = x.detach().contiguous();
  Tensor out = empty(ragged_shape(x, ps, C), x.dtype(), x.device());
  dispatch_float("reflect_pad", x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(x.device(), reflect_pad_forward<T>)(C, segs->view(x.device()), pad, xc.data<T>(), out.data<T>());
  });
  return record("reflect_pad", out, {x},
                [pad, segs](const Tensor& g) -> std::vector<Tensor> { return {reflect_pad_adjoint(g, pad, segs)}; });
}

Tensor reflect_pad_adjoint(const Tensor& g, int64_t pad, const Segs& segs) {
  Segs ps = padded(segs, pad);
  const int64_t C = ragged_channels("reflect_pad_adjoint", g, ps);
  Tensor gc = g.detach().contiguous();
  Tensor out = empty(ragged_shape(g, segs, C), g.dtype(), g.device());
  dispatch_float("reflect_pad_adjoint", g.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(g.device(), reflect_pad_adjoint<T>)(C, segs->view(g.device()), pad, gc.data<T>(), out.data<T>());
  });
  return record("reflect_pad_adjoint", out, {g},
                [pad, segs](const Tensor& gg) -> std::vector<Tensor> { return {reflect_pad(gg, pad, segs)}; });
}

Tensor resample_linear(const Tensor& x, const Segs& in, const Segs& out_s) {
  SB_CHECK(in->count() == out_s->count(), "[resample_linear] expected {} output segments, got {}", in->count(),
           out_s->count());
  const int64_t C = ragged_channels("resample_linear", x, in);
  Tensor xc = x.detach().contiguous();
  Tensor out = empty(ragged_shape(x, out_s, C), x.dtype(), x.device());
  dispatch_float("resample_linear", x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(x.device(), resample_linear_forward<T>)
    (C, in->view(x.device()), out_s->view(x.device()), xc.data<T>(), out.data<T>());
  });
  return record("resample_linear", out, {x}, [in, out_s](const Tensor& g) -> std::vector<Tensor> {
    return {resample_linear_adjoint(g, in, out_s)};
  });
}

Tensor resample_linear_adjoint(const Tensor& g, const Segs& in, const Segs& out_s) {
  const int64_t C = ragged_channels("resample_linear_adjoint", g, out_s);
  Tensor gc = g.detach().contiguous();
  Tensor out = empty(ragged_shape(g, in, C), g.dtype(), g.device());
  dispatch_float("resample_linear_adjoint", g.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(g.device(), resample_linear_adjoint<T>)
    (C, in->view(g.device()), out_s->view(g.device()), gc.data<T>(), out.data<T>());
  });
  return record("resample_linear_adjoint", out, {g},
                [in, out_s](const Tensor& gg) -> std::vector<Tensor> { return {resample_linear(gg, in, out_s)}; });
}

Tensor segment_channel_sum(const Tensor& x, const Segs& segs, bool per_segment) {
  const int64_t C = ragged_channels("segment_channel_sum", x, segs);
  Tensor xc = x.detach().contiguous();
  Shape os = per_segment ? Shape{segs->count(), C} : Shape{C};
  Tensor out = empty(os, x.dtype(), x.device());
  dispatch_float("segment_channel_sum", x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(x.device(), segment_channel_sum<T>)(C, segs->view(x.device()), per_segment, xc.data<T>(), out.data<T>());
  });
  Shape xs = x.shape();
  return record("segment_channel_sum", out, {x}, [segs, per_segment, xs](const Tensor& g) -> std::vector<Tensor> {
    return {segment_channel_broadcast(g, segs, per_segment, xs)};
  });
}

Tensor segment_channel_broadcast(const Tensor& v, const Segs& segs, bool per_segment, const Shape& like_shape) {
  const int64_t C = per_segment ? v.size(-1) : v.numel();
  SB_CHECK(!per_segment || (v.dim() == 2 && v.size(0) == segs->count()),
           "[segment_channel_broadcast] expected ({}, C), got {}", segs->count(), v.describe());
  SB_CHECK(shape_numel(like_shape) == C * segs->total, "[segment_channel_broadcast] expected {} elements, got {}",
           C * segs->total, shape_str(like_shape));
  Tensor vc = v.detach().contiguous();
  Tensor out = empty(like_shape, v.dtype(), v.device());
  dispatch_float("segment_channel_broadcast", v.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(v.device(), segment_channel_broadcast<T>)
    (C, segs->view(v.device()), per_segment, vc.data<T>(), out.data<T>());
  });
  return record("segment_channel_broadcast", out, {v}, [segs, per_segment](const Tensor& g) -> std::vector<Tensor> {
    return {segment_channel_sum(g, segs, per_segment)};
  });
}

}  // namespace sb::ops
