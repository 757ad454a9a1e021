// The fused skeleton convolution op and its two adjoint ops (engine/ops.h, kernels/skeleton_conv.h).
// The three are closed under differentiation — conv' = {backward_data, backward_weight},
// backward_data' = {conv, backward_weight}, backward_weight' = {backward_data, conv} — so gradients of
// any order stay on the block-sparse kernels. skeleton_conv_composite is the oracle from basic ops.
#include "engine/op_support.h"
#include "kernels/skeleton_conv.h"

namespace sb::ops {

using detail::dispatch_float;

namespace {

void check_conv(const char* op, const Tensor& x, const Tensor& w, const Tensor& b, const Topology& topo,
                const Segs& segs, int64_t x_channels_expected) {
  SB_CHECK(topo != nullptr, "[{}] expected a topology", op);
  SB_CHECK(w.dim() == 3 && w.size(0) == topo->cout() && w.size(1) == topo->cin() && w.size(2) == topo->ksize,
           "[{}] expected weight ({}, {}, {}), got {}", op, topo->cout(), topo->cin(), topo->ksize, w.describe());
  if (x.defined()) {
    detail::check_same(op, x, w);
    const int64_t C = ragged_channels(op, x, segs);
    SB_CHECK(C == x_channels_expected, "[{}] expected {} channels per frame, got {} ({})", op, x_channels_expected, C,
             x.describe());
  }
  if (b.defined()) {
    detail::check_same(op, b, w);
    SB_CHECK(b.numel() == topo->cout(), "[{}] expected bias ({}), got {}", op, topo->cout(), b.describe());
  }
  for (int64_t k = 0; k < segs->count(); ++k)
    SB_CHECK(segs->len[k] >= topo->pad() + 1, "[{}] segment {} has {} frames; kernel {} needs at least {}", op, k,
             segs->len[k], topo->ksize, topo->pad() + 1);
}

}  // namespace

Tensor skeleton_conv(const Tensor& x, const Tensor& w, const Tensor& b, const Topology& topo, const Segs& segs,
                     std::optional<double> leaky_slope) {
  check_conv("skeleton_conv", x, w, b, topo, segs, topo ? topo->cin() : 0);
  Tensor xc = x.detach().contiguous(), wc = w.detach().contiguous();
  Tensor bc = b.defined() ? b.detach().contiguous() : Tensor();
  Tensor out = empty(ragged_shape(x, segs, topo->cout()), x.dtype(), x.device());
  const kern::SkelConvGeom geom = topo->geom(out.device());
  dispatch_float("skeleton_conv", x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(out.device(), skeleton_conv_forward<T>)
    (geom, segs->view(out.device()), xc.data<T>(), wc.data<T>(), bc.defined() ? bc.data<T>() : nullptr, out.data<T>(),
     leaky_slope.has_value(), static_cast<T>(leaky_slope.value_or(1.0)));
  });
  // leaky_relu's derivative is read from the output's sign (same as the pre-activation's for slope > 0);
  // it is piecewise constant, so a detached copy is exact for every order.
  Tensor y_const = leaky_slope ? out.detach() : Tensor();
  return record("skeleton_conv", out, {x, w, b},
                [x, w, b, topo, segs, leaky_slope, y_const](const Tensor& g) -> std::vector<Tensor> {
                  Tensor gu = leaky_slope ? mul(g, leaky_mask(y_const, *leaky_slope)) : g;
                  Tensor gx = x.requires_grad() ? skeleton_conv_backward_data(gu, w, topo, segs, x.shape()) : Tensor();
                  Tensor gw = w.requires_grad() ? skeleton_conv_backward_weight(x, gu, topo, segs) : Tensor();
                  Tensor gb = b.defined() && b.requires_grad()
                                  ? reshape(segment_channel_sum(gu, segs, false), b.shape())
                                  : Tensor();
                  return {gx, gw, gb};
                });
}

