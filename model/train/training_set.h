// The K training motions as the trainer needs them (SPEC §5, §8): clips loaded with the options' motion
// settings (cut on the command line as `clip.bvh@2s:8s` or `clip.bvh@60:240`: tools/clip_arg.h), checked
// to share one skeleton, their features, begin positions, per-motion pyramid lengths, level data and amplitudes.
// Checked by tests/model/test_trainer.cpp (Xia normal + proud: own lengths per motion).
#pragma once
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "io/clip.h"
#include "model/config/settings.h"
#include "model/net/kinematics.h"

namespace sb::model {

// One training clip: a BVH file and an optional cut in seconds of the source clip. The command line's
// syntax for it (walk.bvh@60:240, walk.bvh@2s:8s) is parsed by tools/clip_arg.h.
struct ClipSource {
  std::string path, name;  // name: the file's stem (what maps and messages call it)
  std::optional<double> from_s, to_s;
  io::SceneChoice scene;  // FBX / glTF / Collada: which skeleton and take
};

io::LoadOptions load_options(const Settings& settings, bool lenient);

struct MotionData {
  std::string name;
  io::Clip clip;
  Eigen::MatrixXd features;  // C x T_k at 30 fps (the effective rate)
  Eigen::Vector2d begin;     // (x_0, z_0)
  int frames() const { return static_cast<int>(features.cols()); }
};

// Loads and checks the clips: the same kept joints (names and parents) in every clip, else an error
// naming both files and the first differing joint; clip names usable in id maps.
std::vector<MotionData> load_training_motions(const std::vector<ClipSource>& clips, const Settings& settings,
                                              bool lenient);
// The same for a run's options as given (the text a model file records), converted once here.
inline std::vector<MotionData> load_training_motions(const std::vector<ClipSource>& clips, const Options& options,
                                                     bool lenient) {
  return load_training_motions(clips, Settings(options), lenient);
}
// The skeleton check on its own (also used when resuming).
void check_same_skeleton(const std::vector<MotionData>& motions);

// Per-stage tensors of the training batch (all motions, ragged), float32.
struct TrainingPyramid {
  int K = 0, S = 0;
  int64_t C = 0;
  std::vector<std::vector<int64_t>> lengths;   // [s][k] = L_{k,s}
  std::vector<Segs> segs;                      // [s]
  std::vector<std::vector<Tensor>> real;       // [s][k]: M_{k,s}, (C, L_{k,s})
  std::vector<std::vector<double>> amplitude;  // [s][k]: a_{k,s}
  Segs full;                                   // the full-rate lengths T_k
};
// SPEC §5: L_{k,s} from pyr(T_k) (S = min(stages, min_k |pyr(T_k)|), longer pyramids drop their coarsest
// levels), M_{k,s} = resample(M_k, L_{k,s}) directly from full rate, and the amplitudes.
TrainingPyramid build_pyramid(const std::vector<MotionData>& motions, const Settings& settings);

// The network's space (option root_velocity_scale): the root entity's velocity rows dx, dz (rows C-6 and C-4,
// SPEC §2) times `factor`; everything else as the features are. `network_features` goes in, `physical_features`
// comes back out (both exact for factor 1); `root_velocity_factors` is the per-element factor tensor shaped like a
// ragged batch `like` of C channels over `segs` (1 everywhere but the two rows).
Eigen::MatrixXd network_features(Eigen::MatrixXd physical, double factor);
Eigen::MatrixXd physical_features(Eigen::MatrixXd network, double factor);
Tensor root_velocity_factors(const Tensor& like, const Segs& segs, int64_t C, double factor);
// 1 on the contact label rows 6(J + c), c < nc (SPEC §2: channel 0 of each contact entity), 0 elsewhere, shaped
// like a ragged batch `like` of C channels over `segs`: the rows the reconstruction's contact term takes from the
// clip rather than from the generator (option lambda_con_rec).
Tensor contact_label_rows(const Tensor& like, const Segs& segs, int64_t C, int J, int nc);
// F's values with no gradient into the rows where `keep` (1 - contact_label_rows) is 0: a loss of the result
// reaches F only through its other rows (option contact_label_grad off). Exact: x - x is 0 in floating point.
Tensor without_label_gradient(const Tensor& F, const Tensor& keep);

// The kinematic skeleton of motion k for the differentiable FK (its own offsets).
KinematicSkeleton kinematic_skeleton(const io::Skeleton& sk, DType dtype = DType::F32);

// Features (C x T) <-> a (C, T) tensor.
Tensor features_tensor(const Eigen::MatrixXd& f, DType dtype = DType::F32);
Eigen::MatrixXd tensor_features(const Tensor& t);  // (C, T) or C*T flat with C given by rows
Eigen::MatrixXd tensor_features(const Tensor& t, int64_t C);

}  // namespace sb::model
