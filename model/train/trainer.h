// The training loop of SPEC §8: stage groups trained in order (earlier groups frozen), each iteration
// 5 critic steps (WGAN-GP), 1 generator step (adversarial + contact) and 1 reconstruction step, with
// fresh Adam states per group, per-motion ragged batches (or the other batching modes), Philox noise
// whose counter offset is part of the state — so a run resumed from a checkpoint reaches the same bits.
// Checked by tests/model/test_trainer.cpp (overfitting a tiny stage, determinism, resume, losses).
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/adam.h"
#include "engine/cuda_graph.h"
#include "model/config/options.h"
#include "model/config/settings.h"
#include "model/net/gan.h"
#include "model/train/training_set.h"

namespace sb::model {

struct StepLosses {
  double critic = 0, gp = 0, adversarial = 0, contact = 0, reconstruction = 0;
  bool finite() const;
};

struct Progress {
  int group = 0, groups = 0;              // 0-based group index, group count
  int64_t iteration = 0, iterations = 0;  // within the group (done, total)
  std::vector<int> stages;                // 1-based stages of the group
  StepLosses losses;
};

// Everything a checkpoint must restore to continue bit-exactly.
struct TrainerState {
  int group = 0;
  int64_t iteration = 0;  // iterations done in `group`
  bool finished = false;
};

// A subset of the motions as one ragged batch, at every stage (flat ragged tensors, segments.h).
struct Batch {
  std::vector<int> motions;
  std::vector<Segs> segs;            // [s]
  std::vector<Tensor> real;          // [s]: M_s, C channels
  std::vector<Tensor> map;           // [s]: training id map, C_m channels (undefined when nothing is conditioned)
  std::vector<Tensor> amp;           // [s]: a_{k,s} at every element of motion k
  std::vector<Tensor> frame_w;       // [s]: 1 / (n L_k) per frame (1 channel): the per-motion mean over frames
  std::vector<Tensor> elem_w;        // [s]: 1 / (n C L_k) per element (x rec_root_weight on the root's dx, dz rows)
  std::vector<Tensor> root_unscale;  // [s]: 1 / root_velocity_scale on the root's dx, dz rows, 1 elsewhere (or none)
  std::vector<Tensor> label_keep;    // [s]: 0 on the contact label rows, 1 elsewhere (for the contact options)
  std::vector<Tensor> real_labels;   // [s]: the clips' contact labels on those rows, 0 elsewhere (lambda_con_rec)
  std::vector<Segs> pair_segs;       // [s]: the critic's one pass over [real; fake], 2n segments (critic_pair)
  std::vector<Tensor> pair_w;        // [s]: [-frame_w; frame_w], the signed weights of that pass
  std::vector<Tensor> pair_zero;     // [s]: critic_pair_zero(pair_w[s]), exactly 0 (the head bias's factor)
  Tensor zstar;                      // stage 1, C channels
  ContactBatch contact;              // the motions' skeletons and begins for the contact loss (all stages)
  int64_t frames(int s) const { return segs[s]->total; }
};

// The critic's Wasserstein term of one stage over the n motions of `segs` with frame weights `w`:
//   sum_t w_t D(fake)_t - sum_t w_t D(real)_t.
// With `pair_segs` (the training default) D runs once over the concatenation [real; fake] with that
// table of 2n segments (critic_pair_segments): the conv kernels are ragged per segment (reflect padding
// inside each), so each half gets the per-frame scores its own pass would give; the signed weights
// `pair_w` = [-w; w] (critic_pair_weights) make the two halves two rows of one row sum, which add in
// the same order as the two passes' sums, and the difference is their sum. Without (null) it is two
// passes, the reference tests/model/test_critic_pair.cpp compares it with. real and fake: contiguous,
// C channels over segs. `pair_zero` (critic_pair_zero of pair_w, built once per batch) saves its two
// row sums each step; undefined: computed here.
Tensor critic_difference(const ConvStack& D, const Tensor& real, const Tensor& fake, const Segs& segs, const Tensor& w,
                         const Segs& pair_segs = nullptr, const Tensor& pair_w = Tensor(),
                         const Tensor& pair_zero = Tensor());
Segs critic_pair_segments(const Segs& segs);
Tensor critic_pair_weights(const Tensor& frame_w);
// The sum of the pair weights' two rows, -S + S: exactly 0, the factor of the critic head's bias.
Tensor critic_pair_zero(const Tensor& pair_w);

class Trainer {
 public:
  // `device`: where the networks, the data and the optimizer state live (the model file is the same
  // format either way; results are deterministic per device, and differ between devices by rounding).
  Trainer(std::vector<MotionData> motions, Options options, Device device = Device::CPU);
  Device device() const { return device_; }

