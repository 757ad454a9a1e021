// The SPEC §8 training loop (model/train/trainer.h).
#include "model/train/trainer.h"

#include <chrono>
#include <cmath>
#include <optional>

#include "engine/fusion.h"
#include "engine/stream_fork.h"
#include "kernels/cuda/profile.h"
#include "model/infer/idmap.h"
#include "model/net/network_config.h"

namespace sb::model {

using namespace sb::ops;

namespace {
constexpr uint64_t kStreamNoise = 1, kStreamAlpha = 2, kStreamZstar = 3, kStreamPool = 4;

// Crops (crop_common) or loops (loop_common) every motion to a common length before the pyramid.
void apply_common_length(std::vector<MotionData>& m, Batching mode) {
  if (mode != Batching::crop_common && mode != Batching::loop_common) return;
  int T = m[0].frames();
  for (auto& x : m) T = mode == Batching::crop_common ? std::min(T, x.frames()) : std::max(T, x.frames());
  for (auto& x : m) {
    Eigen::MatrixXd f(x.features.rows(), T);
    for (int t = 0; t < T; ++t) f.col(t) = x.features.col(t % x.frames());
    x.features = f;
  }
}

Tensor flat_concat(const std::vector<Tensor>& parts) {
  std::vector<Tensor> flat;
  for (auto& p : parts) flat.push_back(reshape(p, {-1}));
  return flat.size() == 1 ? flat[0] : concat(flat, 0);
}

}  // namespace

Segs critic_pair_segments(const Segs& segs) {
  std::vector<int64_t> len(segs->len);
  len.insert(len.end(), segs->len.begin(), segs->len.end());
  return make_segments(std::move(len));
}

Tensor critic_pair_weights(const Tensor& frame_w) {
  NoGradGuard ng;
  return concat({neg(frame_w), frame_w}, 0);
}

Tensor critic_pair_zero(const Tensor& pair_w) {
  NoGradGuard ng;
  return sum(sum(reshape(pair_w, {2, pair_w.numel() / 2}), {1}));
}

Tensor critic_difference(const ConvStack& D, const Tensor& real, const Tensor& fake, const Segs& segs, const Tensor& w,
                         const Segs& pair_segs, const Tensor& pair_w, const Tensor& pair_zero) {
  if (!pair_segs) return sub(sum(mul(D.forward(fake, segs), w)), sum(mul(D.forward(real, segs), w)));
  const int64_t F = segs->total;
  SB_CHECK(pair_segs->total == 2 * F && pair_w.numel() == 2 * F,
           "[train] the critic's pair table has {} frames and {} weights, expected 2 x {}", pair_segs->total,
           pair_w.numel(), F);
  // The head's bias adds b * (sum of the fake weights - sum of the real weights) = 0: kept out of the pass
  // and added as b times the two weight rows' sum, which is exactly 0 (the rows are exact negatives), so
  // its gradient is exactly 0 as with two passes. Inside the pass it would collect the rounding of 2F
  // signed terms, which Adam (dividing by its own running size) turns into a drift of lr per step.
  ConvStack Dn = D;
  Tensor head_b = Dn.layers.back().b;
  Dn.layers.back().b = Tensor();
  Tensor d = Dn.forward(concat({reshape(real, {-1}), reshape(fake, {-1})}, 0), pair_segs);
  // Row 0 is -(sum of the real half's weighted scores), exactly (negation commutes with rounding), row 1
  // the fake half's; the sum of the two is one rounding of their difference, as sub would make it. The
  // weighted row sums are one kernel (SKELBLEND_FUSED=0: the product, then the row sums; the same bits).
  Tensor out = fused_paths() ? sum(weighted_row_sums(d, pair_w, 2)) : sum(sum(reshape(mul(d, pair_w), {2, F}), {1}));
  if (!head_b.defined()) return out;
  const Tensor zero = pair_zero.defined() ? pair_zero : critic_pair_zero(pair_w);  // -S + S
  return add(out, mul(sum(head_b), zero));
}

bool StepLosses::finite() const {
  return std::isfinite(critic) && std::isfinite(gp) && std::isfinite(adversarial) && std::isfinite(contact) &&
         std::isfinite(reconstruction);
}

Trainer::Trainer(std::vector<MotionData> motions, Options options, Device device)
    : opt_(std::move(options)), set_(opt_), device_(device), motions_(std::move(motions)) {
  apply_common_length(motions_, set_.batching);
  pyr_ = build_pyramid(motions_, set_);
  seed_ = set_.seed;
  const int K = pyr_.K, S = pyr_.S;
  const auto& sk = motions_[0].clip.skeleton;
  const int64_t E = sk.num_entities(), C = sk.num_channels();
  const GanConfig cfg = network_config(sk, set_, K, S);
  const IdEncoding enc = set_.id_encoding_for(K);
  gan_ = Gan(cfg, seed_);  // initialised on the CPU (Philox, the same weights on every device), then moved
  gan_.to(device_);
  offset_ = offset_.to(device_);
  // Stage groups.
  const int gs = set_.group_size;
  for (int s = 0; s < S; s += gs) {
    std::vector<int> g;
    for (int t = s; t < std::min(S, s + gs); ++t) g.push_back(t);
    groups_.push_back(g);
  }
  for (auto& m : motions_) {
    kin_.push_back(kinematic_skeleton(m.clip.skeleton));
    kin_.back().offsets = kin_.back().offsets.to(device_);
  }
  // Training maps m_{k,s}: motion k's constant map at the stage's length.
  maps_.assign(S, std::vector<Tensor>(K));
  bool any_cond = false;
  for (bool c : cfg.conditioned) any_cond = any_cond || c;
  if (any_cond)
    for (int s = 0; s < S; ++s)
      for (int k = 0; k < K; ++k) {
        const int64_t L = pyr_.lengths[s][k];
        EncodedMap em = encode_map(constant_map(k, L, K), enc, E, C);
        std::vector<double> v(em.data.begin(), em.data.end());
        maps_[s][k] = from_vector(v, {em.channels, L});
      }
  // z*_k, drawn once (its own counter range, independent of the training draws).
  Tensor zoff = zeros({1}, DType::I64);
  for (int k = 0; k < K; ++k) {
    Shape sh{C, pyr_.lengths[0][k]};
    Tensor z = set_.zstar == ZstarDraw::uniform ? random_uniform(sh, seed_, kStreamZstar, zoff)
                                                : random_normal(sh, seed_, kStreamZstar, zoff);
    advance_offset(zoff, z.numel());
    zstar_.push_back(z.to(device_));
  }
  // Batching: which motions share an optimizer step.
  if (set_.batching == Batching::sequential_steps) {
    for (int k = 0; k < K; ++k) subsets_.push_back({k});
  } else {
    std::vector<int> all;
    for (int k = 0; k < K; ++k) all.push_back(k);
    subsets_.push_back(all);
  }
  for (auto& sub : subsets_) {
    batches_.push_back(make_batch(sub));
    // The critic steps' fakes in one chain: the subset repeated once per step, built once so its segment
    // tables (and their device copies) stay the same for every iteration and a captured graph.
    std::vector<int> rep;
    for (int64_t i = 0; i < set_.critic_steps; ++i) rep.insert(rep.end(), sub.begin(), sub.end());
    steps_batches_.push_back(make_batch(rep));
  }
  pools_.assign(batches_.size() * S, {});
  begin_group();
}

Batch Trainer::make_batch(const std::vector<int>& motions) const {
  NoGradGuard ng;
  Batch b;
  b.motions = motions;
  const int S = pyr_.S;
  const double n = static_cast<double>(motions.size());
  const int64_t C = pyr_.C;
  for (int s = 0; s < S; ++s) {
    std::vector<int64_t> len;
    std::vector<Tensor> real, map, amp, fw, ew;
    for (int k : motions) {
      const int64_t L = pyr_.lengths[s][k];
      len.push_back(L);
      real.push_back(pyr_.real[s][k]);
      if (maps_[s][k].defined()) map.push_back(maps_[s][k]);
      amp.push_back(full({C * L}, pyr_.amplitude[s][k]));
      fw.push_back(full({L}, 1.0 / (n * static_cast<double>(L))));
      ew.push_back(full({C * L}, 1.0 / (n * static_cast<double>(C * L))));
    }
    b.segs.push_back(make_segments(len));
    b.real.push_back(flat_concat(real).to(device_));
    b.map.push_back(map.empty() ? Tensor() : flat_concat(map).to(device_));
    b.amp.push_back(flat_concat(amp).to(device_));
    b.frame_w.push_back(flat_concat(fw).to(device_));
    b.elem_w.push_back(flat_concat(ew).to(device_));
    if (set_.rec_root_weight != 1) {
      // A walk's root step (~0.04 m/frame) beside 6D entries of order 1: an L1 loss that weighs every entry
      // alike leaves the root's speed the least precise row, and a stance foot slides by that error.
      b.elem_w.back() =
          mul(b.elem_w.back(), root_velocity_factors(b.elem_w.back(), b.segs.back(), C, set_.rec_root_weight))
              .contiguous();
    }
    b.root_unscale.push_back(set_.root_velocity_scale == 1 ? Tensor()
                                                           : root_velocity_factors(b.real.back(), b.segs.back(), C,
                                                                                   1.0 / set_.root_velocity_scale));
    if ((set_.lambda_con_rec > 0 || !set_.contact_label_grad) && !kin_[motions[0]].contacts.empty()) {
      const KinematicSkeleton& k0 = kin_[motions[0]];
      Tensor rows =
          contact_label_rows(b.real.back(), b.segs.back(), C, k0.joints(), static_cast<int>(k0.contacts.size()));
      b.label_keep.push_back(rsub(1.0, rows).contiguous());
      if (set_.lambda_con_rec > 0) b.real_labels.push_back(mul(b.real.back(), rows).contiguous());
    }
    // Built once per batch: the table's device copy is cached with it, so a captured step reads the
    // same one on every replay.
    b.pair_segs.push_back(critic_pair_segments(b.segs.back()));
    b.pair_w.push_back(critic_pair_weights(b.frame_w.back()));
    b.pair_zero.push_back(critic_pair_zero(b.pair_w.back()));
  }
  std::vector<Tensor> zs;
  for (int k : motions) zs.push_back(zstar_[k]);  // already on device_
  b.zstar = flat_concat(zs);
  std::vector<KinematicSkeleton> sk;
  std::vector<double> bx, bz;
  for (int k : motions) {
    sk.push_back(kin_[k]);
    bx.push_back(motions_[k].begin.x());
    bz.push_back(motions_[k].begin.y());
  }
  b.contact = contact_batch(std::move(sk), std::move(bx), std::move(bz));
  return b;
}

void Trainer::begin_group() {
  // Fresh optimizer states (and, after a checkpoint, fresh tensors): capture again. The old graph's loss
  // tensors go first, back to its pool, which the graph then gives back whole (outside any capture).
  graph_pending_.clear();
  graph_.reset();
  graph_group_ = -1;
  iterations_in_group_ = 0;
  rec_input_.clear();  // another group freezes other stages (and a checkpoint brings other weights)
  if (state_.group >= static_cast<int>(groups_.size())) {
    gopt_ = Adam();  // finished: no optimizer state is carried (the file stays the same however it ended)
    dopt_ = Adam();
    return;
  }
  AdamOptions h{set_.lr, set_.beta1, set_.beta2, set_.adam_eps};
  std::vector<Tensor> gp, dp;
  for (int s : groups_[state_.group]) {
    for (auto& p : gan_.stage(s).generator_parameters()) gp.push_back(p);
    for (auto& p : gan_.stage(s).critic_parameters()) dp.push_back(p);
  }
  gopt_ = Adam(gp, h);
  dopt_ = Adam(dp, h);
  // Conv weights are stored dense but masked: the CPU update skips the masked entries (same bits).
  for (const auto& n : gan_.named_tensors())
    if (n.topo) {
      gopt_.set_mask(n.tensor, *n.topo);
      dopt_.set_mask(n.tensor, *n.topo);
    }
}

int64_t Trainer::noise_draws(const Batch& b, int end) const {
  int64_t n = 0;
  for (int s = 0; s < end; ++s) n += set_.noise == TrainingNoise::broadcast ? b.frames(s) : pyr_.C * b.frames(s);
  return n;
}

Tensor Trainer::frozen_input(const Batch& b, int first, bool reconstruction, const Tensor* noise_offset) {
  NoGradGuard ng;
  Tensor out = chain(b, first - 1, first, reconstruction, false, nullptr, nullptr, noise_offset);
  return resample_linear(out.detach(), b.segs[first - 1], b.segs[first]);
}

Tensor Trainer::draw_noise(const Batch& b, int s, const Tensor* offset) {
  NoGradGuard ng;
  const Tensor& off = offset ? *offset : offset_;
  const int64_t C = pyr_.C, F = b.frames(s);
  Tensor n;
  if (set_.noise == TrainingNoise::broadcast) {
    // GANimator's single noise row per motion, shared by every channel.
    Tensor row = random_normal({F}, seed_, kStreamNoise, off);
    advance_offset(off, F);
    std::vector<Tensor> parts;
    for (int64_t k = 0; k < b.segs[s]->count(); ++k) {
      const int64_t L = b.segs[s]->len[k], st = b.segs[s]->start[k];
      parts.push_back(expand(reshape(slice(row, 0, st, st + L), {1, L}), {C, L}).contiguous());
    }
    n = flat_concat(parts);
  } else {
    n = random_normal({C * F}, seed_, kStreamNoise, off);
    advance_offset(off, C * F);
  }
  Tensor z = mul(n, b.amp[s]);
  tap("noise", z);
  return z;
}

Tensor Trainer::chain(const Batch& b, int last, int first_trained, bool reconstruction, bool record,
                      std::vector<Tensor>* outs, const Tensor* input, const Tensor* noise_offset) {
  // `input`: stage first_trained's input, computed before (the frozen stages are then skipped).
  const int first = input ? first_trained : 0;
  Tensor x = input ? *input : zeros({pyr_.C * b.frames(0)}, DType::F32, device_);
  Tensor out;
  for (int s = first; s <= last; ++s) {
    const bool frozen = s < first_trained;
    Tensor z = reconstruction ? (s == 0 ? b.zstar : Tensor()) : draw_noise(b, s, noise_offset);
    {
      GradModeGuard g(record && !frozen);
      out = gan_.stage_forward(s, x, z, b.map[s], b.segs[s], /*training=*/!frozen);
    }
    if (!frozen && outs) outs->push_back(out);
    if (s < last) {
      NoGradGuard ng;  // stage inputs are detached (SPEC §4: resampling is never back-propagated)
      x = resample_linear(out.detach(), b.segs[s], b.segs[s + 1]);
    }
  }
  return out;
}

Tensor Trainer::critic_step_loss(size_t batch) {
  SB_CHECK(state_.group < static_cast<int>(groups_.size()), "[train] training is already finished");
  SB_CHECK(batch < batches_.size(), "[train] critic_step_loss: batch {} does not exist ({} batches)", batch,
           batches_.size());
  return critic_loss(batches_[batch], batch, false);
}

bool Trainer::batched_fakes() const {
  return batched_fakes_ && set_.critic_steps > 1 && set_.cond_norm != kern::NormKind::Batch;
}

bool Trainer::early_generator_prefix() const {
  return early_prefix_ && batched_fakes() && set_.critic != CriticLoss::ganimator && !tap_ &&
         groups_[state_.group].front() > 0;
}

std::vector<std::vector<Tensor>> Trainer::critic_fakes(size_t bi) {
  const auto& grp = groups_[state_.group];
  const Batch& sb = steps_batches_[bi];
  const Batch& b = batches_[bi];
  const size_t n = b.motions.size();
  const int64_t C = pyr_.C;
  std::vector<Tensor> outs;
  const bool early = early_generator_prefix();
  Tensor gen_offset;
  if (early) {
    // Where the generator step's first draw will be: after this chain's noise and every critic step's
    // penalty weights (one draw per stage and step, made before the step's fork).
    int64_t ahead = noise_draws(sb, grp.back() + 1);
    const int64_t alpha = set_.gp_alpha == GpAlpha::per_step ? 1 : static_cast<int64_t>(n);
    ahead += set_.critic_steps * static_cast<int64_t>(grp.size()) * alpha;
    NoGradGuard ng;
    gen_offset = offset_.clone();
    advance_offset(gen_offset, ahead);
  }
  {
    // The fakes' chain, and beside it (a branch of its own: the two share no tensor made after the fork) the
    // generator step's frozen stages over the batch.
    std::optional<StreamFork> fork;
    if (early && forked_stages(2)) fork.emplace(device_);
    {
      cuda::profile::ProfilePhase ph("critic.fakes");
      chain(sb, grp.back(), grp.front(), false, false, &outs);
    }
    if (early) {
      if (fork) fork->side(1);
      cuda::profile::ProfilePhase ph("generator.prefix");
      gen_input_ = frozen_input(b, grp.front(), false, &gen_offset);
    }
  }
  // Step i's fakes are segments [i n, (i + 1) n) of each stage: one contiguous range of the flat tensor.
  std::vector<std::vector<Tensor>> fakes(static_cast<size_t>(set_.critic_steps));
  for (size_t i = 0; i < fakes.size(); ++i)
    for (size_t j = 0; j < grp.size(); ++j) {
      const Segs& sg = sb.segs[grp[j]];
      const int64_t a = sg->start[i * n], e = i + 1 < fakes.size() ? sg->start[(i + 1) * n] : sg->total;
      fakes[i].push_back(slice(outs[j].detach(), 0, C * a, C * e));
    }
  return fakes;
}

void Trainer::critic_step(const Batch& b, size_t batch_index, bool reported, const std::vector<Tensor>* given) {
  using cuda::profile::ProfilePhase;
  const auto& grp = groups_[state_.group];
  const std::vector<Tensor> fakes = critic_fakes_of(b, given);
  std::vector<Tensor> params;
  for (const auto& g : dopt_.groups()) params.insert(params.end(), g.params.begin(), g.params.end());
  const bool may_fork = set_.critic != CriticLoss::ganimator;
  // The RNG counter is one device tensor that every draw reads and advances: two branches drawing at once
  // would race on it. So the stages' interpolation weights are drawn here, before any fork, in stage order
  // (the same draws, at the same offsets, as drawing each at its stage: without the ganimator pool's coin
  // flips nothing else draws in between).
  std::vector<Tensor> alphas;
  if (may_fork)
    for (size_t i = 0; i < grp.size(); ++i) alphas.push_back(draw_alpha(b));
  // Ganimator's critic keeps one loss per stage (its pool draws on the host inside the step); the others
  // split each stage into its Wasserstein term and its gradient penalty, two branches of their own.
  Tensor loss = stage_gradients(
      [&](size_t i, size_t part) {
        if (!may_fork) return critic_stage_loss(b, batch_index, reported, fakes[i], i);
        return part == 0 ? critic_stage_wasserstein(b, batch_index, fakes[i], i)
                         : critic_stage_penalty(b, reported, fakes[i], i, &alphas[i]);
      },
      may_fork ? 2 : 1, [&](size_t i) { return gan_.stage(grp[i]).critic_parameters(); }, params, "critic_loss",
      "critic.backward", may_fork, /*want_loss=*/reported || tap_, &dopt_);
  ProfilePhase aph("critic.adam");
  dopt_.step();
  dopt_.zero_grad();
  if (reported) report(LossField::Critic, loss);
}

Tensor Trainer::stage_gradients(const std::function<Tensor(size_t, size_t)>& stage_loss, size_t parts,
                                const std::function<std::vector<Tensor>(size_t)>& stage_params,
                                const std::vector<Tensor>& params, const char* tap_name, const char* backward_phase,
                                bool may_fork, bool want_loss, Adam* opt) {
  using cuda::profile::ProfilePhase;
  const size_t stages = groups_[state_.group].size();
  const auto sum_in_order = [](Tensor acc, const Tensor& t) { return acc.defined() ? add(acc, t) : t; };
  std::vector<std::vector<Tensor>> terms(stages, std::vector<Tensor>(parts));
  // The stage losses' sum in stage order, each stage's terms added first.
  const auto total_loss = [&] {
    Tensor loss;
    for (size_t i = 0; i < stages; ++i) {
      Tensor ls;
      for (size_t p = 0; p < parts; ++p) ls = sum_in_order(ls, terms[i][p]);
      loss = sum_in_order(loss, ls);
    }
    return loss;
  };
  // A parameter's gradient from its terms' gradients, in term order (an unused term gives none); with
  // `opt` and two terms, the second goes to the optimizer, which adds it in the update.
  const auto set_terms = [opt](const Tensor& param, const std::vector<std::vector<Tensor>>& g, size_t j) {
    if (opt && g.size() == 2 && g[0][j].defined() && g[1][j].defined()) {
      param.set_grad(g[0][j]);
      opt->add_gradient_term(param, g[1][j]);
      return;
    }
    Tensor acc;
    for (const auto& gp : g)
      if (gp[j].defined()) acc = acc.defined() ? add(acc, gp[j]) : gp[j];
    param.set_grad(acc);
  };
  // grad() rather than backward(): the sweep's gradients become the parameters' .grad as they are,
  // where backward() would copy each into a fresh leaf gradient (20 copies per step at group 0).
  if (!(may_fork && forked_stages(stages * parts))) {
    for (size_t i = 0; i < stages; ++i)
      for (size_t p = 0; p < parts; ++p) terms[i][p] = stage_loss(i, p);
    // Term p summed over the stages: a stage's share of its gradient is the same bits as its own term's.
    std::vector<Tensor> sums(parts);
    for (size_t p = 0; p < parts; ++p)
      for (size_t i = 0; i < stages; ++i) sums[p] = sum_in_order(sums[p], terms[i][p]);
    const Tensor loss = parts == 1 ? sums[0] : want_loss ? total_loss() : Tensor();
    if (tap_name && loss.defined()) tap(tap_name, loss);
    ProfilePhase bph(backward_phase);
    std::vector<std::vector<Tensor>> grads(parts);
    for (size_t p = 0; p < parts; ++p) grads[p] = grad({sums[p]}, params, {}, false, /*allow_unused=*/true);
    for (size_t j = 0; j < params.size(); ++j) set_terms(params[j], grads, j);
    return loss;
  }
  // The stages of a group share no tensor in a step (each stage's input is detached, each has its own
  // networks), and a stage's terms read only tensors made before the fork: so each (stage, term) is
  // computed with its gradients on its own stream (engine/stream_fork.h), in the order of the path above.
  std::vector<std::vector<Tensor>> sp(stages);
  std::vector<std::vector<std::vector<Tensor>>> grads(stages, std::vector<std::vector<Tensor>>(parts));
  {
    StreamFork fork(device_);
    for (size_t i = 0; i < stages; ++i) {
      sp[i] = stage_params(i);
      for (size_t p = 0; p < parts; ++p) {
        const size_t branch = i * parts + p;
        if (branch > 0) fork.side(static_cast<int>(branch));
        terms[i][p] = stage_loss(i, p);
        ProfilePhase bph(backward_phase);
        grads[i][p] = grad({terms[i][p]}, sp[i], {}, false, /*allow_unused=*/true);
      }
    }
  }
  const Tensor loss = parts == 1 || want_loss ? total_loss() : Tensor();
  for (size_t i = 0; i < stages; ++i)
    for (size_t j = 0; j < sp[i].size(); ++j) set_terms(sp[i][j], grads[i], j);
  if (tap_name && loss.defined()) tap(tap_name, loss);
  return loss;
}

bool Trainer::forked_stages(size_t branches) const {
  // After one iteration of the group in order (the lazily made tables and caches exist by then, so neither
  // branch makes one the other reads); never while the kernel profile charges each launch to the one
  // stream's clock. On the CPU the fork does nothing and the per-stage order gives the same bits, so the
  // CPU runs (and its tests check) the same host path.
  return branches > 1 && branches <= StreamFork::kMaxBranches && stage_streams() && iterations_in_group_ > 0 &&
         !cuda::profile::g_on;
}

std::vector<Tensor> Trainer::critic_fakes_of(const Batch& b, const std::vector<Tensor>* given) {
  if (given) return *given;
  const auto& grp = groups_[state_.group];
  cuda::profile::ProfilePhase ph("critic.fakes");
  std::vector<Tensor> fakes;
  chain(b, grp.back(), grp.front(), false, false, &fakes);
  return fakes;
}

Tensor Trainer::critic_loss(const Batch& b, size_t batch_index, bool reported, const std::vector<Tensor>* given) {
  const auto& grp = groups_[state_.group];
  const std::vector<Tensor> fakes = critic_fakes_of(b, given);
  Tensor loss;
  for (size_t i = 0; i < grp.size(); ++i) {
    Tensor ls = critic_stage_loss(b, batch_index, reported, fakes[i], i);
    loss = loss.defined() ? add(loss, ls) : ls;
  }
  return loss;
}

Tensor Trainer::draw_alpha(const Batch& b) {
  NoGradGuard ng;
  const int64_t n = set_.gp_alpha == GpAlpha::per_step ? 1 : static_cast<int64_t>(b.motions.size());
  Tensor u = random_uniform({n}, seed_, kStreamAlpha, offset_);
  advance_offset(offset_, u.numel());
  return u;
}

Tensor Trainer::critic_stage_loss(const Batch& b, size_t batch_index, bool reported, const Tensor& stage_fake, size_t i,
                                  const Tensor* alpha) {
  Tensor wass = critic_stage_wasserstein(b, batch_index, stage_fake, i);
  return add(wass, critic_stage_penalty(b, reported, stage_fake, i, alpha));
}

Tensor Trainer::critic_stage_wasserstein(const Batch& b, size_t batch_index, const Tensor& stage_fake, size_t i) {
  using cuda::profile::ProfilePhase;  // the steps' parts, named for bench_iteration --profile
  const int s = groups_[state_.group][i];
  ProfilePhase ph("critic.forward");
  const bool ganimator = set_.critic == CriticLoss::ganimator;
  Tensor fake = stage_fake.detach(), fake_d = fake;
  if (ganimator) {
    // GANimator's fake pool: store until full, then with p = 0.5 swap the current fake for a stored one.
    auto& pool = pools_[batch_index * static_cast<size_t>(pyr_.S) + s];
    const int64_t cap = set_.pool_size;
    if (cap > 0) {
      if (static_cast<int64_t>(pool.size()) < cap) {
        pool.push_back(fake);
      } else {
        Tensor u = random_uniform({2}, seed_, kStreamPool, offset_, DType::F64);
        advance_offset(offset_, 2);
        auto uv = u.to_vector();
        if (uv[0] < 0.5) {
          const int64_t j = std::min<int64_t>(cap - 1, static_cast<int64_t>(uv[1] * static_cast<double>(cap)));
          fake_d = pool[j];
          pool[j] = fake;
        }
      }
    }
  }
  SB_CHECK(gan_.has_critics(), "[train] stage {}: this network was built for inference and has no critic", s + 1);
  Tensor wass = critic_two_pass_ ? critic_difference(gan_.stage(s).D, b.real[s], fake_d, b.segs[s], b.frame_w[s])
                                 : critic_difference(gan_.stage(s).D, b.real[s], fake_d, b.segs[s], b.frame_w[s],
                                                     b.pair_segs[s], b.pair_w[s], b.pair_zero[s]);
  if (ganimator) wass = mul(wass, 0.5);
  return wass;
}

Tensor Trainer::critic_stage_penalty(const Batch& b, bool reported, const Tensor& stage_fake, size_t i,
                                     const Tensor* alpha) {
  using cuda::profile::ProfilePhase;
  const int s = groups_[state_.group][i];
  ProfilePhase ph("critic.forward");
  const double lgp = set_.lambda_gp;
  const int64_t n = static_cast<int64_t>(b.motions.size()), C = pyr_.C;
  const Tensor fake = stage_fake.detach();  // the current fake, never the pool's
  // Interpolates with alpha per batch element (or one per step): one segment_mix kernel, or (SKELBLEND_FUSED=0)
  // the composite's broadcast field and three elementwise ops, the same bits.
  Tensor xt;
  {
    NoGradGuard ng;
    const bool per_step = set_.gp_alpha == GpAlpha::per_step;
    Tensor u = alpha ? *alpha : draw_alpha(b);
    tap("alpha", u);
    if (fused_paths()) {
      xt = segment_mix(b.real[s], fake, u, b.segs[s]);
    } else {
      Tensor un = per_step ? expand(u, {n}) : u;
      Tensor alpha_field = segment_channel_broadcast(expand(reshape(un, {n, 1}), {n, C}).contiguous(), b.segs[s], true,
                                                     b.real[s].shape());
      xt = add(mul(b.real[s], alpha_field), mul(fake, rsub(1.0, alpha_field)));
    }
  }
  std::vector<double> coef(static_cast<size_t>(n), lgp / static_cast<double>(n));
  auto critic = gan_.stage(s).D.as_critic();
  Tensor gp;
  {
    ProfilePhase gph("critic.gradient_penalty");
    gp = set_.gp_path == GpPath::composite ? critic_gradient_penalty_composite(xt, critic, kLeakySlope, b.segs[s], coef)
                                           : critic_gradient_penalty(xt, critic, kLeakySlope, b.segs[s], coef);
  }
  tap("gp", gp);
  if (reported) report(LossField::Gp, gp);
  return gp;
}

void Trainer::generator_step(const Batch& b) {
  const auto& grp = groups_[state_.group];
  using cuda::profile::ProfilePhase;
  std::vector<Tensor> outs;
  {
    ProfilePhase ph("generator.forward");
    if (gen_input_.defined()) {
      // The frozen stages ran beside the critic's fakes (critic_fakes), at the counter reached here: skip
      // their draws.
      advance_offset(offset_, noise_draws(b, grp.front()));
      const Tensor input = gen_input_;
      gen_input_ = Tensor();
      chain(b, grp.back(), grp.front(), false, true, &outs, &input);
    } else {
      chain(b, grp.back(), grp.front(), false, true, &outs);
    }
  }
  ProfilePhase ph("generator.losses");
  const double ladv = set_.lambda_adv, lcon = set_.lambda_con;
  const bool paper = set_.contact_loss == ContactLoss::paper;
  const int64_t n = static_cast<int64_t>(b.motions.size());
  auto stage_loss = [&](size_t i) {
    const int s = grp[i];
    Tensor F = outs[i];
    Tensor score = gan_.critic(s, F, b.segs[s]);
    Tensor adv = neg(fused_paths() ? weighted_sum(score, b.frame_w[s]) : sum(mul(score, b.frame_w[s])));
    Tensor ls = mul(adv, ladv);
    report(LossField::Adversarial, adv);
    tap("adversarial", adv);
    const bool with_contact = lcon > 0 && !kin_[0].contacts.empty() && (!paper || s == pyr_.S - 1);
    if (with_contact) {
      // Every motion of the batch at once: (1/n) sum_j contact_loss_j.
      // The contact loss decodes physical features: the root's velocity rows back to m/frame.
      if (b.root_unscale[s].defined()) F = mul(F, b.root_unscale[s]);
      // Off: the loss can only still a foot the generator labels planted, not unlabel it.
      if (!set_.contact_label_grad) F = without_label_gradient(F, b.label_keep[s]);
      Tensor con = contact_loss_batch(F, b.segs[s], b.contact, 1.0 / static_cast<double>(n), paper,
                                      set_.rot6d != io::Rot6d::columns, fused_contact_);
      report(LossField::Contact, con);
      tap("contact", con);
      ls = add(ls, mul(con, lcon));
    }
    return ls;
  };
  stage_gradients([&](size_t i, size_t) { return stage_loss(i); }, 1,
                  [&](size_t i) { return gan_.stage(grp[i]).generator_parameters(); }, gopt_.groups()[0].params,
                  "generator_loss", "generator.backward", true);
  ProfilePhase aph("generator.adam");
  gopt_.step();
  gopt_.zero_grad();
}

const Tensor* Trainer::frozen_reconstruction_input(size_t bi) {
  const int first = groups_[state_.group].front();
  if (first == 0) return nullptr;
  if (rec_input_.size() != batches_.size()) rec_input_.assign(batches_.size(), Tensor());
  // z* and the frozen stages are fixed for the whole group (no noise is drawn in a reconstruction), so
  // their output is too: computed once (in the group's first, eager iteration, never inside a capture),
  // the reconstruction step then runs only the group's own stages.
  if (!rec_input_[bi].defined()) rec_input_[bi] = frozen_input(batches_[bi], first, true);
  return &rec_input_[bi];
}

void Trainer::reconstruction_step(const Batch& b, size_t bi) {
  const auto& grp = groups_[state_.group];
  using cuda::profile::ProfilePhase;
  ProfilePhase ph("reconstruction.forward");
  std::vector<Tensor> outs;
  chain(b, grp.back(), grp.front(), true, true, &outs, frozen_reconstruction_input(bi));
  const double lrec = set_.lambda_rec, lcr = set_.lambda_con_rec;
  const bool paper = set_.contact_loss == ContactLoss::paper;
  const int64_t n = static_cast<int64_t>(b.motions.size());
  auto stage_loss = [&](size_t i) {
    const int s = grp[i];
    Tensor err = abs(sub(outs[i], b.real[s]));
    Tensor rec = fused_paths() ? weighted_sum(err, b.elem_w[s]) : sum(mul(err, b.elem_w[s]));
    report(LossField::Reconstruction, rec);
    tap("reconstruction", rec);
    Tensor ls = mul(rec, lrec);
    if (!b.real_labels.empty() && (!paper || s == pyr_.S - 1)) {
      // The contact loss of the reconstruction, each frame weighted by the clip's own label (not the
      // generator's channel, which this step cannot then lower to hide a sliding foot): a planted foot of
      // the clip should stay planted where z* reproduces it.
      Tensor F = outs[i];
      if (b.root_unscale[s].defined()) F = mul(F, b.root_unscale[s]);
      F = add(mul(F, b.label_keep[s]), b.real_labels[s]);
      Tensor con = contact_loss_batch(F, b.segs[s], b.contact, 1.0 / static_cast<double>(n), paper,
                                      set_.rot6d != io::Rot6d::columns, fused_contact_);
      tap("reconstruction_contact", con);
      ls = add(ls, mul(con, lcr));
    }
    return ls;
  };
  stage_gradients([&](size_t i, size_t) { return stage_loss(i); }, 1,
                  [&](size_t i) { return gan_.stage(grp[i]).generator_parameters(); }, gopt_.groups()[0].params,
                  nullptr, "reconstruction.backward", true);
  ProfilePhase aph("reconstruction.adam");
  gopt_.step();
  gopt_.zero_grad();
}

void Trainer::run_steps() {
  const int64_t critic_steps = set_.critic_steps;
  gen_input_ = Tensor();
  for (size_t bi = 0; bi < batches_.size(); ++bi) {
    const Batch& b = batches_[bi];
    // The losses shown are the last critic step's, the generator's and the reconstruction's, summed
    // over the batches.
    if (batched_fakes()) {
      const auto fakes = critic_fakes(bi);
      for (int64_t i = 0; i < critic_steps; ++i)
        critic_step(b, bi, /*reported=*/i + 1 == critic_steps, &fakes[static_cast<size_t>(i)]);
    } else {
      for (int64_t i = 0; i < critic_steps; ++i) critic_step(b, bi, /*reported=*/i + 1 == critic_steps);
    }
    generator_step(b);
    reconstruction_step(b, bi);
  }
  ++iterations_in_group_;
}

void Trainer::set_cuda_graphs(bool on) {
  graphs_ = on;
  graph_pending_.clear();
  graph_.reset();
  graph_group_ = -1;
  iterations_in_group_ = 0;
}

bool Trainer::cuda_graphs() const {
  return graphs_ && device_ == Device::CUDA && set_.critic != CriticLoss::ganimator && !tap_ && !cuda::profile::g_on;
}

StepLosses Trainer::iterate() {
  SB_CHECK(state_.group < static_cast<int>(groups_.size()), "[train] training is already finished");
  if (cuda_graphs()) return iterate_graph();
  pending_.clear();
  run_steps();
  ++state_.iteration;
  return read_reported();
}

StepLosses Trainer::iterate_graph() {
  if (graph_group_ != state_.group) {
    graph_pending_.clear();
    graph_.reset();
    graph_group_ = state_.group;
    graph_warm_ = false;
  }
  pending_.clear();
  if (!graph_warm_) {
    run_steps();
    graph_warm_ = true;
  } else {
    if (!graph_) {
      const auto t0 = std::chrono::steady_clock::now();
      auto g = std::make_unique<StepGraph>();
      g->capture([this] { run_steps(); });
      graph_ = std::move(g);
      capture_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++captures_;
      graph_pending_ = pending_;  // tensors the graph writes on every replay
    }
    graph_->replay();
    pending_ = graph_pending_;
  }
  ++state_.iteration;
  return read_reported();
}

StepLosses Trainer::read_reported() {
  StepLosses total;
  if (pending_.empty()) return total;
  std::vector<Tensor> flat;
  for (auto& p : pending_) flat.push_back(reshape(p.second, {1}));
  const std::vector<double> v = (flat.size() == 1 ? flat[0] : concat(flat, 0)).to_vector();  // one transfer
  for (size_t i = 0; i < pending_.size(); ++i) {
    switch (pending_[i].first) {
      case LossField::Critic:
        total.critic += v[i];
        break;
      case LossField::Gp:
        total.gp += v[i];
        break;
      case LossField::Adversarial:
        total.adversarial += v[i];
        break;
      case LossField::Contact:
        total.contact += v[i];
        break;
      case LossField::Reconstruction:
        total.reconstruction += v[i];
        break;
    }
  }
  pending_.clear();
  return total;
}

void Trainer::train(const std::function<void(const Progress&)>& on_iter, const std::function<void()>& on_group_end,
                    const std::function<bool()>& stop) {
  const int64_t iters = iterations_per_group();
  while (state_.group < static_cast<int>(groups_.size())) {
    while (state_.iteration < iters) {
      StepLosses l = iterate();
      std::vector<int> stages;
      for (int s : groups_[state_.group]) stages.push_back(s + 1);
      if (!l.finite())
        SB_FAIL(
            "[train] a loss became NaN/Inf at stages {} iteration {} (critic {}, gp {}, adversarial {}, contact {}, "
            "reconstruction {}); the last saved model is kept",
            fmt::join(stages, ","), state_.iteration, l.critic, l.gp, l.adversarial, l.contact, l.reconstruction);
      if (on_iter) on_iter({state_.group, static_cast<int>(groups_.size()), state_.iteration, iters, stages, l});
      if (stop && stop()) return;
    }
    ++state_.group;
    state_.iteration = 0;
    if (state_.group >= static_cast<int>(groups_.size())) state_.finished = true;
    begin_group();
    if (on_group_end) on_group_end();
    if (stop && stop()) return;
  }
}

std::vector<Tensor> Trainer::reconstruct() {
  NoGradGuard ng;
  std::vector<Tensor> res;
  for (size_t i = 0; i < batches_.size(); ++i) {
    const Batch& b = batches_[i];
    Tensor out = chain(b, pyr_.S - 1, pyr_.S, true, false, nullptr);
    const int64_t C = pyr_.C;
    const Segs& sg = b.segs[pyr_.S - 1];
    for (int64_t j = 0; j < sg->count(); ++j)
      res.push_back(reshape(slice(out, 0, C * sg->start[j], C * (sg->start[j] + sg->len[j])), {C, sg->len[j]}));
  }
  return res;
}

}  // namespace sb::model
