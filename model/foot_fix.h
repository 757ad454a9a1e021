// The foot-contact fix of SPEC §9 (GANimator's method) applied to an exported motion: pin each contact
// run of each contact joint to its mean position, blend the frames next to the runs towards the pins with
// alpha(u) = 2u^3 - 3u^2 + 1, then IK by Adam over the 6D rotations and the per-frame root differences so
// that the FK of all joints meets those targets. Checked by tests/model/test_foot_fix.cpp (the blend
// weights on a hand-made contact pattern, the IK gradient against autograd, a synthetic sliding foot, a
// real clip).
#pragma once
#include <Eigen/Dense>
#include <string>
#include <utility>
#include <vector>

#include "engine/tensor.h"
#include "io/motion.h"

namespace sb::model {

struct FootFixOptions {
  int iterations = 500;  // Adam steps of the IK (SPEC §9: 500)
  double lr = 1e-3;      // Adam learning rate (betas 0.9 / 0.999, eps 1e-8)
  int window = 5;        // L: frames on each side of a run blended towards its pin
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
  int runs = 0;            // maximal contact runs pinned
  int contact_frames = 0;  // frames with contact > 0.5
  // Slide: the largest distance, over the runs, of the foot from its own mean position within the run
  // (metres) — 0 for a foot that stands still, whatever the spot; before = input, after = fixed motion.
  double slide_before = 0, slide_after = 0;
  // The largest frame-to-frame step of the foot between two contact frames of one run (metres / frame).
  double step_before = 0, step_after = 0;
};

struct FootFixReport {
  std::vector<ContactFixReport> contacts;  // in the skeleton's contact order
  int iterations = 0;                      // Adam steps taken (0 when nothing was in contact)
  double loss_first = 0, loss_last = 0;    // IK loss at the first and the last step (in IK units^2)
};

struct FootFixResult {
  io::Motion motion;  // same skeleton, frames and frame time as the input
  FootFixReport report;
};

// The whole fix. contacts: n_c x T, channel 0 of each contact entity (not thresholded; > 0.5 is contact),
// row c belonging to joint sk.contacts[c] (two rows naming one joint: the later row's targets win). A
// motion with no contact frame at all is returned unchanged (there is nothing to pin, and the IK's
// regularisers alone would only perturb it).
FootFixResult fix_foot_contacts(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& contacts,
                                const FootFixOptions& opt = {});

// ---- the pieces, exposed for tests ------------------------------------------------------------------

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
