// The GAN pyramid's networks and one recursion step (model/gan.h).
#include "model/gan.h"

#include "model/topology.h"

namespace sb::model {

std::vector<Tensor> Stage::generator_parameters() const {
  std::vector<Tensor> p = G.parameters();
  if (conditioned) {
    for (auto& t : gamma.parameters()) p.push_back(t);
    for (auto& t : beta.parameters()) p.push_back(t);
  }
  return p;
}

Gan::Gan(GanConfig cfg, uint64_t seed) : cfg_(std::move(cfg)) {
  SB_CHECK(static_cast<int>(cfg_.conditioned.size()) == cfg_.stages, "[model] expected {} conditioning flags, got {}",
           cfg_.stages, cfg_.conditioned.size());
  InitStreams init;
  init.seed = seed;
  const auto& nb = cfg_.neighbours;
  const int64_t E = cfg_.entities, C = cfg_.channels;
  const auto gt = stack_topologies(nb, generator_widths(E, C));
  const auto dt = stack_topologies(nb, critic_widths(E, C));
  const int64_t mod_k = cfg_.cond_type == Modulation::film ? 1 : 5;
  const auto mt = stack_topologies(nb, modulation_widths(E, cfg_.map_channels, C), mod_k);
  for (int s = 0; s < cfg_.stages; ++s) {
    Stage st;
    st.G = ConvStack(gt, init, cfg_.dtype);
    st.D = ConvStack(dt, init, cfg_.dtype);
    st.conditioned = cfg_.conditioned[s];
    if (st.conditioned) {
      st.gamma = ConvStack(mt, init, cfg_.dtype);
      st.beta = ConvStack(mt, init, cfg_.dtype);
      if (cfg_.cond_norm == kern::NormKind::Batch) {
        st.running_mean = zeros({C}, cfg_.dtype);
        st.running_var = ones({C}, cfg_.dtype);
      }
    }
    stages_.push_back(std::move(st));
  }
}

Tensor Gan::modulation(int s, const Tensor& h, const Tensor& map, const Segs& segs, bool training) {
  Stage& st = stage(s);
  SB_CHECK(map.defined(), "[model] stage {} is conditioned but no id map was given", s + 1);
  Tensor gamma = st.gamma.forward(map, segs), beta = st.beta.forward(map, segs);
  ops::ModulateOptions o;
  o.one_plus = cfg_.cond_type == Modulation::spade;
  o.norm = cfg_.cond_norm;
  if (o.norm == kern::NormKind::Batch) {
    if (training) {
      // Running statistics as PyTorch keeps them: momentum 0.1, unbiased variance.
      NoGradGuard ng;
      auto [mean, rstd] = ops::batch_statistics(h, segs, o.eps);
      const double n = static_cast<double>(segs->total);
      Tensor var = ops::add(ops::reciprocal_or_zero(ops::square(rstd)), -o.eps);
      Tensor unbiased = ops::mul(var, n > 1 ? n / (n - 1) : 1.0);
      st.running_mean.copy_(ops::add(ops::mul(st.running_mean, 0.9), ops::mul(mean, 0.1)));
      st.running_var.copy_(ops::add(ops::mul(st.running_var, 0.9), ops::mul(unbiased, 0.1)));
    } else {
      o.given_mean = st.running_mean;
      o.given_rstd = ops::reciprocal_or_zero(ops::sqrt(ops::add(st.running_var, o.eps)));
    }
  }
  return ops::modulate(h, gamma, beta, segs, o);
}

Tensor Gan::stage_forward(int s, const Tensor& x, const Tensor& z, const Tensor& map, const Segs& segs,
                          bool training) {
  Stage& st = stage(s);
  Tensor in = z.defined() ? ops::add(x, z) : x;
  const bool before = st.conditioned && cfg_.cond_position == ModulationPosition::before_block;
  if (before) in = modulation(s, in, map, segs, training);
  Tensor h = ops::add(st.G.forward(in, segs), x);
  if (st.conditioned && !before) h = modulation(s, h, map, segs, training);
  return h;
}

Tensor Gan::critic(int s, const Tensor& x, const Segs& segs) const { return stage(s).D.forward(x, segs); }

std::vector<Gan::Named> Gan::named_tensors() const {
  std::vector<Named> out;
  auto add_stack = [&](const std::string& prefix, const ConvStack& st) {
    for (size_t l = 0; l < st.layers.size(); ++l) {
      out.push_back({fmt::format("{}.l{}.w", prefix, l), st.layers[l].w, st.layers[l].topo});
      out.push_back({fmt::format("{}.l{}.b", prefix, l), st.layers[l].b, nullptr});
    }
  };
  for (int s = 0; s < stages(); ++s) {
    const Stage& st = stage(s);
    const std::string p = fmt::format("s{}", s + 1);
    add_stack(p + ".G", st.G);
    add_stack(p + ".D", st.D);
    if (st.conditioned) {
      add_stack(p + ".gamma", st.gamma);
      add_stack(p + ".beta", st.beta);
      if (st.running_mean.defined()) {
        out.push_back({p + ".running_mean", st.running_mean, nullptr});
        out.push_back({p + ".running_var", st.running_var, nullptr});
      }
    }
  }
  return out;
}

void Gan::to(Device device) {
  auto move_param = [device](Tensor& t) {
    if (!t.defined() || t.device() == device) return;
    const bool rg = t.requires_grad();
    t = t.detach().to(device);
    if (rg) t.set_requires_grad(true);
  };
  for (auto& st : stages_) {
    for (ConvStack* cs : {&st.G, &st.D, &st.gamma, &st.beta})
      for (auto& l : cs->layers) {
        move_param(l.w);
        move_param(l.b);
      }
    move_param(st.running_mean);
    move_param(st.running_var);
  }
}

}  // namespace sb::model
