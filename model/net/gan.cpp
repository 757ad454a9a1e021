// The GAN pyramid's networks and one recursion step (model/net/gan.h).
#include "model/net/gan.h"

#include "model/net/topology.h"

namespace sb::model {

std::vector<Tensor> Stage::generator_parameters() const {
  std::vector<Tensor> p = G.parameters();
  if (conditioned) {
    for (auto& t : gamma.parameters()) p.push_back(t);
    for (auto& t : beta.parameters()) p.push_back(t);
  }
  return p;
}

namespace {

// A stack over `topologies` with no storage yet (an inference build: the loader fills w and b).
ConvStack unallocated(const std::vector<Topology>& topologies) {
  ConvStack cs;
  for (const auto& t : topologies) {
    ConvLayer l;
    l.topo = t;
    cs.layers.push_back(std::move(l));
  }
  return cs;
}

}  // namespace

Gan::Gan(GanConfig cfg, uint64_t seed) : cfg_(std::move(cfg)) {
  InitStreams init;
  init.seed = seed;
  build(&init);
}

Gan Gan::for_inference(GanConfig cfg) {
  Gan g;
  g.cfg_ = std::move(cfg);
  g.critics_ = false;
  g.build(nullptr);
  return g;
}

void Gan::build(InitStreams* init) {
  SB_CHECK(static_cast<int>(cfg_.conditioned.size()) == cfg_.stages, "[model] expected {} conditioning flags, got {}",
           cfg_.stages, cfg_.conditioned.size());
  const auto& nb = cfg_.neighbours;
  const int64_t E = cfg_.entities, C = cfg_.channels;
  const auto gt = stack_topologies(nb, generator_widths(E, C));
  const auto dt = stack_topologies(nb, critic_widths(E, C));
  const int64_t mod_k = cfg_.settings.cond_type == Modulation::film ? 1 : 5;
  const auto mt = stack_topologies(nb, modulation_widths(E, cfg_.map_channels, C), mod_k);
  // Construction order is the Philox stream order (InitStreams): G, D, Gamma, B per stage.
  auto stack = [&](const std::vector<Topology>& t) { return init ? ConvStack(t, *init, cfg_.dtype) : unallocated(t); };
  for (int s = 0; s < cfg_.stages; ++s) {
    Stage st;
    st.G = stack(gt);
    st.D = stack(dt);
    st.conditioned = cfg_.conditioned[s];
    if (st.conditioned) {
      st.gamma = stack(mt);
      st.beta = stack(mt);
      if (cfg_.settings.cond_norm == kern::NormKind::Batch && init) {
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
  o.one_plus = cfg_.settings.cond_type == Modulation::spade;
  o.norm = cfg_.settings.cond_norm;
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

Tensor Gan::stage_forward(int s, const Tensor& x, const Tensor& z, const Tensor& map, const Segs& segs, bool training) {
  Stage& st = stage(s);
  Tensor in = z.defined() ? ops::add(x, z) : x;
  const bool before = st.conditioned && cfg_.settings.cond_position == ModulationPosition::before_block;
  if (before) in = modulation(s, in, map, segs, training);
  Tensor h = ops::add(st.G.forward(in, segs), x);
  if (st.conditioned && !before) h = modulation(s, h, map, segs, training);
  return h;
}

Tensor Gan::critic(int s, const Tensor& x, const Segs& segs) const {
  SB_CHECK(critics_, "[model] stage {}: this network was built for inference and has no critic", s + 1);
  return stage(s).D.forward(x, segs);
}

std::vector<Gan::Slot> Gan::slots() {
  std::vector<Slot> out;
  auto add_stack = [&](const std::string& prefix, ConvStack& st, bool critic) {
    for (size_t l = 0; l < st.layers.size(); ++l) {
      ConvLayer& L = st.layers[l];
      const ConvTopology& t = *L.topo;
      out.push_back({fmt::format("{}.l{}.w", prefix, l), {t.cout(), t.cin(), t.ksize}, L.topo, &L.w, critic});
      out.push_back({fmt::format("{}.l{}.b", prefix, l), {t.cout()}, nullptr, &L.b, critic});
    }
  };
  for (int s = 0; s < stages(); ++s) {
    Stage& st = stage(s);
    const std::string p = fmt::format("s{}", s + 1);
    add_stack(p + ".G", st.G, false);
    add_stack(p + ".D", st.D, true);
    if (st.conditioned) {
      add_stack(p + ".gamma", st.gamma, false);
      add_stack(p + ".beta", st.beta, false);
      if (cfg_.settings.cond_norm == kern::NormKind::Batch) {
        out.push_back({p + ".running_mean", {cfg_.channels}, nullptr, &st.running_mean, false});
        out.push_back({p + ".running_var", {cfg_.channels}, nullptr, &st.running_var, false});
      }
    }
  }
  return out;
}

std::vector<Gan::Named> Gan::named_tensors() const {
  std::vector<Named> out;
  // slots() only hands out pointers; nothing is written through them here.
  for (const Slot& sl : const_cast<Gan*>(this)->slots())
    if (sl.tensor->defined()) out.push_back({sl.name, *sl.tensor, sl.topo});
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
  device_ = device;
}

}  // namespace sb::model
