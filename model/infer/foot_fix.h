// The foot-contact fix applied to an exported motion, two methods (`foot_fix = robust | ganimator`):
// - robust (the default, model/infer/foot_fix_robust.cpp): pins only contacts the kinematics agree with (the
//   generator's label AND a slow foot, with hysteresis; short runs dropped), moves each pinned foot by a
//   displacement that eases in and out with a continuous velocity over a window sized to the displacement,
//   keeps every target within the leg's reach, solves a damped least-squares IK on the leg chains only
//   (root and the rest of the body unchanged), and leaves raw every pinned run whose neighbourhood ends up
//   with more jerk or a further pose than the raw motion's beyond a stated margin, so it cannot add a pop.
// - ganimator (SPEC §9, GANimator's method, for reproduction): pin each contact run of each contact joint
//   to its mean position, blend the frames next to the runs towards the pins with alpha(u) = 2u^3 - 3u^2 +
//   1, then IK by Adam over the 6D rotations and the per-frame root differences so that the FK of all
//   joints meets those targets.
// Checked by tests/model/test_foot_fix.cpp (GANimator's method: the blend weights on a hand-made contact
// pattern, the IK gradient against autograd, a synthetic sliding foot, a real clip) and
// tests/model/test_foot_fix_robust.cpp (contact gating, the eased displacement, leg chains, the IK, the
// final check on a mislabelled contact, real clips).
#pragma once
#include <Eigen/Dense>
#include <string>
#include <utility>
#include <vector>

#include "engine/tensor.h"
#include "io/fk.h"
#include "io/motion.h"
#include "model/config/option_defaults.h"

namespace sb::model {

enum class FootFixMethod { robust, ganimator };

// foot_fix's default method, read from the option table (the enum sits below the table's includes, so the
// table's value is taken from a default Settings at run time rather than named as a constant).
FootFixMethod default_foot_fix_method();

// The fields that are options (foot_fix, foot_fix_*) take the option table's defaults (model/config/option_list.h;
// Settings::foot_fix_options() fills them from a run's settings); the others are the method's constants.
struct FootFixOptions {
  FootFixMethod method = default_foot_fix_method();

  // ---- robust (lengths in metres, speeds in metres per frame at the motion's rate)
  // Step 0, the root glide (root_glide below): the root's horizontal path takes the opposite of the planted
  // feet's mean drift, smoothed by a Gaussian of glide_sigma frames; off leaves the root as generated.
  bool root_glide = option_default::foot_fix_glide;
  double glide_sigma = 3;
  // Pins hold the foot's horizontal position (x, z) and leave its height as generated, unless pin_vertical.
  // Holding the height too makes the ease after a pin keep the foot down while the raw foot lifts off (the
  // ease continues the pin's zero velocity): between two close stances it pressed the swinging foot up to
  // 16 cm into the floor on a Xia model, and the final check then rejected both pins. Skating is horizontal.
  bool pin_vertical = false;
  // A frame labelled in contact is pinnable only while the foot moves slower than gate x the skeleton's
  // contact threshold (the speed below which the training labels say contact); a pinned run starts and
  // ends at frames slower than enter x threshold (hysteresis) and lasts min_run frames. A foot that drifts
  // more than max_drift x threshold from where its run began is re-planted there (a new run).
  double gate = option_default::foot_fix_gate, enter = option_default::foot_fix_enter,
         max_drift = option_default::foot_fix_max_drift;
  int min_run = option_default::foot_fix_min_run;
  // The displacement that moves a foot onto its pin eases in before the run and out after it over a window
  // sized so that it adds at most about ease_speed x threshold of foot speed and ease_jerk x threshold
  // (per frame^2) of jerk, within [min_window, max_window]; a re-planted foot glides as long between pins.
  double ease_speed = 0.5, ease_jerk = 0.1;
  int min_window = 4, max_window = option_default::foot_fix_max_window;
  // Targets stay within reach x the chain's straight length from the top of the leg chain.
  double reach = 0.98;
  // The final check, per pinned run over its eased neighbourhood: the run is dropped (its stretch left raw)
  // when the fixed leg's peak jerk there exceeds both (1 + jerk_rel) x the raw leg's there + jerk_abs
  // (m/frame^3) and the raw leg's own 99th percentile over the whole motion (the fix may smooth a foot
  // into a stop, but never beyond the jerk the motion already has), or when the mean pose distance to the
  // raw frames exceeds pose_margin body heights.
  double jerk_rel = 0.1, jerk_abs = 0.001, pose_margin = 0.01;
  // A jerk the check always allows (m/frame^3): half the training clips' own 99th percentile when the fix
  // runs on a model's output (api/output.cpp), so a pin may stop a foot as sharply as the clips' own feet
  // stop, never more; 0 for a motion with no clips to compare with.
  double jerk_floor = 0;

