// Small trainings for the trainer tests (CPU and CUDA): the shared Xia pair cut short, and a trainer's
// weights flattened in parameter order and its step losses compared, so two trainings can be compared bit
// for bit.
#pragma once
#include <string>
#include <vector>

#include "model/train/trainer.h"
#include "model/train/training_set.h"
#include "tools/clip_arg.h"

namespace sb::test {

// Xia normal.bvh@0:frames_a and proud.bvh@0:frames_b under `dir` (the shared BVH folder), loaded for `o`.
inline std::vector<model::MotionData> xia_pair(const std::string& dir, const model::Options& o, int frames_a,
                                               int frames_b) {
  return model::load_training_motions(
      {cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:" + std::to_string(frames_a)),
       cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh@0:" + std::to_string(frames_b))},
      o, false);
}

// Every weight of the trainer's GAN, in named_tensors() order, as doubles.
inline std::vector<double> trainer_weights(const model::Trainer& t) {
  std::vector<double> v;
  for (auto& n : t.gan().named_tensors()) {
    auto x = n.tensor.to_vector();
    v.insert(v.end(), x.begin(), x.end());
  }
  return v;
}

// Every loss of two steps equal, bit for bit.
inline bool same_losses(const model::StepLosses& a, const model::StepLosses& b) {
  return a.critic == b.critic && a.gp == b.gp && a.adversarial == b.adversarial && a.contact == b.contact &&
         a.reconstruction == b.reconstruction;
}

}  // namespace sb::test