  // Runs until every group is done or stop() returns true (checked after each iteration). `on_iter`
  // is called after each iteration; `on_group_end` after each group (the CLI saves the model there).
  void train(const std::function<void(const Progress&)>& on_iter, const std::function<void()>& on_group_end,
             const std::function<bool()>& stop);
  // One iteration of the current group (exposed for tests).
  StepLosses iterate();
  // CUDA graphs (engine/cuda_graph.h): on a CUDA trainer, each group's first iteration runs eagerly (it
  // fills the caches a step reads: device tables, constants), the second is captured as one graph and
  // replayed, and every later one replays it — the same kernels on the same addresses, so the same bits
  // as eager. On by default (SKELBLEND_CUDA_GRAPHS=0 turns it off); ignored on the CPU, for the
  // ganimator critic, whose fake pool branches on a random draw on the host every step, while a tap
  // reads the step's values and while the kernel profile records an event per launch.
  void set_cuda_graphs(bool on);
  bool cuda_graphs() const;
  // The captured iteration's launch counts (kernels, copies, memsets), once the current group has one.
  const StepGraph* iteration_graph() const { return graph_.get(); }
  // Host time spent recording CUDA graphs so far (capture and instantiation; the replays are iterations).
  double capture_seconds() const { return capture_s_; }
  int captures() const { return captures_; }

  const Options& options() const { return opt_; }    // as given (text: what the model file records)
  const Settings& settings() const { return set_; }  // the same, parsed once (what the steps read)
  const std::vector<MotionData>& motions() const { return motions_; }
  const TrainingPyramid& pyramid() const { return pyr_; }
  Gan& gan() { return gan_; }
  const Gan& gan() const { return gan_; }
  const TrainerState& state() const { return state_; }
  TrainerState& state() { return state_; }
  const Tensor& rng_offset() const { return offset_; }
  const std::vector<Tensor>& zstar() const { return zstar_; }  // [k]: (C, L_{k,1})
  std::vector<std::vector<int>> groups() const { return groups_; }
  int64_t iterations_per_group() const { return set_.iterations; }
  // The current group's optimizers (created fresh at a group's start).
  Adam& generator_optimizer() { return gopt_; }
  Adam& critic_optimizer() { return dopt_; }
  void begin_group();  // fresh Adam states for state().group (also used after loading a checkpoint)
  // ganimator critic's pools, one per (batch, stage): [batch_index * S + stage][entry] (a batch's fakes have
  // that batch's lengths, so batches never share a pool).
  std::vector<std::vector<Tensor>>& fake_pools() { return pools_; }
  // The ragged batches one iteration steps over (one per motion subset of the batching mode).
  const std::vector<Batch>& batches() const { return batches_; }
  // The loss of one critic step on batches()[batch] (recorded; it draws the step's noise and alphas and
  // feeds the fake pool like a step, but updates nothing): what the critic step back-propagates.
  Tensor critic_step_loss(size_t batch);
  // The critic's passes over the real and the fake motions: one pass over both (false, the default) or
  // two (true, the reference tests compare the one pass with; critic_difference).
  void set_critic_two_pass(bool on) { critic_two_pass_ = on; }
  // The fakes of an iteration's critic steps: drawn in one chain over the batch repeated once per step
  // (true, the default where it computes the same function: the generator does not change during the
  // critic steps, and no batch norm mixes the steps' statistics), or one chain per step (false).
  void set_batched_fakes(bool on) { batched_fakes_ = on; }
  bool batched_fakes() const;
  // Every critic step's fakes of batches()[bi] from one chain over the batch repeated once per step (it
  // draws the noise like the steps, "noise" taps included): [step][stage of the current group].
  std::vector<std::vector<Tensor>> critic_fakes(size_t bi);
  // The generator step's frozen stages (those before the group's first), run beside the critic steps' fakes
  // (true, the default where the critic steps' draws are known ahead: batched fakes, no ganimator pool, no
  // tap) with its noise drawn at the counter the generator step would reach, so the same bits; or in the
  // generator step (false).
  void set_early_generator_prefix(bool on) { early_prefix_ = on; }
  bool early_generator_prefix() const;

