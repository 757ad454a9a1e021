// Views (reshape, permute, slice, expand), concatenation, gathers along an axis and their adjoints,
// cumulative sums, copies and casts (engine/ops.h). Each backward is the op's adjoint written as an op:
// slice <-> slice_scatter, index_select <-> index_add, cumsum <-> reversed cumsum, expand <-> sum_to.
#include <numeric>

#include <map>
#include <tuple>

#include "engine/op_support.h"
#include "kernels/elementwise.h"
#include "kernels/index_linalg.h"
#include "kernels/reduce.h"

namespace sb::ops {

using detail::dispatch_float;
using detail::norm_axis;

namespace {

Tensor make_view(const Tensor& x, Shape shape, Shape strides, int64_t offset) {
  auto t = std::make_shared<TensorImpl>();
  t->storage = x.impl().storage;
  t->offset = offset;
  t->shape = std::move(shape);
  t->strides = std::move(strides);
  t->dtype = x.dtype();
  t->device = x.device();
  return Tensor(t);
}

// Contiguous copy of any strided tensor, no recording.
Tensor copy_contiguous(const Tensor& x) {
  Tensor out = empty(x.shape(), x.dtype(), x.device());
  const int nd = static_cast<int>(x.dim());
  auto run = [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(x.device(), copy_strided<T>)(nd, x.shape().data(), x.data<T>(), x.strides().data(), out.data<T>());
  };
  if (x.dtype() == DType::I64)
    run(int64_t{});
  else
    dispatch_float("contiguous", x.dtype(), run);
  return out;
}

// (outer, n, inner) sizes around an axis.
void split_axis(const Shape& s, int64_t axis, int64_t& outer, int64_t& n, int64_t& inner) {
  outer = 1;
  inner = 1;
  for (int64_t d = 0; d < axis; ++d) outer *= s[d];
  n = s[axis];
  for (size_t d = axis + 1; d < s.size(); ++d) inner *= s[d];
}

// The index as the kernels of `device` read it. The CPU kernels check every index; the CUDA kernels
// cannot report one without a synchronisation, so an index held on the host is checked here before it
// is uploaded (device-held indices are the engine's own, in range by construction).
Tensor index_for(const char* op, const Tensor& index, int64_t n, Device device) {
  if (device == Device::CUDA && index.device() == Device::CPU) {
    for (int64_t v : index.to_std<int64_t>()) SB_CHECK(v >= 0 && v < n, "[{}] index {} out of range [0, {})", op, v, n);
  }
  return index.to(device).contiguous();
}

}  // namespace

Tensor contiguous(const Tensor& x, bool force_copy) {
  Tensor out =
      (x.is_contiguous() && !force_copy) ? make_view(x, x.shape(), x.strides(), x.offset()) : copy_contiguous(x);
  return record("contiguous", out, {x}, [](const Tensor& g) -> std::vector<Tensor> { return {g}; });
}

Tensor cast(const Tensor& x, DType dtype) {
  if (x.dtype() == dtype) return x;
  SB_CHECK(x.dtype() != DType::I64 && dtype != DType::I64, "[cast] only float32 <-> float64, got {} -> {}",
           x.describe(), dtype_name(dtype));
  Tensor xc = x.detach().contiguous();
  Tensor out = empty(x.shape(), dtype, x.device());
  if (dtype == DType::F64)
    SB_KERNEL(x.device(), convert<float>)(x.numel(), xc.data<float>(), out.data<double>());
  else
    SB_KERNEL(x.device(), convert<double>)(x.numel(), xc.data<double>(), out.data<float>());
  DType from = x.dtype();
  return record("cast", out, {x}, [from](const Tensor& g) -> std::vector<Tensor> { return {cast(g, from)}; });
}

Tensor reshape(const Tensor& x, const Shape& shape_in) {
  Shape shape = shape_in;
  int64_t known = 1, infer = -1;
  for (size_t i = 0; i < shape.size(); ++i) {
    if (shape[i] == -1) {
      SB_CHECK(infer < 0, "[reshape] at most one -1 in {}", shape_str(shape_in));
      infer = static_cast<int64_t>(i);
    } else {
      known *= shape[i];
    }
  }
  if (infer >= 0) {
    SB_CHECK(known > 0 && x.numel() % known == 0, "[reshape] cannot reshape {} to {}", x.describe(),
             shape_str(shape_in));
    shape[infer] = x.numel() / known;
  }
  SB_CHECK(shape_numel(shape) == x.numel(), "[reshape] expected {} elements for {}, got {}", shape_numel(shape),
           shape_str(shape), x.describe());
  Tensor base = x.is_contiguous() ? x.detach() : copy_contiguous(x);
  Tensor out = make_view(base, shape, contiguous_strides(shape), base.offset());
  Shape xs = x.shape();
  return record("reshape", out, {x}, [xs](const Tensor& g) -> std::vector<Tensor> { return {reshape(g, xs)}; });
}

Tensor permute(const Tensor& x, const std::vector<int64_t>& dims) {
  const int64_t nd = x.dim();
  SB_CHECK(static_cast<int64_t>(dims.size()) == nd, "[permute] expected {} dims, got {}", nd, dims.size());
  Shape shape(nd), strides(nd);
  std::vector<int64_t> inv(nd, -1);
  for (int64_t i = 0; i < nd; ++i) {
    const int64_t d = norm_axis("permute", dims[i], nd);
    SB_CHECK(inv[d] < 0, "[permute] dimension {} repeated", d);
    inv[d] = i;
    shape[i] = x.size(d);
    strides[i] = x.strides()[d];
  }
  Tensor out = make_view(x, shape, strides, x.offset());
  return record("permute", out, {x}, [inv](const Tensor& g) -> std::vector<Tensor> { return {permute(g, inv)}; });
}

Tensor transpose(const Tensor& x, int64_t a, int64_t b) {
  std::vector<int64_t> dims(x.dim());
  std::iota(dims.begin(), dims.end(), 0);
  std::swap(dims[norm_axis("transpose", a, x.dim())], dims[norm_axis("transpose", b, x.dim())]);
  return permute(x, dims);
}

Tensor slice(const Tensor& x, int64_t axis, int64_t start, int64_t end, int64_t step) {
  const int64_t ax = norm_axis("slice", axis, x.dim());
  const int64_t n = x.size(ax);
  if (start < 0) start += n;
  if (end < 0) end += n;
  SB_CHECK(step >= 1 && start >= 0 && start <= end && end <= n, "[slice] range [{}:{}:{}] invalid for size {} of {}",
           start, end, step, n, x.describe());
  Shape shape = x.shape(), strides = x.strides();
  shape[ax] = (end - start + step - 1) / step;
  strides[ax] *= step;
  Tensor out = make_view(x, shape, strides, x.offset() + start * x.strides()[ax]);
  Shape xs = x.shape();
  return record("slice", out, {x}, [xs, ax, start, step](const Tensor& g) -> std::vector<Tensor> {
    return {slice_scatter(g, xs, ax, start, step)};
  });
}

Tensor slice_scatter(const Tensor& x, const Shape& shape, int64_t axis, int64_t start, int64_t step) {
  const int64_t ax = norm_axis("slice_scatter", axis, x.dim());
  const int64_t n = x.size(ax);
  if (step == 1) {
    // A contiguous range: zeros, then one block copy (two kernels, linear in the output). Through
    // index_add every output element would scan the whole index list, quadratic in the axis length, and
    // the backward of every time-axis slice of a long clip went that way.
    SB_CHECK(static_cast<int64_t>(shape.size()) == x.dim() && start >= 0 && start + n <= shape[ax],
             "[slice_scatter] {} does not fit {} at {} along axis {}", x.describe(), shape_str(shape), start, ax);
    for (int64_t d = 0; d < x.dim(); ++d)
      SB_CHECK(d == ax || shape[d] == x.size(d), "[slice_scatter] {} does not fit {} off axis {}", x.describe(),
               shape_str(shape), ax);
    Tensor out = zeros(shape, x.dtype(), x.device());
    int64_t outer, n_src, inner;
    split_axis(x.shape(), ax, outer, n_src, inner);
    Tensor xc = x.detach().contiguous();
    dispatch_float("slice_scatter", x.dtype(), [&](auto tag) {
      using T = decltype(tag);
      SB_KERNEL(out.device(), copy_into_axis<T>)(outer, n_src, inner, xc.data<T>(), shape[ax], start, out.data<T>());
    });
    return record("slice_scatter", out, {x},
                  [ax, start, n](const Tensor& g) -> std::vector<Tensor> { return {slice(g, ax, start, start + n)}; });
  }
  auto make_index = [&] {
    std::vector<int64_t> idx(static_cast<size_t>(n));
    for (size_t j = 0; j < idx.size(); ++j) idx[j] = start + static_cast<int64_t>(j) * step;
    return from_indices(idx);
  };
  Tensor index;
  if (x.device() == Device::CUDA) {
    // Training repeats the same slices every step: keep their device index tensors, so a backward does
    // not upload (and wait for) the same index again. Host-side state, used from one thread.
    static std::map<std::tuple<int64_t, int64_t, int64_t>, Tensor> cache;
    Tensor& c = cache[{start, step, n}];
    if (!c.defined()) c = make_index().to(Device::CUDA);
    index = c;
  } else {
    index = make_index();
  }
  Tensor out = index_add(x, ax, index, shape[ax]);
  SB_CHECK(out.shape() == shape, "[slice_scatter] expected {}, got {}", shape_str(shape), out.describe());
  return out;
}

Tensor expand(const Tensor& x, const Shape& shape) {
  const int64_t lead = static_cast<int64_t>(shape.size()) - x.dim();
  SB_CHECK(lead >= 0, "[expand] cannot expand {} to {}", x.describe(), shape_str(shape));
  Shape strides(shape.size(), 0);
  for (int64_t d = 0; d < x.dim(); ++d) {
    const int64_t xd = x.size(d), td = shape[lead + d];
    SB_CHECK(xd == td || xd == 1, "[expand] cannot expand {} to {}", x.describe(), shape_str(shape));
    strides[lead + d] = xd == 1 && td != 1 ? 0 : x.strides()[d];
  }
  Tensor out = make_view(x, shape, strides, x.offset());
  Shape xs = x.shape();
  return record("expand", out, {x}, [xs](const Tensor& g) -> std::vector<Tensor> { return {sum_to(g, xs)}; });
}

Tensor unsqueeze(const Tensor& x, int64_t axis) {
  const int64_t ax = axis < 0 ? axis + x.dim() + 1 : axis;
  SB_CHECK(ax >= 0 && ax <= x.dim(), "[unsqueeze] axis {} out of range for {}", axis, x.describe());
  Shape s = x.shape();
  s.insert(s.begin() + ax, 1);
  return reshape(x, s);
}

Tensor squeeze(const Tensor& x, int64_t axis) {
  const int64_t ax = norm_axis("squeeze", axis, x.dim());
  SB_CHECK(x.size(ax) == 1, "[squeeze] expected size 1 at axis {}, got {}", ax, x.describe());
  Shape s = x.shape();
  s.erase(s.begin() + ax);
  return reshape(x, s);
}

Tensor concat(const std::vector<Tensor>& xs, int64_t axis) {
  SB_CHECK(!xs.empty(), "[concat] expected at least one tensor");
  const int64_t ax = norm_axis("concat", axis, xs[0].dim());
  Shape shape = xs[0].shape();
  int64_t total = 0;
  for (auto& t : xs) {
    detail::check_same("concat", xs[0], t);
    SB_CHECK(t.dim() == xs[0].dim(), "[concat] expected {}-d tensors, got {}", xs[0].dim(), t.describe());
    for (int64_t d = 0; d < t.dim(); ++d)
      SB_CHECK(d == ax || t.size(d) == shape[d], "[concat] expected {} off axis {}, got {}", shape_str(shape), ax,
               t.describe());
    total += t.size(ax);
  }
  shape[ax] = total;
  Tensor out = empty(shape, xs[0].dtype(), xs[0].device());
  int64_t outer, n, inner, off = 0;
  std::vector<int64_t> sizes;
  for (auto& t : xs) {
    split_axis(t.shape(), ax, outer, n, inner);
    Tensor tc = t.detach().contiguous();
    dispatch_float("concat", t.dtype(), [&](auto tag) {
      using T = decltype(tag);
      SB_KERNEL(out.device(), copy_into_axis<T>)(outer, n, inner, tc.data<T>(), total, off, out.data<T>());
    });
    sizes.push_back(n);
    off += n;
  }
  return record("concat", out, xs, [sizes, ax](const Tensor& g) -> std::vector<Tensor> {
    std::vector<Tensor> gs;
    int64_t o = 0;
    for (auto s : sizes) {
      gs.push_back(slice(g, ax, o, o + s));
      o += s;
    }
    return gs;
  });
}

Tensor index_select(const Tensor& x, int64_t axis, const Tensor& index) {
  SB_CHECK(index.dtype() == DType::I64 && index.dim() == 1, "[index_select] expected a 1-d int64 index, got {}",
           index.describe());
  const int64_t ax = norm_axis("index_select", axis, x.dim());
  int64_t outer, n, inner;
  split_axis(x.shape(), ax, outer, n, inner);
  Shape shape = x.shape();
  shape[ax] = index.numel();
  Tensor out = empty(shape, x.dtype(), x.device());
  Tensor xc = x.detach().contiguous(), ic = index_for("index_select", index, n, x.device());
  dispatch_float("index_select", x.dtype(), [&](auto tag) {
    using T = decltype(tag);
    SB_KERNEL(x.device(), index_select<T>)
    (outer, n, inner, ic.data<int64_t>(), ic.numel(), xc.data<T>(), out.data<T>());
  });
  return record("index_select", out, {x},
                [ax, ic, n](const Tensor& g) -> std::vector<Tensor> { return {index_add(g, ax, ic, n)}; });
}

Tensor index_add(const Tensor& x, int64_t axis, const Tensor& index, int64_t n_out) {
  SB_CHECK(index.dtype() == DType::I64 && index.dim() == 1, "[index_add] expected a 1-d int64 index, got {}",
           index.describe());
  const int64_t ax = norm_axis("index_add", axis, x.dim());
  int64_t outer, n, inner;
  split_axis(x.shape(), ax, outer, n, inner);
  SB_CHECK(n == index.numel(), "[index_add] expected {} indices, got {}", n, index.numel());
  Shape shape = x.shape();
  shape[ax] = n_out;
  Tensor out = empty(shape, x.dtype(), x.device());
  Tensor xc = x.detach().contiguous(), ic = index_for("index_add", index, n_out, x.device());
  dispatch_float("index_add", x.dtype(), [&](auto tag) {
    using T = decltype(tag);
    SB_KERNEL(x.device(), index_add<T>)(outer, n_out, inner, ic.data<int64_t>(), n, xc.data<T>(), out.data<T>());
  });
  return record("index_add", out, {x},
                [ax, ic](const Tensor& g) -> std::vector<Tensor> { return {index_select(g, ax, ic)}; });
}

Tensor cumsum(const Tensor& x, int64_t axis, bool reverse) {
  const int64_t ax = norm_axis("cumsum", axis, x.dim());
  int64_t outer, n, inner;
  split_axis(x.shape(), ax, outer, n, inner);
  Tensor xc = x.detach().contiguous();
  Tensor out = empty(x.shape(), x.dtype(), x.device());
  dispatch_float("cumsum", x.dtype(), [&](auto tag) {
    using T = decltype(tag);
    SB_KERNEL(x.device(), cumsum<T>)(outer, n, inner, reverse, xc.data<T>(), out.data<T>());
  });
  return record("cumsum", out, {x},
                [ax, reverse](const Tensor& g) -> std::vector<Tensor> { return {cumsum(g, ax, !reverse)}; });
}

}  // namespace sb::ops
