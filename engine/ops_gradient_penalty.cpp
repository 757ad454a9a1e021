// The critic's gradient penalty (SPEC §7) as one fused op, and its composite oracle (autograd of
// autograd). Forward: the critic's forward with saved activations, the backward for g = dD/dx with saved
// deltas, and the per-frame norm penalty with its seed. Backward (w.r.t. the weights): SPEC §7 step 3,
// one skeleton_conv_double_backward pass per layer, which overwrites the layer's weight gradient already
// scaled by the upstream gradient (engine/fusion.h; SKELBLEND_FUSED=0: a zero fill, accumulate and mul
// per layer, the same bits). If that backward is itself being recorded, the op differentiates the
// composite instead, so the gradient of the penalty can be differentiated again.
#include "engine/fusion.h"
#include "engine/op_support.h"
#include "kernels/gradient_penalty.h"
#include "kernels/skeleton_conv.h"

namespace sb::ops {

using detail::dispatch_float;

Tensor critic_forward(const Tensor& x, const std::vector<CriticLayer>& layers, double slope, const Segs& segs,
                      bool fused) {
  Tensor a = x;
  for (size_t l = 0; l < layers.size(); ++l) {
    const bool last = l + 1 == layers.size();
    std::optional<double> act = last ? std::nullopt : std::optional<double>(slope);
    a = fused ? skeleton_conv(a, layers[l].w, layers[l].b, layers[l].topo, segs, act)
              : skeleton_conv_composite(a, layers[l].w, layers[l].b, layers[l].topo, segs, act);
  }
  return a;
}

namespace {

void check_critic(const Tensor& x, const std::vector<CriticLayer>& layers, const Segs& segs,
                  const std::vector<double>& coef) {
  SB_CHECK(!layers.empty(), "[gradient_penalty] expected at least one critic layer");
  SB_CHECK(static_cast<int64_t>(coef.size()) == segs->count(), "[gradient_penalty] expected {} coefficients, got {}",
           segs->count(), coef.size());
  SB_CHECK(layers.back().topo->cout() == 1, "[gradient_penalty] expected a critic ending in one channel, got {}",
           layers.back().topo->cout());
  for (size_t l = 1; l < layers.size(); ++l)
    SB_CHECK(layers[l].topo->cin() == layers[l - 1].topo->cout(),
             "[gradient_penalty] layer {} reads {} channels but layer {} writes {}", l, layers[l].topo->cin(), l - 1,
             layers[l - 1].topo->cout());
  SB_CHECK(ragged_channels("gradient_penalty", x, segs) == layers[0].topo->cin(),
           "[gradient_penalty] expected {} input channels, got {}", layers[0].topo->cin(), x.describe());
}

Tensor coef_tensor(const std::vector<double>& coef, DType dtype) {
  return from_vector(coef, {static_cast<int64_t>(coef.size())}, dtype);
}

// The coefficients on `dev`. A training step passes the same few vectors every time: their device copies
// are kept, so a step uploads nothing after its first run (a captured step must not copy from the host).
Tensor coef_tensor_on(const std::vector<double>& coef, DType dtype, Device dev) {
  if (dev == Device::CPU) return coef_tensor(coef, dtype);
  thread_local std::vector<std::pair<std::pair<std::vector<double>, DType>, Tensor>> cache;
  for (auto& [key, t] : cache)
    if (key.second == dtype && key.first == coef) return t;
  if (cache.size() >= 64) cache.erase(cache.begin());
  cache.push_back({{coef, dtype}, coef_tensor(coef, dtype).to(dev)});
  return cache.back().second;
}

// The critic head's seed delta_n = 1 on `dev`, kept per shape on the GPU when the fused paths run: a training
// step asks for the same few shapes every time, so the fill runs once, not once per stage and critic step.
// The tensor is only ever read (the kernels take it as a const input).
Tensor head_ones_on(const Shape& shape, DType dtype, Device dev) {
  if (dev == Device::CPU || !fused_paths()) return ones(shape, dtype, dev);
  thread_local std::vector<std::pair<std::pair<Shape, DType>, Tensor>> cache;
  for (auto& [key, t] : cache)
    if (key.second == dtype && key.first == shape) return t;
  if (cache.size() >= 64) cache.erase(cache.begin());
  cache.push_back({{shape, dtype}, ones(shape, dtype, dev)});
  return cache.back().second;
}

}  // namespace

Tensor critic_gradient_penalty_composite(const Tensor& x, const std::vector<CriticLayer>& layers, double slope,
                                         const Segs& segs, const std::vector<double>& coef) {
  check_critic(x, layers, segs, coef);
  GradModeGuard on(true);
  Tensor xt = x.detach();
  xt.set_requires_grad(true);
  Tensor d = critic_forward(xt, layers, slope, segs, true);
  Tensor g = grad({sum(d)}, {xt}, {}, /*create_graph=*/true)[0];
  const int64_t C = layers[0].topo->cin();
  Tensor flat = reshape(g, {-1});
  Tensor total;
  for (int64_t k = 0; k < segs->count(); ++k) {
    const int64_t L = segs->len[k], s0 = segs->start[k];
    Tensor gk = reshape(slice(flat, 0, C * s0, C * (s0 + L)), {C, L});
    Tensor pk = mul(mean(square(add(norm_over(gk, 0), -1.0))), coef[k]);
    total = total.defined() ? add(total, pk) : pk;
  }
  return total;
}

Tensor critic_gradient_penalty(const Tensor& x, const std::vector<CriticLayer>& layers, double slope, const Segs& segs,
                               const std::vector<double>& coef) {
  check_critic(x, layers, segs, coef);
  const Device dev = x.device();
  const size_t n = layers.size();
  const DType dt = x.dtype();
  // Forward with saved activations a_l (post-activation, whose sign is phi' for slope > 0).
  std::vector<Tensor> acts(n + 1);
  {
    NoGradGuard ng;
    acts[0] = x.detach().contiguous();
    for (size_t l = 0; l < n; ++l) {
      const bool last = l + 1 == n;
      acts[l + 1] =
          skeleton_conv(acts[l], layers[l].w.detach(), layers[l].b.defined() ? layers[l].b.detach() : Tensor(),
                        layers[l].topo, segs, last ? std::nullopt : std::optional<double>(slope));
    }
  }
  // Backward for g: delta_n = 1; eps_{l-1} = P^T(W_l^T * delta_l); delta_{l-1} = phi'(u_{l-1}) eps_{l-1}.
  // delta[l] holds eps_l (delta_n: ones) and the kernels read it through phi'(acts[l]) (l < n), so no
  // product is formed: eps_{l-1} = backward_data(eps_l through phi'(acts[l])), and the double backward
  // reads delta_{l+1} through the same acts[l+1] it takes as u.
  std::vector<Tensor> delta(n + 1);
  Tensor eps0;
  {
    NoGradGuard ng;
    delta[n] = head_ones_on(acts[n].shape(), dt, dev);
    for (size_t l = n; l >= 1; --l) {
      const ConvAct act = l == n ? ConvAct{} : ConvAct{acts[l], slope};
      Tensor eps = skeleton_conv_backward_data(delta[l], layers[l - 1].w.detach(), layers[l - 1].topo, segs,
                                               acts[l - 1].shape(), act);
      if (l == 1)
        eps0 = eps;
      else
        delta[l - 1] = eps;
    }
  }
  // Penalty per segment and the seed eps_bar_0 (coefficients folded in).
  const int64_t C0 = layers[0].topo->cin();
  Tensor coefs = coef_tensor_on(coef, dt, dev);
  Tensor pen = empty({segs->count()}, dt, dev), seed = empty(eps0.shape(), dt, dev);
  // Fused: the kernel writes the weighted penalties coef[k] * pen[k] (the bits of the composite's mul).
  const bool fused = fused_paths();
  dispatch_float("gradient_penalty", dt, [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(dev, gradient_penalty_seed<T>)
    (C0, segs->view(dev), eps0.data<T>(), coefs.data<T>(), fused, pen.data<T>(), seed.data<T>());
  });
  Tensor out;
  {
    NoGradGuard ng;
    out = fused ? sum(pen) : sum(mul(pen, coefs));
  }
  std::vector<Tensor> inputs;
  for (auto& L : layers) {
    inputs.push_back(L.w);
    inputs.push_back(L.b);
  }
  return record(
      "gradient_penalty", out, inputs,
      [x, layers, slope, segs, coef, acts, delta, seed, dt, dev](const Tensor& gout) -> std::vector<Tensor> {
        const size_t nl = layers.size();
        std::vector<Tensor> res(2 * nl);
        if (GradMode::enabled()) {
          // Higher order requested: differentiate the composite (exact, slower).
          Tensor p = critic_gradient_penalty_composite(x, layers, slope, segs, coef);
          std::vector<Tensor> ws;
          for (auto& L : layers) ws.push_back(L.w);
          auto gs = grad({p}, ws, {gout}, true, true);
          for (size_t l = 0; l < nl; ++l) res[2 * l] = gs[l];
          return res;
        }
        // SPEC §7 step 3: W_bar_l += weight-grad(P(eps_bar_{l-1}), delta_l);
        // eps_bar_l = phi'(u_l) (W_l * P(eps_bar_{l-1})).
        // Fused: each layer's kernel overwrites gw and scales it by the upstream gradient (a scalar
        // tensor, read on the device), the bits of the composite's zeros + accumulate + mul
        // (kernels/skeleton_conv.h) without its fill and product launches.
        const bool fused = fused_paths();
        Tensor scale = fused ? gout.detach().contiguous() : Tensor();
        SB_CHECK(!fused || (scale.numel() == 1 && scale.dtype() == dt && scale.device() == dev),
                 "[gradient_penalty] expected a scalar upstream gradient like the penalty, got {}", scale.describe());
        Tensor eps_bar = seed;
        for (size_t l = 0; l < nl; ++l) {
          const auto& L = layers[l];
          const bool last = l + 1 == nl;
          Tensor gw = fused ? empty(L.w.shape(), dt, dev) : zeros(L.w.shape(), dt, dev);
          Tensor next = last ? Tensor() : empty(acts[l + 1].shape(), dt, dev);
          Tensor wc = L.w.detach().contiguous();
          const kern::SkelConvGeom geom = L.topo->geom(dev);
          dispatch_float("gradient_penalty", dt, [&](auto t) {
            using T = decltype(t);
            SB_KERNEL(dev, skeleton_conv_double_backward<T>)
            (geom, segs->view(dev), eps_bar.data<T>(), delta[l + 1].data<T>(), last ? nullptr : acts[l + 1].data<T>(),
             wc.data<T>(), last ? nullptr : acts[l + 1].data<T>(), static_cast<T>(slope), /*accumulate=*/!fused,
             fused ? scale.data<T>() : nullptr, gw.data<T>(), last ? nullptr : next.data<T>());
          });
          // Composite: the upstream gradient is a scalar tensor, scaled without a host read.
          res[2 * l] = !L.w.requires_grad() ? Tensor() : fused ? gw : mul(gw, gout);
          eps_bar = next;
        }
        return res;
      });
}

}  // namespace sb::ops
