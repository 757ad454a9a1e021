// The fused skeleton convolution op and its adjoint ops (engine/ops.h, kernels/skeleton_conv.h). They are
// closed under differentiation — conv' = {backward_data, backward_params}, backward_data' = {conv,
// backward_weight}, backward_weight' and backward_params' = {backward_data, conv} — so gradients of any
// order stay on the block-sparse kernels; the adjoints read the incoming gradient through the forward's
// leaky_relu derivative (ConvAct) and the weight kernel also sums the bias gradient, so a conv's backward
// is three launches. skeleton_conv_composite is the oracle from basic ops.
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
  // it is piecewise constant, so a detached copy is exact for every order. The adjoints read the incoming
  // gradient through it (ConvAct), and the weight and bias gradients come from one kernel.
  const ConvAct act = leaky_slope ? ConvAct{out.detach(), *leaky_slope} : ConvAct{};
  return record("skeleton_conv", out, {x, w, b}, [x, w, b, topo, segs, act](const Tensor& g) -> std::vector<Tensor> {
    Tensor gx = x.requires_grad() ? skeleton_conv_backward_data(g, w, topo, segs, x.shape(), act) : Tensor();
    const bool want_w = w.requires_grad(), want_b = b.defined() && b.requires_grad();
    Tensor gw, gb;
    if (want_w && want_b) {
      Tensor both = skeleton_conv_backward_params(x, g, topo, segs, act);
      const int64_t nw = w.numel();
      gw = reshape(slice(both, 0, 0, nw), w.shape());
      gb = reshape(slice(both, 0, nw, nw + topo->cout()), b.shape());
    } else if (want_w) {
      gw = skeleton_conv_backward_weight(x, g, topo, segs, act);
    } else if (want_b) {
      gb = reshape(segment_channel_sum(act.through(g), segs, false), b.shape());
    }
    return {gx, gw, gb};
  });
}

Tensor ConvAct::through(const Tensor& g) const { return y.defined() ? mul(g, leaky_mask(y, slope)) : g; }

Tensor skeleton_conv_backward_data(const Tensor& gy, const Tensor& w, const Topology& topo, const Segs& segs,
                                   const Shape& x_shape, const ConvAct& act) {
  check_conv("skeleton_conv_backward_data", gy, w, Tensor(), topo, segs, topo ? topo->cout() : 0);
  SB_CHECK(shape_numel(x_shape) == topo->cin() * segs->total,
           "[skeleton_conv_backward_data] expected {} input elements, got {}", topo->cin() * segs->total,
           shape_str(x_shape));
  if (act.y.defined())
    SB_CHECK(act.y.numel() == gy.numel() && act.y.device() == gy.device() && act.y.dtype() == gy.dtype(),
             "[skeleton_conv_backward_data] expected the activation like the gradient {}, got {}", gy.describe(),
             act.y.describe());
  Tensor gc = gy.detach().contiguous(), wc = w.detach().contiguous();
  Tensor ac = act.y.defined() ? act.y.detach().contiguous() : Tensor();
  Tensor out = empty(x_shape, gy.dtype(), gy.device());
  const kern::SkelConvGeom geom = topo->geom(out.device());
  dispatch_float("skeleton_conv_backward_data", gy.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(out.device(), skeleton_conv_backward_data<T>)
    (geom, segs->view(out.device()), gc.data<T>(), ac.defined() ? ac.data<T>() : nullptr, static_cast<T>(act.slope),
     wc.data<T>(), out.data<T>());
  });
  return record("skeleton_conv_backward_data", out, {gy, w},
                [gy, w, topo, segs, act](const Tensor& v) -> std::vector<Tensor> {
                  Tensor ggy = gy.requires_grad() ? act.through(skeleton_conv(v, w, Tensor(), topo, segs)) : Tensor();
                  Tensor gw = w.requires_grad() ? skeleton_conv_backward_weight(v, gy, topo, segs, act) : Tensor();
                  return {ggy, gw};
                });
}

namespace {

// The weight gradient, and with with_bias the bias gradient after it in one flat tensor (one kernel).
Tensor conv_param_grads(const char* op, const Tensor& x, const Tensor& gy, const Topology& topo, const Segs& segs,
                        const ConvAct& act, bool with_bias) {
  SB_CHECK(topo != nullptr, "[{}] expected a topology", op);
  detail::check_same(op, x, gy);
  SB_CHECK(ragged_channels(op, x, segs) == topo->cin() && ragged_channels(op, gy, segs) == topo->cout(),
           "[{}] expected {} input and {} output channels, got {} and {}", op, topo->cin(), topo->cout(), x.describe(),
           gy.describe());
  if (act.y.defined())
    SB_CHECK(act.y.numel() == gy.numel() && act.y.device() == gy.device() && act.y.dtype() == gy.dtype(),
             "[{}] expected the activation like the gradient {}, got {}", op, gy.describe(), act.y.describe());
  Tensor xc = x.detach().contiguous(), gc = gy.detach().contiguous();
  Tensor ac = act.y.defined() ? act.y.detach().contiguous() : Tensor();
  const int64_t nw = topo->cout() * topo->cin() * topo->ksize;
  Tensor out = with_bias ? empty({nw + topo->cout()}, x.dtype(), x.device())
                         : empty({topo->cout(), topo->cin(), topo->ksize}, x.dtype(), x.device());
  const kern::SkelConvGeom geom = topo->geom(out.device());
  dispatch_float(op, x.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(out.device(), skeleton_conv_backward_weight<T>)
    (geom, segs->view(out.device()), xc.data<T>(), gc.data<T>(), ac.defined() ? ac.data<T>() : nullptr,
     static_cast<T>(act.slope), out.data<T>(), with_bias ? out.data<T>() + nw : nullptr);
  });
  const Shape wshape{topo->cout(), topo->cin(), topo->ksize};
  return record(
      op, out, {x, gy}, [x, gy, topo, segs, act, with_bias, nw, wshape](const Tensor& V) -> std::vector<Tensor> {
        Tensor Vw = with_bias ? reshape(slice(V, 0, 0, nw), wshape) : V;
        Tensor Vb = with_bias ? slice(V, 0, nw, nw + topo->cout()) : Tensor();
        Tensor gx = x.requires_grad() ? skeleton_conv_backward_data(gy, Vw, topo, segs, x.shape(), act) : Tensor();
        Tensor ggy = gy.requires_grad() ? act.through(skeleton_conv(x, Vw, Vb, topo, segs)) : Tensor();
        return {gx, ggy};
      });
}

}  // namespace

Tensor skeleton_conv_backward_weight(const Tensor& x, const Tensor& gy, const Topology& topo, const Segs& segs,
                                     const ConvAct& act) {
  return conv_param_grads("skeleton_conv_backward_weight", x, gy, topo, segs, act, false);
}

Tensor skeleton_conv_backward_params(const Tensor& x, const Tensor& gy, const Topology& topo, const Segs& segs,
                                     const ConvAct& act) {
  return conv_param_grads("skeleton_conv_backward_params", x, gy, topo, segs, act, true);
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
