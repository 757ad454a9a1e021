// Reflect padding along time per ragged segment and its adjoint (engine/ops.h, kernels/pad.h), each the
// other's backward so backward formulas are ops again. Checked by tests/engine/test_ops_pad.cpp.
#include "engine/op_support.h"
#include "kernels/pad.h"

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

}  // namespace sb::ops