Tensor skeleton_conv_backward_data(const Tensor& gy, const Tensor& w, const Topology& topo, const Segs& segs,
                                   const Shape& x_shape) {
  check_conv("skeleton_conv_backward_data", gy, w, Tensor(), topo, segs, topo ? topo->cout() : 0);
  SB_CHECK(shape_numel(x_shape) == topo->cin() * segs->total,
           "[skeleton_conv_backward_data] expected {} input elements, got {}", topo->cin() * segs->total,
           shape_str(x_shape));
  Tensor gc = gy.detach().contiguous(), wc = w.detach().contiguous();
  Tensor out = empty(x_shape, gy.dtype(), gy.device());
  const kern::SkelConvGeom geom = topo->geom(out.device());
  dispatch_float("skeleton_conv_backward_data", gy.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(out.device(), skeleton_conv_backward_data<T>)
    (geom, segs->view(out.device()), gc.data<T>(), wc.data<T>(), out.data<T>());
  });
  return record("skeleton_conv_backward_data", out, {gy, w},
                [gy, w, topo, segs](const Tensor& v) -> std::vector<Tensor> {
                  Tensor ggy = gy.requires_grad() ? skeleton_conv(v, w, Tensor(), topo, segs) : Tensor();
                  Tensor gw = w.requires_grad() ? skeleton_conv_backward_weight(v, gy, topo, segs) : Tensor();
                  return {ggy, gw};
                });
}

Tensor skeleton_conv_backward_weight(const Tensor& x, const Tensor& gy, const Topology& topo, const Segs& segs) {
  SB_CHECK(topo != nullptr, "[skeleton_conv_backward_weight] expected a topology");
  detail::check_same("skeleton_conv_backward_weight", x, gy);
  SB_CHECK(ragged_channels("skeleton_conv_backward_weight", x, segs) == topo->cin() &&
               ragged_channels("skeleton_conv_backward_weight", gy, segs) == topo->cout(),
           "[skeleton_conv_backward_weight] expected {} input and {} output channels, got {} and {}", topo->cin(),
           topo->cout(), x.describe(), gy.describe());
  Tensor xc = x.detach().contiguous(), gc = gy.detach().contiguous();
  Tensor out = empty({topo->cout(), topo->cin(), topo->ksize}, x.dtype(), x.device());
  const kern::SkelConvGeom geom = topo->geom(out.device());
  dispatch_float("skeleton_conv_backward_weight", x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(out.device(), skeleton_conv_backward_weight<T>)
    (geom, segs->view(out.device()), xc.data<T>(), gc.data<T>(), out.data<T>(), nullptr);
  });
  return record("skeleton_conv_backward_weight", out, {x, gy},
                [x, gy, topo, segs](const Tensor& V) -> std::vector<Tensor> {
                  Tensor gx = x.requires_grad() ? skeleton_conv_backward_data(gy, V, topo, segs, x.shape()) : Tensor();
                  Tensor ggy = gy.requires_grad() ? skeleton_conv(x, V, Tensor(), topo, segs) : Tensor();
                  return {gx, ggy};
                });
}

Tensor skeleton_conv_composite(const Tensor& x, const Tensor& w, const Tensor& b, const Topology& topo,
                               const Segs& segs, std::optional<double> leaky_slope) {
  check_conv("skeleton_conv_composite", x, w, b, topo, segs, topo ? topo->cin() : 0);
  const int64_t cin = topo->cin(), cout = topo->cout(), K = topo->ksize, pad = topo->pad();
  Tensor wm = mul(w, topo->mask(w.dtype()).to(w.device()));
  Tensor xp = reshape(pad > 0 ? reflect_pad(x, pad, segs) : x, {-1});
  std::vector<Tensor> taps;
  for (int64_t k = 0; k < K; ++k) taps.push_back(squeeze(slice(wm, 2, k, k + 1), 2));  // (cout, cin)
  std::vector<Tensor> ys;
  int64_t pstart = 0;
  for (int64_t s = 0; s < segs->count(); ++s) {
    const int64_t L = segs->len[s], Lp = L + 2 * pad;
    Tensor seg = reshape(slice(xp, 0, cin * pstart, cin * (pstart + Lp)), {cin, Lp});
    Tensor y;
    for (int64_t k = 0; k < K; ++k) {
      Tensor term = matmul(taps[k], slice(seg, 1, k, k + L));
      y = y.defined() ? add(y, term) : term;
    }
    if (b.defined()) y = add(y, reshape(b, {cout, 1}));
    if (leaky_slope) y = leaky_relu(y, *leaky_slope);
    ys.push_back(reshape(y, {-1}));
    pstart += Lp;
  }
  Tensor flat = ys.size() == 1 ? ys[0] : concat(ys, 0);
  return reshape(flat, ragged_shape(x, segs, cout));
}

}  // namespace sb::ops
