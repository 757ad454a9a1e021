// The foot-contact fix of SPEC §9 (GANimator's method) applied to an exported motion: pin each contact
// run of each contact joint to its mean position, blend the frames next to the runs towards the pins with
// alpha(u) = 2u^3 - 3u^2 + 1, then IK by Adam over the 6D rotations and the per-frame root differences so
// that the FK of all joints meets those targets. Checked by tests/model/test_foot_fix.cpp (the blend
// weights on a hand-made contact pattern, a synthetic sliding foot, a real clip).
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
};

struct ContactFixReport {
  int joint = -1;           // kept-joint index of the contact
  std::string name;         // its name
  int runs = 0;             // maximal contact runs pinned
  int contact_frames = 0;   // frames with contact > 0.5
  // Slide: the largest distance, over the runs, of the foot from its own mean position within the run
  // (metres) — 0 for a foot that stands still, whatever the spot; before = input, after = fixed motion.
  double slide_before = 0, slide_after = 0;
  // The largest frame-to-frame step of the foot between two contact frames of one run (metres / frame).
  double step_before = 0, step_after = 0;
};

struct FootFixReport {
  std::vector<ContactFixReport> contacts;  // in the skeleton's contact order
  int iterations = 0;                      // Adam steps taken (0 when nothing was in contact)
  double loss_first = 0, loss_last = 0;    // IK loss at the first and the last step
};

struct FootFixResult {
  io::Motion motion;  // same skeleton, frames and frame time as the input
  FootFixReport report;
};

// The whole fix. contacts: n_c x T, channel 0 of each contact entity (not thresholded; > 0.5 is contact),
// row c belonging to joint sk.contacts[c]. A motion with no contact frame at all is returned unchanged
// (there is nothing to pin, and the IK's regularisers alone would only perturb it).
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

// Differentiable FK for the IK: 6D rotations (T, J, 6) (rows layout; the root's is global) and root
// positions (T, 3) -> world positions (T, J, 3), the recursion of io/fk.h (G_i = G_p R_i,
// p_i = p_p + G_p o_i) vectorised over frames. offsets: (J, 3), the skeleton's (the root's is ignored).
Tensor fk_from_6d(const Tensor& r6, const Tensor& root, const std::vector<int>& parents, const Tensor& offsets);

}  // namespace sb::model
