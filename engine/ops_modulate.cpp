// The fused id-map modulation op (engine/ops.h, kernels/modulate.h) and its composite oracle.
// First-order backward runs the fused kernel; when the backward itself is being recorded (create_graph)
// the op falls back to differentiating the composite, so higher orders stay exact.
#include "engine/op_support.h"

namespace sb::ops {

using detail::dispatch_float;
using kern::NormKind;

namespace {

kern::ModulateDesc desc_of(const ModulateOptions& o, int64_t C) {
  kern::ModulateDesc d;
  d.channels = C;
  d.norm = o.norm;
  d.one_plus = o.one_plus;
  d.use_given_stats = o.given_mean.defined();
  d.eps = o.eps;
  return d;
}

// (count, 1) tensor of 1/L_k, for per-segment means in the composite.
Tensor inverse_lengths(const Segs& s, DType dtype) {
  std::vector<double> v;
  for (auto l : s->len) v.push_back(1.0 / static_cast<double>(l));
  return from_vector(v, {s->count(), 1}, dtype);
}

}  // namespace

Tensor modulate(const Tensor& h, const Tensor& gamma, const Tensor& beta, const Segs& segs,
                const ModulateOptions& opt) {
  detail::check_same("modulate", h, gamma);
  detail::check_same("modulate", h, beta);
  SB_CHECK(gamma.shape() == h.shape() && beta.shape() == h.shape(),
           "[modulate] expected gamma and beta like {}, got {} and {}", h.describe(), gamma.describe(),
           beta.describe());
  const int64_t C = ragged_channels("modulate", h, segs);
  kern::ModulateDesc d = desc_of(opt, C);
  if (d.use_given_stats)
    SB_CHECK(opt.given_mean.numel() == (opt.norm == NormKind::Instance ? segs->count() * C : C) &&
                 opt.given_rstd.numel() == opt.given_mean.numel(),
             "[modulate] expected given statistics of {} values, got {} and {}", C, opt.given_mean.describe(),
             opt.given_rstd.describe());
  Tensor hc = h.detach().contiguous(), gc = gamma.detach().contiguous(), bc = beta.detach().contiguous();
  Tensor out = empty(h.shape(), h.dtype(), h.device());
  const int64_t nstats = opt.norm == NormKind::Instance ? segs->count() * C : (opt.norm == NormKind::Batch ? C : 0);
  Tensor mean = d.use_given_stats ? opt.given_mean.detach().contiguous()
                                  : (nstats ? empty({nstats}, h.dtype(), h.device()) : Tensor());
  Tensor rstd = d.use_given_stats ? opt.given_rstd.detach().contiguous()
                                  : (nstats ? empty({nstats}, h.dtype(), h.device()) : Tensor());
  dispatch_float("modulate", h.dtype(), [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(h.device(), modulate_forward<T>)
    (d, segs->view(h.device()), hc.data<T>(), gc.data<T>(), bc.data<T>(), out.data<T>(),
     mean.defined() ? mean.data<T>() : nullptr, rstd.defined() ? rstd.data<T>() : nullptr);
  });
  return record("modulate", out, {h, gamma, beta},
                [h, gamma, beta, segs, opt, d, mean, rstd](const Tensor& g) -> std::vector<Tensor> {
                  if (opt.norm == NormKind::None) {
                    // Exact and cheap in ops: dh = g (1 + gamma) (or g gamma), dgamma = g h, dbeta = g.
                    Tensor scale = opt.one_plus ? add(gamma, 1.0) : gamma;
                    return {mul(g, scale), mul(g, h), g};
                  }
                  if (GradMode::enabled()) {
                    // Recording a backward: differentiate the composite so higher orders are exact.
                    Tensor y = modulate_composite(h, gamma, beta, segs, opt);
                    std::vector<Tensor> ins, res(3);
                    std::vector<int> which;
                    const Tensor* all[3] = {&h, &gamma, &beta};
                    for (int i = 0; i < 3; ++i)
                      if (all[i]->requires_grad()) {
                        ins.push_back(*all[i]);
                        which.push_back(i);
                      }
                    auto gs = grad({y}, ins, {g}, true);
                    for (size_t i = 0; i < which.size(); ++i) res[which[i]] = gs[i];
                    return res;
                  }
                  Tensor gh = empty(h.shape(), h.dtype(), h.device()), gg = empty(h.shape(), h.dtype(), h.device()),
                         gb = empty(h.shape(), h.dtype(), h.device());
                  Tensor hc2 = h.detach().contiguous(), gam = gamma.detach().contiguous(), gcont = g.contiguous();
                  dispatch_float("modulate", h.dtype(), [&](auto t) {
                    using T = decltype(t);
                    SB_KERNEL(h.device(), modulate_backward<T>)
                    (d, segs->view(h.device()), hc2.data<T>(), gam.data<T>(), gcont.data<T>(), mean.data<T>(),
                     rstd.data<T>(), gh.data<T>(), gg.data<T>(), gb.data<T>());
                  });
                  return {gh, gg, gb};
                });
}

Tensor modulate_composite(const Tensor& h, const Tensor& gamma, const Tensor& beta, const Segs& segs,
                          const ModulateOptions& opt) {
  Tensor n = h;
  if (opt.norm != NormKind::None) {
    Tensor m, r;
    if (opt.given_mean.defined()) {
      const bool per = opt.norm == NormKind::Instance;
      const int64_t C = ragged_channels("modulate_composite", h, segs);
      Shape st = per ? Shape{segs->count(), C} : Shape{C};
      m = segment_channel_broadcast(reshape(opt.given_mean.detach(), st), segs, per, h.shape());
      r = segment_channel_broadcast(reshape(opt.given_rstd.detach(), st), segs, per, h.shape());
    } else if (opt.norm == NormKind::Instance) {
      Tensor invL = inverse_lengths(segs, h.dtype()).to(h.device());
      m = segment_channel_broadcast(mul(segment_channel_sum(h, segs, true), invL), segs, true, h.shape());
      Tensor dev = sub(h, m);
      Tensor var = mul(segment_channel_sum(square(dev), segs, true), invL);
      r = segment_channel_broadcast(reciprocal_or_zero(sqrt(add(var, opt.eps))), segs, true, h.shape());
    } else {
      const double inv = 1.0 / static_cast<double>(segs->total);
      m = segment_channel_broadcast(mul(segment_channel_sum(h, segs, false), inv), segs, false, h.shape());
      Tensor dev = sub(h, m);
      Tensor var = mul(segment_channel_sum(square(dev), segs, false), inv);
      r = segment_channel_broadcast(reciprocal_or_zero(sqrt(add(var, opt.eps))), segs, false, h.shape());
    }
    n = mul(sub(h, m), r);
  }
  Tensor scale = opt.one_plus ? add(gamma, 1.0) : gamma;
  return add(mul(n, scale), beta);
}

std::pair<Tensor, Tensor> batch_statistics(const Tensor& h, const Segs& segs, double eps) {
  NoGradGuard ng;
  const double inv = 1.0 / static_cast<double>(segs->total);
  Tensor m = mul(segment_channel_sum(h, segs, false), inv);
  Tensor dev = sub(h, segment_channel_broadcast(m, segs, false, h.shape()));
  Tensor var = mul(segment_channel_sum(square(dev), segs, false), inv);
  return {m, reciprocal_or_zero(sqrt(add(var, eps)))};
}

}  // namespace sb::ops
