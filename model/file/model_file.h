// The model file (docs/checkpoint-format.md "Model entries"): everything generate/blend/reconstruct
// need (options, each motion's skeleton, source rig, begin position and features, the networks, the
// per-motion pyramid lengths, amplitudes and z*) plus the training state a resumed run needs to reach
// the same bytes as an uninterrupted one (iteration, Adam moments, RNG offset, fake pools). Nothing in
// it varies between identical runs (no time, host or path). Written atomically by io/checkpoint.
// A file is trusted for nothing: every field is validated against the others before use
// (model/file/model_file_checks.h, docs/checkpoint-format.md "Trust"). Checked by tests/model/test_model_file.cpp
// (round trip, resume = uninterrupted, corrupted files), test_model_trust.cpp and test_model_fuzz.cpp.
#pragma once
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "io/motion.h"
#include "model/net/gan.h"
#include "model/config/options.h"
#include "model/train/trainer.h"

namespace sb::model {

// Format 2 (issue 11) derives the network configuration from the skeleton and options instead of storing
// it; format 1 also stored it as the entry "network". Both load (docs/checkpoint-format.md "Model versions").
constexpr int64_t kModelVersion = 2;

struct TrainedMotion {
  std::string name;
  io::Skeleton skeleton;
  io::SourceRig rig;
  Eigen::Vector2d begin = Eigen::Vector2d::Zero();
  double frame_time = 1.0 / 30.0;
  Eigen::MatrixXd features;  // C x T_k, the training motion at the effective rate
  int frames() const { return static_cast<int>(features.cols()); }
};

struct Model {
  Options options;
  std::vector<TrainedMotion> motions;
  Gan gan;
  std::vector<std::vector<int64_t>> lengths;   // [s][k]
  std::vector<std::vector<double>> amplitude;  // [s][k]
  std::vector<Tensor> zstar;                   // [k]: (C, L_{k,1})
  TrainerState state;
  int64_t iterations_per_group = 0;
  std::string id;  // the file's CRC-64 in hex: a content id for sidecars
  int K() const { return static_cast<int>(motions.size()); }
  int S() const { return gan.stages(); }
  std::vector<std::string> names() const;
};

// Writes the trainer's model atomically to `path` (overwrite policy is the caller's). `version` 1 writes
// the older format (with the "network" entry): kept only so that tests can prove such files still load.
void save_model(const std::string& path, Trainer& trainer, int64_t version = kModelVersion);
// Reads a model file for inference; errors name the file (foreign, truncated, corrupted, newer) and, for
// a well-formed file whose entries lie, the entry and field. The network is an inference build
// (Gan::for_inference): the generator side gets the stored weights, uninitialised before, and the
// critics are not built (their entries' dtypes and shapes are still checked, their values only through
// the whole-file CRC-64). Training and resume use restore_trainer, which loads and checks everything.
Model load_model(const std::string& path);
// The same from a file image in memory (the embedding API's open-from-buffer); `source` names it in errors.
Model load_model_bytes(const uint8_t* data, size_t size, const std::string& source);
// Restores a trainer built from the same clips and options to the state saved in `path` (for --resume);
// errors if the clips or options differ from those the model was trained with, and checks the progress
// counters, optimizer state and pools before the trainer uses them.
void restore_trainer(Trainer& trainer, const std::string& path);
// The options stored in a model file (to rebuild the trainer before restore_trainer).
Options model_options(const std::string& path);

}  // namespace sb::model