  // Reconstruction chain (z* at stage 1, zero noise after) for all motions: the stage-S outputs [k].
  std::vector<Tensor> reconstruct();

  // An observer of the values a step draws and computes, in the order it draws them: "noise" (each
  // stage's z_s, amplitude applied), "alpha" (each penalty's interpolation weights), "critic_loss",
  // "gp", "adversarial", "contact", "generator_loss", "reconstruction". bench/bench_iteration.cpp
  // exports them so a peer in another framework can replay the same step; unset (the default), the
  // steps do nothing extra.
  using Tap = std::function<void(const char* name, const Tensor& value)>;
  void set_tap(Tap tap) { tap_ = std::move(tap); }
  // The generator's contact loss: the fused kernels (one forward and one backward launch per stage for all
  // motions, the default) or the per-motion composite of model/net/kinematics.h (the oracle; tests compare
  // the two on a training iteration).
  void set_fused_contact_loss(bool on) { fused_contact_ = on; }

 private:
  Batch make_batch(const std::vector<int>& motions) const;
  Tensor draw_noise(const Batch& b, int s, const Tensor* offset = nullptr);  // offset: else offset_
  int64_t noise_draws(const Batch& b, int end) const;  // the counter steps draw_noise takes for stages [0, end)
  // Stage `first`'s input from the stages before it (frozen, no gradient), resampled to its length.
  Tensor frozen_input(const Batch& b, int first, bool reconstruction, const Tensor* noise_offset = nullptr);
  Tensor chain(const Batch& b, int last, int first_trained, bool reconstruction, bool record, std::vector<Tensor>* outs,
               const Tensor* input = nullptr, const Tensor* noise_offset = nullptr);
  // The reconstruction's input to the group's first stage for batch bi (the frozen stages' output on z*,
  // resampled), computed once per group; null where the group starts at stage 1.
  const Tensor* frozen_reconstruction_input(size_t bi);
  // The steps queue their loss values (scalar tensors) with report(); iterate() reads them all with one
  // transfer at its end, so a GPU step never waits for the device to drain in mid-iteration.
  void run_steps();  // every batch's critic, generator and reconstruction steps
  StepLosses iterate_graph();
  // `fakes`: the step's fakes per stage of the group (batched_fakes), or null to draw them.
  void critic_step(const Batch& b, size_t batch_index, bool reported, const std::vector<Tensor>* fakes = nullptr);
  Tensor critic_loss(const Batch& b, size_t batch_index, bool reported, const std::vector<Tensor>* fakes = nullptr);
  // One stage's critic loss (Wasserstein terms and gradient penalty): stage grp[i] of the current group.
  // `alpha`: the interpolation weights drawn beforehand (draw_alpha), or null to draw them here.
  Tensor critic_stage_loss(const Batch& b, size_t batch_index, bool reported, const Tensor& fake, size_t i,
                           const Tensor* alpha = nullptr);
  // Its two terms, in this order (the ganimator pool's draw comes with the first).
  Tensor critic_stage_wasserstein(const Batch& b, size_t batch_index, const Tensor& fake, size_t i);
  Tensor critic_stage_penalty(const Batch& b, bool reported, const Tensor& fake, size_t i, const Tensor* alpha);
  Tensor draw_alpha(const Batch& b);  // the gradient penalty's U(0,1) weights: one per motion, or one per step
  std::vector<Tensor> critic_fakes_of(const Batch& b, const std::vector<Tensor>* given);
  // Each stage's loss, the sum of its `parts` terms stage_loss(i, p), and its gradients w.r.t.
  // stage_params(i) (the .grad of those parameters). Where forked_stages() allows (and may_fork), every
  // (stage, term) is a branch of its own (engine/stream_fork.h: stage i's term p is branch i * parts + p);
  // else the terms are summed over the stages first, term by term. Either way a parameter's gradient is its
  // terms' gradients added in term order: the same bits. Returns the stage losses' sum in stage order, each
  // stage's terms added first (tapped as tap_name unless null); with parts > 1 only when `want_loss`.
  // With `opt` (the parameters' optimizer) and two terms, a parameter's second term's gradient goes to
  // opt->add_gradient_term instead of an add: its update adds the two (the same bits, no add kernels).
  Tensor stage_gradients(const std::function<Tensor(size_t, size_t)>& stage_loss, size_t parts,
                         const std::function<std::vector<Tensor>(size_t)>& stage_params,
                         const std::vector<Tensor>& params, const char* tap_name, const char* backward_phase,
                         bool may_fork, bool want_loss = true, Adam* opt = nullptr);
  bool forked_stages(size_t branches) const;
  void generator_step(const Batch& b);
  void reconstruction_step(const Batch& b, size_t batch_index);
  enum class LossField { Critic, Gp, Adversarial, Contact, Reconstruction };
  void report(LossField f, const Tensor& value) { pending_.emplace_back(f, value.detach()); }
  StepLosses read_reported();

