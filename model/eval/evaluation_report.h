// One evaluation of SPEC §10 (docs/evaluation.md): generated outputs of one length scored against the
// source clips they play, part by part (a part is a run of output frames that plays one clip with weight
// 1, so no window straddles two motions), plus the kinematic metrics around each switch (or the blending
// code's centre window when there is none) and foot skating. Samples are added one at a time and pooled;
// several evaluations (the variations of each motion) merge into one report. The report is written as the
// JSON of docs/evaluation.md and as a table. Checked by tests/model/test_evaluation.cpp and, end to end,
// tests/tools/test_cli_eval.cpp.
#pragma once
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "io/fk.h"
#include "io/json.h"
#include "io/motion.h"
#include "model/eval/kinematic_metrics.h"
#include "model/eval/patch_metrics.h"
#include "model/eval/pose_distance.h"
#include "model/infer/idmap.h"

namespace sb::model {

// A ground-truth clip: its features (C x T, contact blocks holding its labels) and skeleton.
struct EvalSource {
  std::string name;
  io::Skeleton skeleton;
  io::Motion motion;
  Eigen::MatrixXd features;
};

// Output frames [start, start + frames) scored against sources[source].
struct EvalPart {
  int source = 0;
  int64_t start = 0, frames = 0;
};

struct EvalSwitch {
  double at = 0;           // b
  int from = -1, to = -1;  // source indices (-1: the centre window of a motion without a switch)
};

struct EvalPlan {
  io::Skeleton skeleton;  // the outputs' skeleton (FK, contacts, L2 joints)
  int64_t frames = 0;     // every output's length
  double frame_time = 1.0 / 30.0;
  std::vector<EvalPart> parts;
  std::vector<EvalSwitch> switches;  // empty: one centre window
  L2Joints l2_rule = L2Joints::blend_code;
  bool orthonormalise = false;
};

// Parts and switches of an id map: maximal runs of frames where one motion has weight 1, and the map's
// switches. `sources[k]` is the source of motion k.
void plan_from_map(EvalPlan& plan, const IdMap& map);

// One generated output: features (C x T; the contact blocks are its labels) and the decoded motion.
struct EvalOutput {
  Eigen::MatrixXd features;
  io::Motion motion;
};

// Pooled sums of one evaluation (or of several merged ones).
struct EvalAccum {
  struct Part {
    std::string source;
    int64_t start = 0, frames = 0;
    WindowCount gt2gen, gen2gt;
    double local_sum = 0;
    int64_t local_windows = 0;
    double dp_sum = 0;  // sum over samples of G(L)
    int64_t dp_frames = 0, dp_infeasible = 0;
    // Nearest-pose distances (model/eval/pose_distance.h, body heights) summed over the part's frames and
    // samples: to the clip the part plays, and to the nearest of the other clips (none: not counted);
    // pose coverage: the part's clip frames with a part frame within kPoseCoverageThreshold.
    double pose_own_sum = 0, pose_other_sum = 0;
    int64_t pose_frames = 0, pose_other_frames = 0;
    WindowCount pose_coverage;
    // Pace: the root's horizontal path (metres) summed over the part's frame steps and samples, and the
    // clip's mean path per frame step (the speed the part would keep if it travelled as its clip does).
    double path_sum = 0, source_step = 0;
    int64_t path_steps = 0;
  };
  struct Window {
    EvalSwitch sw;
    std::string from, to;
    FrameWindow velocity, acceleration, jerk;
    double velocity_value = 0, acceleration_value = 0, jerk_sum = 0;
  };
  std::vector<Part> parts;
  std::vector<Window> windows;
  std::vector<std::string> l2_joint_names;
  std::vector<double> joint_velocity_sum, joint_acceleration_sum;  // per L2 joint, over frames and samples
  int64_t joint_velocity_frames = 0, joint_acceleration_frames = 0;
  std::vector<std::string> contact_names;
  std::vector<SkateSum> skate_output, skate_source;
  std::vector<double> source_jerk;  // every third difference of the involved sources (for the 99th percentile)
  int64_t samples = 0;
  // The mean curves of the first evaluation (for the plot): L2 joints x (T - 1) and x (T - 2).
  Eigen::MatrixXd plot_velocity, plot_acceleration;
  std::vector<EvalSwitch> plot_switches;
  std::vector<FrameWindow> plot_windows;
  double frame_time = 1.0 / 30.0;

  void merge(const EvalAccum& o);
};

class Evaluator {
 public:
  Evaluator(EvalPlan plan, const std::vector<EvalSource>& sources);
  // A batch of outputs (their patch metrics run in parallel); batches add up to the same sums in any split.
  void add(const std::vector<EvalOutput>& outs);
  // The pooled sums (the per-window means over samples are taken here).
  EvalAccum finish() const;

 private:
  EvalPlan plan_;
  const std::vector<EvalSource>& sources_;
  std::vector<Eigen::MatrixXd> gt_;     // eval features per source
  std::vector<Eigen::MatrixXd> poses_;  // pose frames per source (model/eval/pose_distance.h)
  std::vector<int> l2_;
  EvalAccum acc_;
  Eigen::MatrixXd vel_sum_, acc_sum_;  // summed curves over samples
};

// What the JSON records besides the metrics.
struct EvalHeader {
  std::string model, preset, map;  // empty: null
  int64_t samples = 0;
  uint64_t seed = 0;
  std::vector<std::pair<std::string, double>> reconstruction_error;  // per motion (empty: null)
  // Foot skating (m/s over the contact joints' labelled frames) of each motion's z* reconstruction against
  // its own contact channel, beside the clip's against its labels: how well the model can plant a foot
  // at all, before any sampling noise (empty: null; NaN: no labelled frame).
  struct RecSkating {
    std::string motion;
    double output = 0, source = 0;
  };
  std::vector<RecSkating> reconstruction_skating;
  double seconds = 0;
};

io::json::Value report_json(const EvalAccum& a, const EvalHeader& h);
// The contact labels a feature matrix carries (channel 0 of each contact block), n_c x T.
Eigen::MatrixXd contact_label_rows(const io::Skeleton& sk, const Eigen::MatrixXd& features);
// Foot skating of `motion` (on `sk`) against the labels `features` carry, over all its contacts together.
double feature_skating(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& features);
// The root's mean horizontal step (metres per frame) over frames [begin, end) of `m`: how fast it travels,
// turns and detours included (0 for fewer than two frames).
double mean_root_step(const io::Motion& m, int64_t begin, int64_t end);
// A readable table of the headline numbers.
std::string report_table(const EvalAccum& a, const EvalHeader& h);

}  // namespace sb::model
