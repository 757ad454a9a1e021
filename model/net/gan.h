// The GAN pyramid (SPEC §5-6): per stage a generator G_s, a critic D_s and, on conditioned stages, the
// id-map modulation stacks Gamma_s, B_s (SPADE: skeleton convs like G; FiLM: kernel-1 masked linear).
// stage_forward is one step of the recursion h_s = G_s(x_s + z_s) + x_s, out_s = Mod_s(h_s, m_s).
// All motions of a batch run as one ragged batch (engine/segments.h).
// A Gan is built for training (every network, initialised from the seed) or for inference (the generator
// side only, unallocated until the model file's weights are loaded into it: see for_inference).
// Checked by the trainer and loss tests (tests/model/test_trainer.cpp, test_training_losses.cpp) and, for
// the inference build, tests/api/test_api_open.cpp.
#pragma once
#include <string>
#include <vector>

#include "kernels/modulate.h"
#include "model/config/settings.h"
#include "model/net/layers.h"

namespace sb::model {

// The shape of the networks and the settings they read (cond_type, cond_norm, cond_position), derived by
// model/net/network_config.h.
struct GanConfig {
  int64_t entities = 0, channels = 0, map_channels = 0;  // E, C = 6E, C_m
  int stages = 7;
  std::vector<std::vector<int>> neighbours;  // SPEC §3 lists over the E entities
  std::vector<bool> conditioned;             // per stage (size stages)
  Settings settings;
  DType dtype = DType::F32;
};

struct Stage {
  ConvStack G, D, gamma, beta;  // gamma/beta empty unless conditioned
  bool conditioned = false;
  Tensor running_mean, running_var;  // cond_norm = batch: per channel, momentum 0.1

  std::vector<Tensor> generator_parameters() const;  // G, Gamma, B
  std::vector<Tensor> critic_parameters() const { return D.parameters(); }
};

class Gan {
 public:
  Gan() = default;
  // For training: every network, weights initialised from `seed` (SPEC §4, layers.h).
  Gan(GanConfig cfg, uint64_t seed);
  // For inference (load_model): G_s, Gamma_s, B_s and the running statistics with their topologies but
  // no storage, for a loader to fill through slots(); the critics keep their topologies only (so the
  // loader can check the stored critic shapes) and are never allocated. Sampling does not run D_s, and a
  // random initialisation that the stored weights replace at once was most of an open's time.
  static Gan for_inference(GanConfig cfg);
  bool has_critics() const { return critics_; }
  const GanConfig& config() const { return cfg_; }
  int stages() const { return static_cast<int>(stages_.size()); }
  Stage& stage(int s) { return stages_.at(static_cast<size_t>(s)); }
  const Stage& stage(int s) const { return stages_.at(static_cast<size_t>(s)); }

  // out_s for x_s (ragged, C channels over segs), noise z_s (same shape, or undefined for none) and the
  // stage's id map m_s (C_m channels over segs; ignored on unconditioned stages). `training` selects
  // batch statistics (and updates the running ones) for cond_norm = batch.
  Tensor stage_forward(int s, const Tensor& x, const Tensor& z, const Tensor& map, const Segs& segs, bool training);
  // D_s(x): one channel per frame. Not in an inference build.
  Tensor critic(int s, const Tensor& x, const Segs& segs) const;
  // Every parameter and buffer with a stable name ("s3.G.l2.w", "s1.gamma.l0.b", "s1.running_mean");
  // weights carry their conv topology (their mask), so files can store only the masked entries.
  struct Named {
    std::string name;
    Tensor tensor;
    Topology topo;  // set for conv weights
  };
  // (Only the allocated ones: an inference build lists no critic.)
  std::vector<Named> named_tensors() const;
  // Every tensor a model file stores, in named_tensors' order, critics included, with the shape it has
  // when allocated and where it lives (undefined until loaded in an inference build). `critic`: part of
  // a D_s, which an inference build never allocates.
  struct Slot {
    std::string name;
    Shape shape;
    Topology topo;  // set for conv weights (stored as their masked entries)
    Tensor* tensor;
    bool critic;
  };
  std::vector<Slot> slots();
  // Moves every parameter (a fresh leaf that requires gradients if it did) and buffer to `device`.
  void to(Device device);
  Device device() const { return device_; }  // where the networks live (CPU until to())

 private:
  Tensor modulation(int s, const Tensor& h, const Tensor& map, const Segs& segs, bool training);
  // Checks cfg and builds the stages' layers over their topologies; allocated = initialise from init.
  void build(InitStreams* init);
  GanConfig cfg_;
  std::vector<Stage> stages_;
  bool critics_ = true;
  Device device_ = Device::CPU;
};

}  // namespace sb::model
