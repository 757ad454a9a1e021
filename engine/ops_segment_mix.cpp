// The per-segment mix x alpha_k + y (1 - alpha_k) (engine/ops.h): the critic's interpolates for the
// gradient penalty as one kernel (kernels/segment_reduce.h) where the composite takes a broadcast and three
// elementwise launches. Its backward is written in ops (the mix itself and segment sums), so every order
// of gradient works. Checked by tests/engine/test_ops_segment_mix.cpp (gradchecks, composite bits) and on
// the GPU by tests/parity/parity_table.cpp.
#include "engine/op_support.h"
#include "kernels/segment_reduce.h"

namespace sb::ops {

using detail::dispatch_float;

namespace {

// alpha as a (count, 1)-per-segment field over x's shape: the composite's broadcast.
Tensor alpha_field(const Tensor& alpha, const Segs& segs, const Shape& like) {
  const int64_t n = segs->count(), C = shape_numel(like) / std::max<int64_t>(1, segs->total);
  Tensor per = alpha.numel() == 1 ? expand(reshape(alpha, {1, 1}), {n, C}) : expand(reshape(alpha, {n, 1}), {n, C});
  return segment_channel_broadcast(per.contiguous(), segs, true, like);
}

void check_mix(const Tensor& x, const Tensor& y, const Tensor& alpha, const Segs& segs) {
  detail::check_same("segment_mix", x, y);
  detail::check_same("segment_mix", x, alpha);
  SB_CHECK(x.shape() == y.shape(), "[segment_mix] expected x and y alike, got {} and {}", x.describe(), y.describe());
  SB_CHECK(alpha.numel() == 1 || alpha.numel() == segs->count(),
           "[segment_mix] expected 1 or {} mixing weights (one per segment), got {}", segs->count(), alpha.describe());
  ragged_channels("segment_mix", x, segs);
}

}  // namespace

Tensor segment_mix(const Tensor& x, const Tensor& y, const Tensor& alpha, const Segs& segs) {
  check_mix(x, y, alpha, segs);
  const int64_t C = ragged_channels("segment_mix", x, segs);
  const bool shared = alpha.numel() == 1 && segs->count() != 1;
  Tensor xc = x.detach().contiguous(), yc = y.detach().contiguous(), ac = alpha.detach().contiguous();
  Tensor out = empty(x.shape(), x.dtype(), x.device());
  dispatch_float("segment_mix", x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(x.device(), segment_mix<T>)
    (C, segs->view(x.device()), shared, xc.data<T>(), yc.data<T>(), ac.data<T>(), out.data<T>());
  });
  return record("segment_mix", out, {x, y, alpha}, [x, y, alpha, segs](const Tensor& g) -> std::vector<Tensor> {
    // d/dx = g a, d/dy = g (1 - a): the mix of g with zeros; d/da_k = sum over segment k of g (x - y).
    Tensor z = zeros(g.shape(), g.dtype(), g.device());
    Tensor gx = x.requires_grad() ? segment_mix(g, z, alpha, segs) : Tensor();
    Tensor gy = y.requires_grad() ? segment_mix(z, g, alpha, segs) : Tensor();
    Tensor ga;
    if (alpha.requires_grad()) {
      Tensor per = sum(segment_channel_sum(mul(g, sub(x, y)), segs, true), {1});  // (count)
      ga = reshape(alpha.numel() == 1 ? sum(per) : per, alpha.shape());
    }
    return {gx, gy, ga};
  });
}

Tensor segment_mix_composite(const Tensor& x, const Tensor& y, const Tensor& alpha, const Segs& segs) {
  check_mix(x, y, alpha, segs);
  Tensor a = alpha_field(alpha, segs, x.shape());
  return add(mul(x, a), mul(y, rsub(1.0, a)));
}

}  // namespace sb::ops