  // ---- ganimator
  int iterations = option_default::foot_fix_iters;  // Adam steps of the IK (SPEC §9)
  double lr = option_default::foot_fix_lr;          // Adam learning rate (betas 0.9 / 0.999, eps 1e-8)
  int window = option_default::foot_fix_window;     // L: frames on each side of a run blended towards its pin
  // Metres per length unit of the IK's positions. The reference ran on BVH file units (centimetres on the
  // Mixamo data it was tuned on), and its lr 1e-3 and rotation weight 0.1 assume that scale: in metres
  // the root's Adam steps are 100x coarser relative to the motion and the rotation prior 10^4x stronger
  // relative to the positions, which leaves the slides mostly in place (and can even grow them: measured
  // on Xia and Mixamo clips). The default, centimetres, is the scale the reference's numbers were chosen
  // for; 1.0 runs in metres.
  double unit = 0.01;
};

struct ContactFixReport {
  int joint = -1;          // kept-joint index of the contact
  std::string name;        // its name
  int runs = 0;            // contact runs pinned (robust: after the gate and the final check)
  int contact_frames = 0;  // frames labelled in contact (> 0.5)
  int pinned_frames = 0;   // frames pinned (ganimator: = contact_frames)
  int dropped_runs = 0;    // robust: labelled runs not pinned (too fast, too short)
  int reverted_runs = 0;   // robust: pinned runs the final check left raw
  // Slide: the largest distance, over the pinned runs, of the foot from its own mean position within the
  // run (metres) — 0 for a foot that stands still, whatever the spot; before = input, after = fixed motion.
  // robust: horizontal distances unless FootFixOptions::pin_vertical (what its pins hold).
  double slide_before = 0, slide_after = 0;
  // The largest frame-to-frame step of the foot between two frames of one pinned run (metres / frame).
  double step_before = 0, step_after = 0;
};

struct FootFixReport {
  std::string method;                      // "robust" | "ganimator"
  std::vector<ContactFixReport> contacts;  // in the skeleton's contact order
  int iterations = 0;                      // ganimator: Adam steps taken (0 when nothing was in contact)
  double loss_first = 0, loss_last = 0;    // ganimator: IK loss at the first and the last step (IK units^2)
  // robust: the frames whose pose changed, the largest target error left by the IK (metres; 0 when all
  // reached) and the checks' largest peak-jerk increase (m/frame^3) and pose change (body heights) kept.
  int changed_frames = 0;
  double residual_max = 0, jerk_added_max = 0, pose_change_max = 0;
  // robust: whether the root glide ran, the largest horizontal shift of the root it made (metres) and its
  // largest change of the root's step (metres / frame).
  bool root_glide = false;
  double root_shift_max = 0, root_speed_change_max = 0;
};

struct FootFixResult {
  io::Motion motion;  // same skeleton, frames and frame time as the input
  FootFixReport report;
};

// The whole fix, by opt.method. contacts: n_c x T, channel 0 of each contact entity (not thresholded;
// > 0.5 is contact), row c belonging to joint sk.contacts[c] (two rows naming one joint: the later row's
// targets win). A motion with no contact frame at all is returned unchanged (there is nothing to pin, and
// the IK's regularisers alone would only perturb it).
FootFixResult fix_foot_contacts(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& contacts,
                                const FootFixOptions& opt = {});
// Checks shared by both methods: a tree in index order (FK and its adjoint walk the parents; a model
// file's skeleton is checked when loaded, this keeps the fix safe on any skeleton it is handed), contact
// rows that name joints, and a finite contact signal of the motion's length.
void check_foot_fix_input(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& contacts);
FootFixResult fix_foot_contacts_robust(const io::Skeleton& sk, const io::Motion& motion,
                                       const Eigen::MatrixXd& contacts, const FootFixOptions& opt);
FootFixResult fix_foot_contacts_ganimator(const io::Skeleton& sk, const io::Motion& motion,
                                          const Eigen::MatrixXd& contacts, const FootFixOptions& opt);

// ---- the robust method's pieces, exposed for tests (model/infer/foot_fix_robust.cpp) ------------------------

// The frames of one contact that the robust fix pins: labels > 0.5 and speed |p_t - p_{t-1}| < gate x
// threshold (speed[0] = speed[1]), runs trimmed to start and end at frames slower than enter x threshold,
// cut where the foot leaves max_drift x threshold around the run's first frame (the next run starts
// min_window frames later), runs shorter than min_run dropped. positions: T x 3, the contact joint's.
// dropped counts the labelled runs left without any pinned frame.
std::vector<bool> pinnable_frames(const std::vector<bool>& labelled, const Eigen::MatrixXd& positions, double threshold,
                                  const FootFixOptions& opt, int* dropped = nullptr);

// Frames an ease of `distance` metres needs (see FootFixOptions::ease_speed, ease_jerk).
int ease_frames(double distance, double threshold, const FootFixOptions& opt);

// The displacement field of one coordinate: value[t] where fixed[t], elsewhere the minimiser of the sum
// of squared third differences over the whole sequence (a discrete quintic spline: continuous in velocity
// and acceleration at the fixed frames, so the ease adds as little jerk as it can). Frames to be held at
// zero are passed as fixed with value 0.
std::vector<double> smooth_fill(const std::vector<double>& value, const std::vector<bool>& fixed);

// Step 0 of the robust fix: horizontal root offsets that cancel the drift of the feet the generator labels
// planted. step[t] (t >= 1) is minus the Gaussian-smoothed (opt.glide_sigma frames) mean horizontal step
// p_t - p_{t-1} of the contacts labelled at t - 1 and t and slower than opt.gate x threshold, each weighted
// 1 / (contacts of its leg), faded to zero where fewer than half the window's frames have such a foot;
// offset[t] = sum of step[1..t] (offset[0] = 0: the motion starts where it did). y components are 0.
struct RootGlide {
  std::vector<Eigen::Vector3d> step, offset;
  double shift_max = 0, speed_change_max = 0;
};
RootGlide root_glide(const io::Skeleton& sk, const io::FkResult& fk, const Eigen::MatrixXd& contacts,
                     const FootFixOptions& opt);

// The leg chains: each contact's nearest ancestors, at most three (hip, knee, ankle), stopping before the
// root and before any joint with two or more children; contacts whose chains share a joint are one leg.
struct LegChain {
  std::vector<int> contacts;  // contact rows (indices into sk.contacts)
  std::vector<int> joints;    // the joints the IK may turn, ascending
  int top = -1;               // the highest of them: its position is never moved by the leg's IK
};
std::vector<LegChain> leg_chains(const io::Skeleton& sk);

// ---- GANimator's method's pieces, exposed for tests ------------------------------------------------

// alpha(u) = 2u^3 - 3u^2 + 1 (1 at u = 0, 0 at u = 1, flat at both ends).
double blend_alpha(double u);

// Maximal runs [first, last] of true entries.
std::vector<std::pair<int, int>> contact_runs(const std::vector<bool>& contact);

// Step 2's target of one frame as a combination of its own position and the pinned positions of the
// nearest contact frames on each side within the window: target = self * p_s + left * pin_l + right * pin_r.
// Contact frames have left = 1 (l = s); frames with no contact within the window have self = 1.
struct BlendWeight {
  int l = -1, r = -1;  // nearest contact frame on the left / right within the window (-1: none)
  double self = 1, left = 0, right = 0;
};
std::vector<BlendWeight> blend_weights(const std::vector<bool>& contact, int window);

// Steps 1-2 for one joint: positions (T x 3) -> targets (T x 3), each run pinned to its mean position and
// the frames near the runs blended towards the pins.
Eigen::MatrixXd contact_targets(const Eigen::MatrixXd& positions, const std::vector<bool>& contact, int window);

// The slide measures of ContactFixReport for one joint's positions (T x 3): {slide, step}.
std::pair<double, double> contact_slide(const Eigen::MatrixXd& positions, const std::vector<bool>& contact);

// Differentiable FK for the IK: per-joint 6D rotations r6[j] (T, 6) (rows layout; the root's is global)
// and root positions (T, 3) -> world positions (J, T, 3), joint-major, by the recursion of io/fk.h
// (G_i = G_p R_i, p_i = p_p + G_p o_i) vectorised over frames. One tensor per joint, because slicing
// joints out of one (T, J, 6) tensor would make every slice's backward a full-size scatter (O(J^2 T)).
// offsets: (J, 3), the skeleton's (the root's is ignored).
Tensor fk_from_6d(const std::vector<Tensor>& r6, const Tensor& root, const std::vector<int>& parents,
                  const Tensor& offsets);

// Step 4's problem in IK length units, frame-major: r6_init and the parameters r6 are (T, J, 6) (rows
// layout), targets (T, J, 3), the root differences d (T, 3) and quirk (T, 3) = the initial ABSOLUTE root
// positions (see the loss). offsets: the skeleton's, the root's ignored.
struct IkProblem {
  int frames = 0;
  std::vector<int> parents;
  std::vector<Eigen::Vector3d> offsets;
  std::vector<double> r6_init, targets, quirk;
};

// loss = MSE(FK(r6, cumsum d), targets) + 0.1 MSE(r6, r6_init) + 0.01 MSE(d, quirk), and its gradient
// into g_r6 (T, J, 6) and g_d (T, 3), by a hand-written adjoint of the decoding and the FK: plain double
// and no graph, because the engine-op version costs ~10 ms a step at T = 1000 (500 steps: seconds).
double ik_loss_and_gradient(const IkProblem& p, const double* r6, const double* d, double* g_r6, double* g_d);

// The same loss from engine ops (fk_from_6d), differentiable by autograd: the oracle of the adjoint.
Tensor ik_loss_autograd(const IkProblem& p, const Tensor& r6, const Tensor& d);

}  // namespace sb::model
