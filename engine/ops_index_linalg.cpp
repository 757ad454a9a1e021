// Batched matmul, cross product and normalisation (engine/ops.h). matmul's backward is two matmuls
// with transposes; cross's is two crosses; normalize is a composite of norm_over, clamp_min and div.
#include "engine/op_support.h"
#include "kernels/index_linalg.h"

namespace sb::ops {

using detail::dispatch_float;
using detail::norm_axis;

Tensor matmul(const Tensor& a, const Tensor& b) {
  detail::check_same("matmul", a, b);
  SB_CHECK(a.dim() >= 2 && b.dim() >= 2, "[matmul] expected tensors of at least 2 dims, got {} and {}", a.describe(),
           b.describe());
  const int64_t m = a.size(-2), k = a.size(-1), n = b.size(-1);
  SB_CHECK(b.size(-2) == k, "[matmul] inner sizes differ: {} x {}", a.describe(), b.describe());
  Shape ba(a.shape().begin(), a.shape().end() - 2), bb(b.shape().begin(), b.shape().end() - 2);
  const size_t nb = std::max(ba.size(), bb.size());
  Shape batch(nb);
  for (size_t i = 0; i < nb; ++i) {
    const int64_t da = i < nb - ba.size() ? 1 : ba[i - (nb - ba.size())];
    const int64_t db = i < nb - bb.size() ? 1 : bb[i - (nb - bb.size())];
    SB_CHECK(da == db || da == 1 || db == 1, "[matmul] batch shapes of {} and {} do not broadcast", a.describe(),
             b.describe());
    batch[i] = da == 1 ? db : da;
  }
  Shape sa = batch, sb_ = batch, so = batch;
  sa.insert(sa.end(), {m, k});
  sb_.insert(sb_.end(), {k, n});
  so.insert(so.end(), {m, n});
  Tensor ac = expand(a.detach(), sa).contiguous(), bc = expand(b.detach(), sb_).contiguous();
  Tensor out = empty(so, a.dtype(), a.device());
  dispatch_float("matmul", a.dtype(), [&](auto tag) {
    using T = decltype(tag);
    SB_KERNEL(a.device(), matmul<T>)(shape_numel(batch), m, k, n, ac.data<T>(), bc.data<T>(), out.data<T>());
  });
  return record("matmul", out, {a, b}, [a, b](const Tensor& g) -> std::vector<Tensor> {
    Tensor ga = a.requires_grad() ? sum_to(matmul(g, transpose(b, -1, -2)), a.shape()) : Tensor();
    Tensor gb = b.requires_grad() ? sum_to(matmul(transpose(a, -1, -2), g), b.shape()) : Tensor();
    return {ga, gb};
  });
}

Tensor cross(const Tensor& a, const Tensor& b, int64_t axis) {
  detail::check_same("cross", a, b);
  SB_CHECK(a.shape() == b.shape(), "[cross] expected equal shapes, got {} and {}", a.describe(), b.describe());
  const int64_t ax = norm_axis("cross", axis, a.dim());
  SB_CHECK(a.size(ax) == 3, "[cross] expected size 3 at axis {}, got {}", ax, a.describe());
  int64_t outer = 1, inner = 1;
  for (int64_t d = 0; d < ax; ++d) outer *= a.size(d);
  for (int64_t d = ax + 1; d < a.dim(); ++d) inner *= a.size(d);
  Tensor ac = a.detach().contiguous(), bc = b.detach().contiguous();
  Tensor out = empty(a.shape(), a.dtype(), a.device());
  dispatch_float("cross", a.dtype(), [&](auto tag) {
    using T = decltype(tag);
    SB_KERNEL(a.device(), cross3<T>)(outer, inner, ac.data<T>(), bc.data<T>(), out.data<T>());
  });
  return record("cross", out, {a, b}, [a, b, ax](const Tensor& g) -> std::vector<Tensor> {
    // d<g, a x b>/da = b x g, d/db = g x a
    Tensor ga = a.requires_grad() ? cross(b, g, ax) : Tensor();
    Tensor gb = b.requires_grad() ? cross(g, a, ax) : Tensor();
    return {ga, gb};
  });
}

Tensor normalize(const Tensor& x, int64_t axis, double eps) { return div(x, clamp_min(norm_over(x, axis, true), eps)); }

}  // namespace sb::ops
