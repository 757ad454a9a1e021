// `skelblend eval` and `skelblend crossfade` end to end on real clips: a tiny model (--iters 2) scored
// as variations and as a blend (every key of docs/evaluation.md, the plot well formed, the same seed gives
// the same metrics); a crossfade scored with --motion/--against; bad inputs (a map naming an unknown
// motion, no --json, sources of another skeleton, crossfade of two skeletons).
#include <cmath>

#include "io/atomic_file.h"
#include "io/json.h"
#include "support/cli.h"
#include "support/data.h"

using sb::test::run_cli;
namespace json = sb::io::json;

namespace {
size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}
}  // namespace

TEST_CASE("cli eval: a tiny model, variations and a blend", "[tools][slow]") {
  SB_REQUIRE_DATA(dir);
  const std::string d = sb::test::temp_dir(), model = d + "/m.skb";
  const std::string clips = dir + "/ganimator/Xia/normal.bvh@0:40 " + dir + "/ganimator/Xia/proud.bvh@0:36";
  auto r = run_cli("train " + clips + " -o " + model +
                   " --preset quick --iters 2 --set stages=3 --set critic_steps=1 --quiet");
  REQUIRE(r.rc == 0);
  r = run_cli("eval " + model + " --samples 3 --json " + d + "/v.json --plot " + d + "/v.svg");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("coverage gt2gen") && Catch::Contains("reconstruction x1e5 normal"));
  const json::Value v = json::parse(sb::test::slurp(d + "/v.json"));
  for (const char* k : {"coverage_gt2gen", "coverage_gen2gt", "global_diversity", "local_diversity",
                        "reconstruction_error", "l2_velocity", "l2_acceleration", "peak_jerk", "foot_skating",
                        "samples", "seed", "map", "preset", "model", "seconds"})
    CHECK(v.find(k) != nullptr);
  CHECK(v.at("samples").as_int() == 3);
  CHECK(v.at("map").is_null());
  CHECK(v.at("preset").as_string() == "quick");
  CHECK(v.at("reconstruction_error").at("proud").as_number() >= 0);
  // The reconstruction's skating beside the clip's: the clip's is its own labels' (a few cm/s on Xia).
  for (const char* k : {"normal", "proud"}) {
    const json::Value& rs = v.at("reconstruction_skating").at(k);
    INFO(k);
    CHECK(rs.at("source").as_number() > 0.005);
    CHECK(rs.at("source").as_number() < 0.1);
    if (!rs.at("output").is_null()) {
      CHECK(rs.at("output").as_number() >= 0);
      CHECK(std::abs(rs.at("ratio").as_number() - rs.at("output").as_number() / rs.at("source").as_number()) < 1e-9);
    }
  }
  CHECK_THAT(r.out, Catch::Contains("reconstruction skating normal"));
  CHECK(v.at("l2_velocity").at("switches").size() == 2);  // one centre window per motion
  CHECK(v.at("parts").size() == 2);
  CHECK(v.at("parts")[0].at("frames").as_int() == 80);  // 2·T_k frames
  CHECK(v.at("peak_jerk").at("source_p99").as_number() > 0);
  CHECK(v.at("foot_skating").at("joints").size() == 2);
  CHECK_NOTHROW(v.at("foot_skating").at("moving_share"));  // null where nothing is labelled
  CHECK_NOTHROW(v.at("foot_skating").at("joints")[0].at("moving_share"));
  CHECK(v.at("foot_skating").at("joints")[0].at("source_labelled_share").as_number() > 0);
  const std::string svg = sb::test::slurp(d + "/v.svg");
  CHECK(svg.rfind("<?xml", 0) == 0);
  CHECK(svg.find("</svg>") != std::string::npos);
  CHECK(count(svg, "<polyline") == 2 * 5);  // two panels x five L2 joints
  CHECK_THAT(svg, Catch::Contains("transition window") && Catch::Contains("time (s)"));

  r = run_cli("eval " + model + " --map normal:30,ramp:10,proud:30 --samples 2 --seed 5 --json " + d + "/b.json");
  REQUIRE(r.rc == 0);
  const json::Value b = json::parse(sb::test::slurp(d + "/b.json"));
  CHECK(b.at("map").as_string() == "0:30,ramp:10,1:30");
  CHECK(b.at("seed").as_int() == 5);
  REQUIRE(b.at("l2_velocity").at("switches").size() == 1);
  CHECK(b.at("l2_velocity").at("switches")[0].at("at").as_number() == 35.0);
  CHECK(b.at("l2_velocity").at("switches")[0].at("window")[0].as_int() == 19);  // c = 34: [19, 49)
  CHECK(b.at("parts")[1].at("source").as_string() == "proud");
  CHECK(b.at("parts")[1].at("start").as_int() == 40);
  // Same seed, same numbers (only the timing differs).
  r = run_cli("eval " + model + " --map normal:30,ramp:10,proud:30 --samples 2 --seed 5 --json " + d + "/b2.json");
  REQUIRE(r.rc == 0);
  json::Value b2 = json::parse(sb::test::slurp(d + "/b2.json"));
  CHECK(json::dump(b2.at("parts")) == json::dump(b.at("parts")));
  CHECK(json::dump(b2.at("l2_acceleration")) == json::dump(b.at("l2_acceleration")));
  CHECK(json::dump(b2.at("delivered")) == json::dump(b.at("delivered")));

  // The delivered output (foot-fixed as blend writes it) is scored beside the raw one, with the same keys;
  // the pose distances are in body heights, own and other per part, and pose coverage in percent.
  const json::Value& dv = b.at("delivered");
  REQUIRE(dv.is_object());
  for (const char* k : {"foot_fix", "coverage_gt2gen", "pose_distance", "pace", "l2_acceleration", "peak_jerk",
                        "foot_skating", "parts"})
    CHECK(dv.find(k) != nullptr);
  for (const json::Value* rep : {&b, &dv}) {
    const json::Value& pd = rep->at("pose_distance");
    CHECK(pd.at("own").as_number() >= 0);
    CHECK(pd.at("own").as_number() < 1);
    CHECK(pd.at("coverage").as_number() >= 0);
    CHECK(pd.at("coverage").as_number() <= 100);
    CHECK(pd.at("threshold").as_number() == 0.05);
    CHECK(rep->at("parts")[0].at("pose_other").as_number() >= 0);
    // The clips walk: a finite pace, each part's speed beside its clip's.
    CHECK(std::isfinite(rep->at("pace").as_number()));
    CHECK(rep->at("pace").as_number() > 0);
    CHECK(rep->at("parts")[0].at("source_root_speed").as_number() > 0);
  }
  CHECK_THAT(r.out, Catch::Contains("delivered (smoothed and foot-fixed") &&
                        Catch::Contains("pose distance own / other") && Catch::Contains("pace"));
  CHECK(dv.at("transition_smooth").as_bool());
  // With the fix and the smoothing off there is nothing to deliver but the raw output: "delivered" is null,
  // the rest equal. With the fix off alone, blend still smooths the switch: that is delivered.
  r = run_cli("eval " + model + " --map normal:30,ramp:10,proud:30 --samples 2 --seed 5 --foot-fix off --set " +
              "transition_smooth=false --json " + d + "/b3.json");
  REQUIRE(r.rc == 0);
  const json::Value b3 = json::parse(sb::test::slurp(d + "/b3.json"));
  CHECK(b3.at("delivered").is_null());
  CHECK(json::dump(b3.at("parts")) == json::dump(b.at("parts")));
  r = run_cli("eval " + model + " --map normal:30,ramp:10,proud:30 --samples 2 --seed 5 --foot-fix off --json " + d +
              "/b3s.json");
  REQUIRE(r.rc == 0);
  const json::Value b3s = json::parse(sb::test::slurp(d + "/b3s.json"));
  REQUIRE(!b3s.at("delivered").is_null());
  CHECK(b3s.at("delivered").at("foot_fix").as_string() == "off");
  CHECK(b3s.at("delivered").at("transition_smooth").as_bool());
  // --set reaches the fix as it reaches blend's; a name that is not an inference option is a usage error.
  r = run_cli("eval " + model + " --map normal:30,ramp:10,proud:30 --samples 1 --set foot_fix=ganimator --set " +
              "foot_fix_iters=5 --json " + d + "/b4.json");
  REQUIRE(r.rc == 0);
  r = run_cli("eval " + model + " --samples 1 --set lr=3 --json " + d + "/b5.json");
  CHECK(r.rc == 2);
  // Samples are bounded like the eval_samples option (10^6), before any work.
  r = run_cli("eval " + model + " --samples 1000001 --json " + d + "/b6.json");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("--samples"));
  CHECK_FALSE(sb::io::path_exists(d + "/b6.json"));

  // Bad inputs.
  r = run_cli("eval " + model + " --map normal:30,walk:30 --json " + d + "/x.json");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("walk"));
  r = run_cli("eval " + model + " --samples 2");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("--json"));
  r = run_cli("eval " + model + " --samples 2 --json " + d + "/v.json");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("exists"));
  CHECK_FALSE(sb::io::path_exists(d + "/x.json"));
}

