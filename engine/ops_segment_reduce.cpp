// Per-channel sums over ragged segments and their adjoint broadcast (engine/ops.h,
// kernels/segment_reduce.h), each the other's backward. Checked by tests/engine/test_ops_segment_reduce.cpp.
#include "engine/op_support.h"
#include "kernels/segment_reduce.h"

namespace sb::ops {

using detail::dispatch_float;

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
