// Network building blocks (SPEC §4-5): a skeleton-conv layer with SPEC's per-entity Kaiming-uniform
// initialisation, and a stack of them (G_s, D_s, Gamma_s, B_s share this shape: LeakyReLU 0.2 between
// layers, linear output). Parameters are float32 leaves; initial values come from Philox with one stream
// per parameter, so a seed fixes every weight on every backend.
// Checked through the trainer and model-file tests (tests/model/test_trainer.cpp, test_model_file.cpp).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "engine/ops.h"

namespace sb::model {

constexpr double kLeakySlope = 0.2;

// Hands out Philox stream ids in construction order: the same architecture gets the same streams.
struct InitStreams {
  uint64_t seed = 1337;
  uint64_t next = 1;
  uint64_t take() { return next++; }
};

struct ConvLayer {
  Topology topo;
  Tensor w, b;  // (cout, cin, k) masked dense storage, (cout)

  ConvLayer() = default;
  // W, b ~ U(+-1/sqrt(f)) per output entity, f = |N(e)| * cin_per * k (plain conv: cin * k);
  // entries outside the mask are exactly 0.
  ConvLayer(Topology topo, InitStreams& init, DType dtype = DType::F32);
  Tensor forward(const Tensor& x, const Segs& segs, std::optional<double> act = std::nullopt) const;
};

struct ConvStack {
  std::vector<ConvLayer> layers;

  ConvStack() = default;
  ConvStack(const std::vector<Topology>& topologies, InitStreams& init, DType dtype = DType::F32);
  // LeakyReLU after every layer but the last (fused into the conv epilogue).
  Tensor forward(const Tensor& x, const Segs& segs) const;
  std::vector<Tensor> parameters() const;  // w0, b0, w1, b1, ...
  std::vector<ops::CriticLayer> as_critic() const;
  int64_t out_channels() const { return layers.back().topo->cout(); }
};

}  // namespace sb::model
