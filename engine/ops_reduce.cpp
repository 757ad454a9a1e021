// Reductions (sum, mean, max, L2 norm over an axis, sum_to) and their backward formulas (engine/ops.h).
// The input is permuted so the reduced axes come last and reduced with the deterministic row kernels.
#include <algorithm>
#include <numeric>

#include "engine/op_support.h"
#include "kernels/reduce.h"

namespace sb::ops {

using detail::dispatch_float;
using detail::norm_axis;

namespace {

struct ReducePlan {
  std::vector<int64_t> kept, reduced;
  Shape out_shape, keep_shape;  // without and with the reduced axes as 1
  int64_t rows = 1, n = 1;
};

ReducePlan plan_reduce(const char* op, const Tensor& x, std::vector<int64_t> axes, bool keepdim) {
  ReducePlan p;
  const int64_t nd = x.dim();
  for (auto& a : axes) a = norm_axis(op, a, nd);
  std::sort(axes.begin(), axes.end());
  axes.erase(std::unique(axes.begin(), axes.end()), axes.end());
  for (int64_t d = 0; d < nd; ++d) {
    const bool red = std::binary_search(axes.begin(), axes.end(), d);
    (red ? p.reduced : p.kept).push_back(d);
    p.keep_shape.push_back(red ? 1 : x.size(d));
    if (!red) p.out_shape.push_back(x.size(d));
    (red ? p.n : p.rows) *= x.size(d);
  }
  if (keepdim) p.out_shape = p.keep_shape;
  return p;
}

// x permuted to (kept..., reduced...) and made contiguous, without recording.
Tensor rows_view(const Tensor& x, const ReducePlan& p) {
  std::vector<int64_t> perm(p.kept);
  perm.insert(perm.end(), p.reduced.begin(), p.reduced.end());
  return permute(x.detach(), perm).contiguous();
}

// The row sums' chunk partials (kernels/reduce.h), on x's device; undefined where none are needed.
Tensor sum_workspace(int64_t rows, int64_t n, const Tensor& x) {
  const int64_t k = kern::row_sum_work(rows, n);
  return k > 0 ? empty({k}, x.dtype(), x.device()) : Tensor();
}

template <class T>
T* work_data(Tensor& work) {
  return work.defined() ? work.data<T>() : nullptr;
}

}  // namespace

Tensor sum(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim) {
  ReducePlan p = plan_reduce("sum", x, axes, keepdim);
  Tensor xr = rows_view(x, p);
  Tensor out = empty(p.out_shape, x.dtype(), x.device());
  dispatch_float("sum", x.dtype(), [&](auto t) {
    using T = decltype(t);
    Tensor work = sum_workspace(p.rows, p.n, x);
    SB_KERNEL(x.device(), sum_rows<T>)(p.rows, p.n, xr.data<T>(), out.data<T>(), work_data<T>(work));
  });
  Shape xs = x.shape(), ks = p.keep_shape;
  return record("sum", out, {x},
                [xs, ks](const Tensor& g) -> std::vector<Tensor> { return {expand(reshape(g, ks), xs)}; });
}

Tensor sum(const Tensor& x) {
  std::vector<int64_t> all(x.dim());
  std::iota(all.begin(), all.end(), 0);
  return sum(x, all, false);
}

Tensor weighted_row_sums(const Tensor& x, const Tensor& w, int64_t rows) {
  detail::check_same("weighted_row_sums", x, w);
  SB_CHECK(x.numel() == w.numel() && rows >= 1 && x.numel() % rows == 0,
           "[weighted_row_sums] expected x and w of one size splitting into {} rows, got {} and {}", rows, x.describe(),
           w.describe());
  const int64_t n = x.numel() / rows;
  Tensor xc = x.detach().contiguous(), wc = w.detach().contiguous();
  Tensor out = empty({rows}, x.dtype(), x.device());
  dispatch_float("weighted_row_sums", x.dtype(), [&](auto t) {
    using T = decltype(t);
    Tensor work = sum_workspace(rows, n, x);
    SB_KERNEL(x.device(), sum_rows_weighted<T>)(rows, n, xc.data<T>(), wc.data<T>(), out.data<T>(), work_data<T>(work));
  });
  return record("weighted_row_sums", out, {x, w}, [x, w, rows, n](const Tensor& g) -> std::vector<Tensor> {
    // d/dx[r, i] = g[r] w[r, i]: g broadcast over the row by the product itself, so nothing is copied.
    Tensor gr = reshape(g, {rows, 1});
    Tensor gx = x.requires_grad() ? reshape(mul(gr, reshape(w, {rows, n})), x.shape()) : Tensor();
    Tensor gw = w.requires_grad() ? reshape(mul(gr, reshape(x, {rows, n})), w.shape()) : Tensor();
    return {gx, gw};
  });
}

Tensor weighted_sum(const Tensor& x, const Tensor& w) { return reshape(weighted_row_sums(x, w, 1), {}); }

Tensor mean(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim) {
  ReducePlan p = plan_reduce("mean", x, axes, keepdim);
  SB_CHECK(p.n > 0, "[mean] expected a non-empty reduction, got {}", x.describe());
  return mul(sum(x, axes, keepdim), 1.0 / static_cast<double>(p.n));
}

Tensor mean(const Tensor& x) {
  SB_CHECK(x.numel() > 0, "[mean] expected a non-empty tensor");
  return mul(sum(x), 1.0 / static_cast<double>(x.numel()));
}

Tensor max(const Tensor& x, int64_t axis, bool keepdim) {
  ReducePlan p = plan_reduce("max", x, {axis}, keepdim);
  SB_CHECK(p.n > 0, "[max] expected a non-empty axis, got {}", x.describe());
  Tensor xr = rows_view(x, p);
  Tensor out = empty(p.out_shape, x.dtype(), x.device());
  std::vector<int64_t> arg(static_cast<size_t>(p.rows));
  Tensor arg_dev = x.device() == Device::CUDA ? empty({p.rows}, DType::I64, Device::CUDA) : Tensor();
  dispatch_float("max", x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(x.device(), max_rows<T>)
    (p.rows, p.n, xr.data<T>(), out.data<T>(), arg_dev.defined() ? arg_dev.data<int64_t>() : arg.data());
  });
  if (arg_dev.defined()) arg = arg_dev.to_std<int64_t>();  // the one-hot below is built on the host
  // The one-hot of the chosen element in x's layout: a constant for the backward.
  const int64_t ax = norm_axis("max", axis, x.dim());
  Tensor onehot_rows = zeros({p.rows, p.n}, x.dtype());
  dispatch_float("max", x.dtype(), [&](auto t) {
    using T = decltype(t);
    T* m = onehot_rows.data<T>();
    for (int64_t r = 0; r < p.rows; ++r) m[r * p.n + arg[r]] = T(1);
  });
  Shape perm_shape;
  for (auto d : p.kept) perm_shape.push_back(x.size(d));
  perm_shape.push_back(p.n);
  std::vector<int64_t> inv(x.dim());
  {
    std::vector<int64_t> perm(p.kept);
    perm.push_back(ax);
    for (size_t i = 0; i < perm.size(); ++i) inv[perm[i]] = static_cast<int64_t>(i);
  }
  Tensor onehot = permute(reshape(onehot_rows, perm_shape), inv).contiguous().to(x.device());
  Shape xs = x.shape(), ks = p.keep_shape;
  return record("max", out, {x}, [onehot, xs, ks](const Tensor& g) -> std::vector<Tensor> {
    return {mul(expand(reshape(g, ks), xs), onehot)};
  });
}

