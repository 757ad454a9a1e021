// Linear resampling along time per ragged segment and its adjoint (engine/ops.h, kernels/resample.h),
// each the other's backward. Checked by tests/engine/test_ops_resample.cpp.
#include "engine/op_support.h"
#include "kernels/resample.h"

namespace sb::ops {

using detail::dispatch_float;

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

}  // namespace sb::ops