TEST_CASE("cli crossfade and eval --motion --against", "[tools][slow]") {
  SB_REQUIRE_DATA(dir);
  const std::string d = sb::test::temp_dir();
  const std::string A = dir + "/ganimator/Xia/normal.bvh", B = dir + "/ganimator/Xia/proud.bvh";
  auto r = run_cli("crossfade " + A + " " + B + " --map 0:40,smooth:10,1:40 --b-start 0 -o " + d + "/cf.bvh");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("90 frames") && Catch::Contains("smooth"));
  r = run_cli("eval --motion " + d + "/cf.bvh --against " + A + " " + B +
              " --map normal:40,smooth:10,proud:40 --json " + d + "/cf.json --plot " + d + "/cf.svg");
  REQUIRE(r.rc == 0);
  const json::Value v = json::parse(sb::test::slurp(d + "/cf.json"));
  CHECK(v.at("samples").as_int() == 1);
  CHECK(v.at("model").is_null());
  CHECK(v.at("reconstruction_error").is_null());
  CHECK(v.at("reconstruction_skating").is_null());
  // The first part is A itself (up to export rounding): fully covered, near-zero diversity.
  CHECK(v.at("parts")[0].at("coverage_gen2gt").as_number() == 100.0);
  CHECK(v.at("parts")[0].at("global_diversity").as_number() < 1e-3);
  CHECK(v.at("l2_velocity").at("switches")[0].at("at").as_number() == 45.0);
  // A crossfade of a clip with itself scores as the clip.
  r = run_cli("crossfade " + A + " " + A + " --at 1 --over 0.5 -o " + d + "/self.bvh");
  REQUIRE(r.rc == 0);
  r = run_cli("eval --motion " + d + "/self.bvh --against " + A + " --json " + d + "/self.json");
  REQUIRE(r.rc == 0);
  const json::Value s = json::parse(sb::test::slurp(d + "/self.json"));
  CHECK(s.at("coverage_gt2gen").as_number() == 100.0);
  CHECK(s.at("local_diversity").as_number() < 1e-3);

  // Train's cut syntax and --at/--over/--ramp/--length in seconds: a 60-frame cut of A, B from frame 0.
  r = run_cli("crossfade " + A + "@0:60 " + B + " --at 1 --over 0.5 --ramp smooth --length 3 --b-start 0 -o " + d +
              "/cut.bvh");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("90 frames, window [30, 45) smooth"));
  r = run_cli("crossfade " + A + "@0:40 " + B + " --at 1 --over 0.5 -o " + d + "/x.bvh");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("A has 40 frames"));

  // Bad inputs: sources of another skeleton; a crossfade of two skeletons; several sources without a map.
  const std::string bandai = dir + "/bandai-namco-1/dataset-1_run_happy_001.bvh";
  r = run_cli("eval --motion " + d + "/cf.bvh --against " + A + " " + bandai + " --map 0:40,smooth:10,1:40 --json " +
              d + "/x.json");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("another skeleton") && Catch::Contains("dataset-1_run_happy_001.bvh"));
  r = run_cli("crossfade " + A + " " + bandai + " --at 1 --over 0.5 -o " + d + "/x.bvh");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("different skeletons"));
  r = run_cli("eval --motion " + d + "/cf.bvh --against " + A + " " + B + " --json " + d + "/x.json");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("needs --map"));
  r = run_cli("crossfade " + A + " " + B + " --at 1 --over 0.5 --length 5 -o " + d + "/x.bvh");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("B has 82 frames"));
  CHECK_FALSE(sb::io::path_exists(d + "/x.json"));
  CHECK_FALSE(sb::io::path_exists(d + "/x.bvh"));
}
