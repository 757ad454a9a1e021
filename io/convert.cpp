// convert_streamed (io/convert.h). Each block carries the frame before it: its FK gives the block's first
// contact label, its root the first velocity, and its decoded root is where the integration resumes,
// so every frame sees the same numbers as in one pass over the whole motion.
#include "io/convert.h"

#include <algorithm>

#include "base/check.h"
#include "io/contacts.h"
#include "io/features.h"

namespace sb::io {

BvhData convert_streamed(const StreamedClip& c, const ExportOptions& opt, const std::string& path,
                         const std::function<void(const std::string&)>& sink, int block) {
  const Skeleton& sk = c.clip.skeleton;
  const int T = c.frames();
  SB_CHECK(T >= 1, "[export] {}: motion has no frames or wrong size", path);
  // At least two frames a block: the first block's velocity dx_0 is dx_1 (io/features.h).
  block = std::max(block, 2);
  const BvhExporter ex(sk, c.clip.rig, opt, c.frame_time(), T, path);
  const BvhData& head = ex.header();
  const int nch = head.skeleton.num_channels;
  sink(format_bvh_header(head));
  Eigen::Vector2d resume(0, 0);  // decoded (x, z) of the frame before the block
  std::vector<double> values;
  std::string text;
  for (int t0 = 0; t0 < T; t0 += block) {
    const int n = std::min(block, T - t0), ext = t0 > 0 ? 1 : 0;
    Motion m = c.motion(t0 - ext, n + ext);
    const Eigen::Vector2d begin = ext ? resume : begin_position(m);
    Eigen::MatrixXd F = encode_features(sk, m, contact_labels(sk, m));
    m = Motion{};
    const DecodedMotion d = decode_features(sk, F, begin, c.frame_time());
    F = Eigen::MatrixXd();
    const Eigen::Vector3d& last = d.motion.root_positions.back();
    resume = Eigen::Vector2d(last.x(), last.z());
    values.resize(static_cast<size_t>(n) * nch);
    ex.frames(d.motion, ext, n, t0, values.data());
    text.clear();
    format_bvh_frames(text, values.data(), n, nch);
    sink(text);
  }
  return head;
}

}  // namespace sb::io
