// The trainer on real clips: per-motion ragged batching (Xia normal + proud at their own lengths),
// a tiny stage overfitting the reconstruction, determinism of two runs, the GP paths agreeing.
#include "model/train/trainer.h"
#include "support/data.h"
#include "support/matchers.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

namespace {

Options tiny_options(int64_t iterations) {
  Options o = Options::preset("quick");
  o.set("iterations", std::to_string(iterations));
  return o;
}

std::vector<MotionData> xia(const std::string& dir, const Options& o) {
  return load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh"),
                                sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh")},
                               o, false);
}

}  // namespace

TEST_CASE("trainer: per-motion batching keeps each motion's own pyramid, amplitudes and z*", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = tiny_options(1);
  Trainer tr(xia(dir, o), o);
  const auto& p = tr.pyramid();
  REQUIRE(p.K == 2);
  CHECK(tr.motions()[0].frames() == 90);
  CHECK(tr.motions()[1].frames() == 82);
  CHECK(p.lengths.back()[0] == 90);
  CHECK(p.lengths.back()[1] == 82);
  CHECK(p.lengths[0][0] != p.lengths[0][1]);
  CHECK(tr.zstar()[0].size(1) == p.lengths[0][0]);
  CHECK(tr.zstar()[1].size(1) == p.lengths[0][1]);
  CHECK(p.amplitude[0][0] != p.amplitude[0][1]);
  StepLosses l = tr.iterate();
  CHECK(l.finite());
  auto rec = tr.reconstruct();
  REQUIRE(rec.size() == 2);
  CHECK(rec[0].shape() == Shape{p.C, 90});
  CHECK(rec[1].shape() == Shape{p.C, 82});
}
