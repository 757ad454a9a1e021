// The model file: two runs with one seed give identical bytes; an interrupted run resumed from its
// checkpoint reaches the same bytes as an uninterrupted one; load_model restores what inference needs
// (reconstruction equals the trainer's); damaged files fail with a message, never a crash.
#include <fstream>
#include <random>

#include "io/atomic_file.h"
#include "model/file/model_file.h"
#include "model/infer/sampler.h"
#include "support/data.h"
#include "support/matchers.h"
#include "support/temp_dir.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

namespace {

Options small_options() {
  Options o = Options::preset("quick");
  o.set("iterations", "2");
  o.set("stages", "2");
  o.set("group_size", "1");
  o.set("critic_steps", "2");
  return o;
}

std::vector<MotionData> clips(const std::string& dir, const Options& o) {
  return load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:40"),
                                sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh@0:36")},
                               o, false);
}

std::string temp_path(const std::string& name) { return test::temp_dir() + "/" + name; }

std::vector<uint8_t> bytes(const std::string& p) { return io::read_file_bytes(p); }

}  // namespace

TEST_CASE("model file: same seed gives the same bytes, and resume equals an uninterrupted run", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = small_options();
  const std::string a = temp_path("a.skb"), b = temp_path("b.skb"), c = temp_path("c.skb");
  {
    Trainer t(clips(dir, o), o);
    t.train({}, {}, {});
    save_model(a, t);
  }
  {
    Trainer t(clips(dir, o), o);
    t.train({}, {}, {});
    save_model(b, t);
  }
  CHECK(bytes(a) == bytes(b));
  {
    Trainer t(clips(dir, o), o);
    int n = 0;
    t.train({}, {}, [&] { return ++n == 4; });  // stop mid-way: group 1, after its first iteration
    CHECK(t.state().group == 1);
    CHECK(t.state().iteration == 1);
    save_model(c, t);
  }
  {
    Trainer t(clips(dir, model_options(c)), model_options(c));
    restore_trainer(t, c);
    t.train({}, {}, {});
    save_model(c, t);
  }
  CHECK(bytes(a) == bytes(c));
  // Inference view: the stored reconstruction path equals the trainer's.
  Model m = load_model(a);
  CHECK(m.K() == 2);
  CHECK(m.names() == std::vector<std::string>{"normal", "proud"});
  CHECK(m.state.finished);
  SampleResult r = reconstruct(m, 1);
  CHECK(r.features.cols() == 36);
  Trainer t(clips(dir, o), o);
  restore_trainer(t, a);
  auto rec = t.reconstruct();
  Eigen::MatrixXd tr = tensor_features(rec[1]);
  CHECK((r.features - tr).cwiseAbs().maxCoeff() < 1e-6);
}

TEST_CASE("model file: truncated, corrupted and foreign files give errors", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = small_options();
  o.set("iterations", "1");
  const std::string a = temp_path("a.skb");
  Trainer t(clips(dir, o), o);
  save_model(a, t);
  std::vector<uint8_t> good = bytes(a);
  std::mt19937 gen(7);
  const std::string p = temp_path("bad.skb");
  for (int i = 0; i < 40; ++i) {
    std::vector<uint8_t> bad = good;
    if (i % 2 == 0) {
      bad.resize(std::uniform_int_distribution<size_t>(0, good.size() - 1)(gen));
    } else {
      bad[std::uniform_int_distribution<size_t>(0, good.size() - 1)(gen)] ^= 0x5a;
    }
    io::write_file_atomic(p, bad);
    CHECK_THROWS_AS(load_model(p), sb::Error);
  }
  io::write_file_atomic(p, std::string("HIERARCHY\nROOT Hips\n"));
  CHECK_THROWS_WITH(load_model(p), Catch::Contains(p));
}

TEST_CASE("model file: the ganimator preset (sequential steps, fake pools) trains and resumes bit-exactly",
          "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("ganimator");
  o.set("iterations", "3");
  o.set("stages", "2");
  o.set("group_size", "2");
  o.set("critic_steps", "2");
  o.set("pool_size", "2");  // fills after one iteration, then swaps
  const std::string a = temp_path("a.skb"), c = temp_path("c.skb");
  {
    Trainer t(clips(dir, o), o);
    t.train({}, {}, {});
    save_model(a, t);
  }
  {
    Trainer t(clips(dir, o), o);
    int n = 0;
    t.train({}, {}, [&] { return ++n == 2; });
    save_model(c, t);
    Trainer r(clips(dir, o), o);
    restore_trainer(r, c);
    r.train({}, {}, {});
    save_model(c, r);
  }
  CHECK(bytes(a) == bytes(c));
}