  Options opt_;
  Settings set_;
  Device device_ = Device::CPU;
  std::vector<MotionData> motions_;
  TrainingPyramid pyr_;
  Gan gan_;
  std::vector<std::vector<int>> groups_;  // 0-based stage indices
  std::vector<KinematicSkeleton> kin_;
  std::vector<Tensor> zstar_;
  std::vector<std::vector<Tensor>> maps_;  // [s][k]: the training map of motion k at stage s
  Tensor offset_ = zeros({1}, DType::I64);
  uint64_t seed_ = 1337;
  TrainerState state_;
  Adam gopt_, dopt_;
  std::vector<std::vector<Tensor>> pools_;
  std::vector<std::vector<int>> subsets_;  // the motion subsets one iteration steps over (batching)
  std::vector<Batch> batches_;             // one per subset
  bool early_prefix_ = true;
  Tensor gen_input_;  // this iteration's generator input to the group's first stage (early_generator_prefix)
  std::vector<Tensor> rec_input_;                      // [bi]: frozen_reconstruction_input's (begin_group clears it)
  std::vector<std::pair<LossField, Tensor>> pending_;  // losses reported in this iteration
  Tap tap_;
  bool fused_contact_ = true;
  int64_t iterations_in_group_ = 0;  // iterations since the group began (the first runs in order)
  bool critic_two_pass_ = false;
  bool batched_fakes_ = true;
  std::vector<Batch> steps_batches_;  // [bi]: batches_[bi]'s motions repeated critic_steps times (batched fakes)
  bool graphs_ = cuda_graphs_requested();
  std::unique_ptr<StepGraph> graph_;  // the current group's captured iteration
  int graph_group_ = -1;
  double capture_s_ = 0;
  int captures_ = 0;
  bool graph_warm_ = false;                                  // the group's eager warm-up iteration has run
  std::vector<std::pair<LossField, Tensor>> graph_pending_;  // the captured iteration's loss tensors
  void tap(const char* name, const Tensor& v) {
    if (tap_) tap_(name, v.detach());
  }
};

}  // namespace sb::model