Tensor norm_over(const Tensor& x, int64_t axis, bool keepdim) {
  ReducePlan p = plan_reduce("norm_over", x, {axis}, keepdim);
  Tensor xr = rows_view(x, p);
  Tensor out = empty(p.out_shape, x.dtype(), x.device());
  dispatch_float("norm_over", x.dtype(), [&](auto t) {
    using T = decltype(t);
    Tensor work = sum_workspace(p.rows, p.n, x);
    SB_KERNEL(x.device(), norm_rows<T>)(p.rows, p.n, xr.data<T>(), out.data<T>(), work_data<T>(work));
  });
  Shape xs = x.shape(), ks = p.keep_shape;
  return record("norm_over", out, {x}, [x, axis, xs, ks](const Tensor& g) -> std::vector<Tensor> {
    // d||x||/dx = x / ||x||, and 0 where ||x|| = 0; the norm is recomputed so this stays differentiable.
    Tensor inv = reciprocal_or_zero(norm_over(x, axis, true));
    return {mul(x, mul(expand(reshape(g, ks), xs), inv))};
  });
}

Tensor sum_to(const Tensor& x, const Shape& shape) {
  if (x.shape() == shape) return x;
  const int64_t lead = x.dim() - static_cast<int64_t>(shape.size());
  SB_CHECK(lead >= 0, "[sum_to] cannot reduce {} to {}", x.describe(), shape_str(shape));
  std::vector<int64_t> axes;
  for (int64_t d = 0; d < lead; ++d) axes.push_back(d);
  for (size_t i = 0; i < shape.size(); ++i) {
    const int64_t xd = x.size(lead + static_cast<int64_t>(i));
    SB_CHECK(shape[i] == xd || shape[i] == 1, "[sum_to] cannot reduce {} to {}", x.describe(), shape_str(shape));
    if (shape[i] == 1 && xd != 1) axes.push_back(lead + static_cast<int64_t>(i));
  }
  if (axes.empty()) return reshape(x, shape);
  return reshape(sum(x, axes, true), shape);
}

}  // namespace sb::ops
