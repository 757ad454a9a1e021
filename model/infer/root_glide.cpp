// The robust foot fix's first step (model/infer/foot_fix.h, docs/foot-fix.md): the root's horizontal path
// adjusted so that the feet the generator labels planted stop gliding. A generated stance foot typically
// drifts at a steady 10-15 mm per frame because the root's velocity and the legs' stride disagree; pinning
// such a foot with the leg's IK would pull it up to ~12 cm from where the leg put it (and the final check
// then rejects the pin), while moving the root by the opposite of the drift leaves every root-relative
// pose exactly as it was. The correction is smoothed over a few frames, so the root's velocity changes
// gently and adds almost no jerk. Checked by tests/model/test_foot_fix_robust.cpp.
#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "model/infer/foot_fix.h"

namespace sb::model {

RootGlide root_glide(const io::Skeleton& sk, const io::FkResult& fk, const Eigen::MatrixXd& contacts,
                     const FootFixOptions& opt) {
  const int nc = sk.num_contacts(), T = fk.frames;
  SB_CHECK(contacts.rows() == nc && contacts.cols() == T, "[foot_fix] root glide: contacts are {}x{}, expected {}x{}",
           contacts.rows(), contacts.cols(), nc, T);
  SB_CHECK(std::isfinite(opt.glide_sigma) && opt.glide_sigma > 0,
           "[foot_fix] expected a root-glide smoothing > 0 frames, got {}", opt.glide_sigma);
  RootGlide g;
  g.step.assign(T, Eigen::Vector3d::Zero());
  g.offset.assign(T, Eigen::Vector3d::Zero());
  if (T < 2 || nc == 0) return g;
  // Each contact counts 1 / (contacts of its leg), so a leg with a heel and a toe weighs as one foot.
  std::vector<double> share(nc, 1.0);
  for (const LegChain& leg : leg_chains(sk))
    for (int c : leg.contacts) share[c] = 1.0 / static_cast<double>(leg.contacts.size());
  const double gate = opt.gate * sk.contact_threshold;
  // Per frame t >= 1: the weighted mean of the planted feet's horizontal steps p_t - p_{t-1}. A foot counts
  // when labelled in contact at both frames and slower than the pin gate (a swinging foot mislabelled as
  // planted must not drag the body).
  std::vector<Eigen::Vector2d> drift(T, Eigen::Vector2d::Zero());
  std::vector<double> weight(T, 0.0);
  for (int t = 1; t < T; ++t)
    for (int c = 0; c < nc; ++c) {
      if (!(contacts(c, t) > 0.5 && contacts(c, t - 1) > 0.5)) continue;
      const int j = sk.contacts[c];
      const Eigen::Vector3d d = fk.pos(t, j) - fk.pos(t - 1, j);
      if (!(d.norm() < gate)) continue;
      drift[t] += share[c] * Eigen::Vector2d(d.x(), d.z());
      weight[t] += share[c];
    }
  // Gaussian-weighted mean of the drift around each frame, faded out smoothly where fewer than half of the
  // window's frames have a planted foot (a jump or a spin keeps its own path).
  const double sigma = opt.glide_sigma;
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> kernel(2 * radius + 1);
  double kernel_sum = 0;
  for (int k = -radius; k <= radius; ++k) kernel_sum += kernel[k + radius] = std::exp(-0.5 * (k / sigma) * (k / sigma));
  for (int t = 1; t < T; ++t) {
    Eigen::Vector2d num = Eigen::Vector2d::Zero();
    double den = 0;
    for (int k = -radius; k <= radius; ++k) {
      const int s = t + k;
      if (s < 1 || s >= T) continue;
      num += kernel[k + radius] * drift[s];
      den += kernel[k + radius] * weight[s];
    }
    if (!(den > 0)) continue;
    const double x = std::min(1.0, den / (0.5 * kernel_sum));
    const double fade = x * x * (3 - 2 * x);
    const Eigen::Vector2d v = -fade * num / den;
    g.step[t] = Eigen::Vector3d(v.x(), 0.0, v.y());
  }
  for (int t = 1; t < T; ++t) {
    g.offset[t] = g.offset[t - 1] + g.step[t];
    g.shift_max = std::max(g.shift_max, g.offset[t].norm());
    g.speed_change_max = std::max(g.speed_change_max, g.step[t].norm());
  }
  return g;
}

}  // namespace sb::model
