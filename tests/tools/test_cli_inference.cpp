// The inference verbs (generate, blend, reconstruct) and `inspect MODEL` end to end through the built
// binary, on a tiny model trained here (Xia normal + proud, 2 stages, 2 iterations): valid BVH read back,
// the sidecar's map, seed and model id, the contact CSV's rows, byte-identical reruns, --force protection
// of every target, exit codes 0/1/2 and the messages of bad input. Plus a fuzz test of load_model on a
// few hundred damaged copies of the model file (in process: fast).
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/checkpoint.h"
#include "io/json.h"
#include "model/file/model_file.h"
#include "model/train/trainer.h"
#include "model/train/training_set.h"
#include "support/cli.h"
#include "support/data.h"
#include "tools/clip_arg.h"

using namespace sb;

namespace {

using Run = sb::test::CliRun;
using sb::test::slurp;
using sb::test::temp_dir;
Run run(const std::string& args) { return sb::test::run_cli(args); }

bool exists(const std::string& p) { return io::path_exists(p); }

// A plain write for the fuzz loop (write_file_atomic's fsyncs would dominate its runtime).
void write_plain(const std::string& p, const std::vector<uint8_t>& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  REQUIRE(f.good());
}

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// The tiny model, trained once per test process (every test case here shares it).
// `contact_path` is the same model with the last stage's output bias raised on every contact channel,
// so every frame is a contact: an untrained network never predicts one, and the foot fix would have
// nothing to do.
struct TinyModel {
  std::string dir, path, contact_path;
};

const TinyModel& tiny_model(const std::string& data) {
  static const TinyModel m = [&] {
    TinyModel t;
    t.dir = temp_dir();
    t.path = t.dir + "/tiny.skb";
    model::Options o = model::Options::preset("quick");
    o.set("iterations", "2");
    o.set("stages", "2");
    o.set("group_size", "1");
    o.set("critic_steps", "1");
    model::Trainer tr(model::load_training_motions({cli::parse_clip_arg(data + "/ganimator/Xia/normal.bvh@0:40"),
                                                    cli::parse_clip_arg(data + "/ganimator/Xia/proud.bvh@0:36")},
                                                   o, false),
                      o);
    tr.train({}, {}, {});
    model::save_model(t.path, tr);
    const io::Skeleton& sk = tr.motions()[0].clip.skeleton;
    const Tensor& b = tr.gan().stage(tr.gan().stages() - 1).G.layers.back().b;
    std::vector<double> v = b.to_vector();
    REQUIRE(static_cast<int>(v.size()) == sk.num_channels());
    for (int c = 0; c < sk.num_contacts(); ++c) v[6 * (sk.num_joints() + c)] += 4.0;
    b.copy_(from_vector(v, b.shape(), b.dtype()));
    t.contact_path = t.dir + "/contact.skb";
    model::save_model(t.contact_path, tr);
    return t;
  }();
  return m;
}

// Short foot-fix IK in most runs: the verbs' plumbing is under test here, the fix itself in test_foot_fix.
const std::string kFast = " --set foot_fix_iters=20";

}  // namespace

TEST_CASE("cli inference: blend writes BVH, sidecar and contacts, and reruns are byte-identical", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const TinyModel& tm = tiny_model(data);
  const std::string d = temp_dir(), out = d + "/b.bvh";
  Run r = run("blend " + tm.path + " --map 0:20,ramp:10,proud:20 --seed 3 --keep-raw -o " + out + kFast);
  REQUIRE(r.rc == 0);
  CHECK(count_lines(r.out) == 4);  // one line per written file
  CHECK_THAT(r.out, Catch::Contains("[blend] wrote " + out) && Catch::Contains(d + "/b.json") &&
                        Catch::Contains(d + "/b.contacts.csv") && Catch::Contains(d + "/b.raw.bvh"));
  const io::BvhData bvh = io::read_bvh(out);
  CHECK(bvh.frames == 50);
  CHECK(bvh.frame_time == Approx(1.0 / 30).epsilon(1e-5));
  CHECK(bvh.skeleton.joints.size() >= 31);  // the full source rig (Xia: 31 joints kept, more in the file)
  const io::BvhData raw = io::read_bvh(d + "/b.raw.bvh");
  CHECK(raw.frames == 50);
  CHECK(raw.skeleton.joints.size() == bvh.skeleton.joints.size());

  const io::json::Value side = io::json::parse(slurp(d + "/b.json"));
  CHECK(side.at("verb").as_string() == "blend");
  CHECK(side.at("seed").as_uint64() == 3);
  CHECK(side.at("map_text").as_string() == "0:20,ramp:10,1:20");
  CHECK(side.at("map").find("segments") != nullptr);
  CHECK(side.at("frames").as_int() == 50);
  REQUIRE(side.at("switch_points").size() == 1);
  CHECK(side.at("switch_points")[0].as_number() == 25.0);  // s + r/2 = 20 + 5
  // The transition smoothing looked at that switch (smoothing it or not) and says so.
  const auto& ts = side.at("transition_smooth");
  CHECK(ts.at("applied").as_bool());
  REQUIRE(ts.at("windows").size() == 1);
  CHECK(ts.at("windows")[0].at("at").as_number() == 25.0);
  CHECK(ts.at("windows")[0].at("jerk_after").as_number() <= ts.at("windows")[0].at("jerk_before").as_number());
  CHECK(ts.at("windows")[0].at("limbs").as_number() >= 0);
  CHECK(side.at("model").at("file").as_string() == "tiny.skb");
  CHECK(side.at("model").at("id").as_string() == model::load_model(tm.path).id);
  CHECK(side.at("foot_fix").at("applied").as_bool());
  CHECK(side.at("inference_overrides").at("foot_fix_iters").as_string() == "20");
  CHECK(side.at("options").at("foot_fix_iters").as_int() == 20);
  CHECK(side.at("files").at("raw").as_string() == "b.raw.bvh");

  const std::string csv = slurp(d + "/b.contacts.csv");
  CHECK_THAT(csv, Catch::StartsWith("frame,LeftToeBase,RightToeBase\n0,"));
  CHECK(count_lines(csv) == 1 + 50);

  // The same command elsewhere: the same bytes (no time, host or directory in any file).
  const std::string d2 = temp_dir();
  REQUIRE(run("blend " + tm.path + " --map 0:20,ramp:10,proud:20 --seed 3 --keep-raw -o " + d2 + "/b.bvh" + kFast).rc ==
          0);
  for (const char* f : {"/b.bvh", "/b.json", "/b.contacts.csv", "/b.raw.bvh"}) CHECK(slurp(d + f) == slurp(d2 + f));

  // transition_margin bounds how far the smoothing may move the pose: at 0 the switch is left as it is, with
  // a wider margin than the default's the smoothing goes further (this model's switch is far above its clips').
  const auto window_with = [&](const std::string& margin) {
    const std::string dm = temp_dir();
    REQUIRE(run("blend " + tm.path + " --map 0:20,ramp:10,proud:20 --seed 3 --set transition_margin=" + margin +
                " -o " + dm + "/b.bvh" + kFast)
                .rc == 0);
    const io::json::Value s = io::json::parse(slurp(dm + "/b.json"));
    CHECK(s.at("inference_overrides").at("transition_margin").as_string() == margin);
    return s.at("transition_smooth").at("windows")[0];
  };
  const io::json::Value& w = ts.at("windows")[0];
  REQUIRE(w.at("smoothed").as_bool());
  CHECK(w.at("pose_change").as_number() <= 0.02);
  const io::json::Value none = window_with("0");
  CHECK_FALSE(none.at("smoothed").as_bool());
  CHECK(none.at("jerk_after").as_number() == none.at("jerk_before").as_number());
  const io::json::Value wide = window_with("0.2");
  CHECK(wide.at("smoothed").as_bool());
  CHECK(wide.at("jerk_after").as_number() < w.at("jerk_after").as_number());
  CHECK(wide.at("pose_change").as_number() > w.at("pose_change").as_number());
  CHECK(wide.at("pose_change").as_number() <= 0.2);

  // A JSON map file of per-frame weights: a sidecar with the weights and no canonical text.
  io::write_file_atomic(d + "/map.json", std::string("{\"weights\": [[1,0],[1,0],[1,0],[1,0],[1,0],[1,0],[0.5,0.5],"
                                                     "[0,1],[0,1],[0,1],[0,1],[0,1],[0,1],[0,1],[0,1],[0,1]]}"));
  r = run("blend " + tm.path + " --map " + d + "/map.json -o " + d + "/w.bvh --no-foot-fix");
  REQUIRE(r.rc == 0);
  CHECK(io::read_bvh(d + "/w.bvh").frames == 16);
  const io::json::Value ws = io::json::parse(slurp(d + "/w.json"));
  CHECK(ws.at("map_text").is_null());
  CHECK(ws.at("map").at("weights").size() == 16);
  CHECK(ws.at("switch_points").size() == 1);
}

TEST_CASE("cli inference: the foot fix runs on predicted contacts and is recorded", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const TinyModel& tm = tiny_model(data);
  const std::string d = temp_dir();
  // GANimator's method pins every labelled frame (the tiny model predicts contact everywhere).
  Run r = run("generate " + tm.contact_path +
              " --motion 0 --frames 30 --keep-raw --set foot_fix=ganimator --set foot_fix_iters=60 -o " + d + "/f.bvh");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("foot-fixed, contact slide"));
  const auto side = io::json::parse(slurp(d + "/f.json"));
  const auto& ff = side.at("foot_fix");
  CHECK(ff.at("applied").as_bool());
  CHECK(ff.at("method").as_string() == "ganimator");
  CHECK(ff.at("iterations").as_int() == 60);
  CHECK(ff.at("loss_last").as_number() < ff.at("loss_first").as_number());
  REQUIRE(ff.at("contacts").size() == 2);
  for (size_t c = 0; c < 2; ++c) {
    const auto& cr = ff.at("contacts")[c];
    CHECK(cr.at("contact_frames").as_int() == 30);
    CHECK(cr.at("runs").as_int() == 1);
    CHECK(cr.at("slide_after").as_number() <= cr.at("slide_before").as_number());
  }
  // The default, robust method records what it pinned, dropped and left raw, and its checks' margins.
  Run rr = run("generate " + tm.contact_path + " --motion 0 --frames 30 -o " + d + "/g.bvh");
  REQUIRE(rr.rc == 0);
  CHECK_THAT(rr.out, Catch::Contains("foot-fixed (robust") || Catch::Contains("foot fix: nothing pinned"));
  const io::json::Value gside = io::json::parse(slurp(d + "/g.json"));
  const auto& fr = gside.at("foot_fix");
  CHECK(fr.at("method").as_string() == "robust");
  for (const char* k : {"changed_frames", "residual_max", "jerk_added_max", "pose_change_max", "root_shift_max",
                        "root_speed_change_max"})
    CHECK(fr.find(k) != nullptr);
  CHECK(fr.at("root_glide").as_bool());
  for (size_t c = 0; c < fr.at("contacts").size(); ++c) {
    const auto& cr = fr.at("contacts")[c];
    CHECK(cr.at("contact_frames").as_int() == 30);
    CHECK(cr.at("pinned_frames").as_int() <= 30);
    CHECK(cr.find("dropped_runs") != nullptr);
    CHECK(cr.find("reverted_runs") != nullptr);
  }
  // The CSV holds the predicted contacts (> 0.5 everywhere here); the fixed and raw BVH differ.
  const std::string csv = slurp(d + "/f.contacts.csv");
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  int rows = 0;
  while (std::getline(lines, line)) {
    const auto c1 = line.find(','), c2 = line.find(',', c1 + 1);
    CHECK(std::stod(line.substr(c1 + 1, c2 - c1 - 1)) > 0.5);
    CHECK(std::stod(line.substr(c2 + 1)) > 0.5);
    ++rows;
  }
  CHECK(rows == 30);
  CHECK(slurp(d + "/f.bvh") != slurp(d + "/f.raw.bvh"));
  CHECK(io::read_bvh(d + "/f.bvh").frames == 30);
  // --no-foot-fix writes the raw motion as OUT.bvh.
  REQUIRE(run("generate " + tm.contact_path + " --motion 0 --frames 30 --no-foot-fix -o " + d + "/n.bvh").rc == 0);
  CHECK(slurp(d + "/n.bvh") == slurp(d + "/f.raw.bvh"));
}

TEST_CASE("cli inference: generate series, lengths, reconstruct, inspect MODEL", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const TinyModel& tm = tiny_model(data);
  const std::string d = temp_dir();
  Run r = run("generate " + tm.path + " --motion proud --frames 45 --count 2 --seed 7 -o " + d + "/g.bvh" + kFast);
  REQUIRE(r.rc == 0);
  CHECK(count_lines(r.out) == 6);
  CHECK_FALSE(exists(d + "/g.bvh"));
  for (int i = 0; i < 2; ++i) {
    const std::string stem = d + "/g_00" + std::to_string(i);
    CHECK(io::read_bvh(stem + ".bvh").frames == 45);
    const auto side = io::json::parse(slurp(stem + ".json"));
    CHECK(side.at("seed").as_uint64() == 7u + i);
    CHECK(side.at("motion").as_int() == 1);
    CHECK(side.at("map_text").as_string() == "1:45");
    CHECK(side.at("index").as_int() == i);
    CHECK(count_lines(slurp(stem + ".contacts.csv")) == 46);
  }
  CHECK(slurp(d + "/g_000.bvh") != slurp(d + "/g_001.bvh"));  // other seed, other motion

  // Default length T_k, --seconds at 30 fps, the motion by index.
  REQUIRE(run("generate " + tm.path + " --motion 1 -o " + d + "/t.bvh --no-foot-fix").rc == 0);
  CHECK(io::read_bvh(d + "/t.bvh").frames == 36);
  CHECK_FALSE(io::json::parse(slurp(d + "/t.json")).at("foot_fix").at("applied").as_bool());
  CHECK(io::json::parse(slurp(d + "/t.json")).at("options").at("foot_fix").as_string() == "off");
  REQUIRE(run("generate " + tm.path + " --motion normal --seconds 1.5 -o " + d + "/s.bvh" + kFast).rc == 0);
  CHECK(io::read_bvh(d + "/s.bvh").frames == 45);

  // Reconstruction: T_k frames, no seed; --set of inference options applies (kept rig: 31 joints).
  r = run("reconstruct " + tm.path + " --motion normal -o " + d + "/r.bvh --set export_rig=kept" + kFast);
  REQUIRE(r.rc == 0);
  const io::BvhData rb = io::read_bvh(d + "/r.bvh");
  CHECK(rb.frames == 40);
  CHECK(rb.skeleton.joints.size() == 31);
  const auto rs = io::json::parse(slurp(d + "/r.json"));
  CHECK(rs.at("seed").is_null());
  CHECK(rs.at("verb").as_string() == "reconstruct");
  CHECK(rs.at("options").at("export_rig").as_string() == "kept");

  // inspect MODEL: text and JSON.
  const model::Model m = model::load_model(tm.path);
  r = run("inspect " + tm.path);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("normal") && Catch::Contains("proud") && Catch::Contains("S = 2") &&
                        Catch::Contains(m.id) && Catch::Contains("preset quick") && Catch::Contains("finished") &&
                        Catch::Contains("cmu31"));
  r = run("inspect --json " + tm.path);
  REQUIRE(r.rc == 0);
  const auto js = io::json::parse(r.out);
  const auto& f0 = js.at("files")[0];
  CHECK(f0.at("kind").as_string() == "model");
  CHECK(f0.at("id").as_string() == m.id);
  CHECK(f0.at("stages").as_int() == 2);
  REQUIRE(f0.at("clips").size() == 2);
  CHECK(f0.at("clips")[1].at("name").as_string() == "proud");
  CHECK(f0.at("clips")[1].at("frames").as_int() == 36);
  CHECK(f0.at("clips")[1].at("levels").size() == 2);
  CHECK(f0.at("clips")[1].at("levels")[1].as_int() == 36);
  CHECK(f0.at("overrides").at("iterations").as_int() == 2);
  CHECK(f0.at("training").at("finished").as_bool());
  CHECK(f0.at("training").at("iterations_done").as_int() == 4);
  CHECK(f0.at("training").at("iterations_total").as_int() == 4);
}

TEST_CASE("cli inference: --force protects every target, with exit codes and bad-input messages", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const TinyModel& tm = tiny_model(data);
  const std::string d = temp_dir(), out = d + "/o.bvh";
  const std::string blend = "blend " + tm.path + " --map 0:20,1:20 -o " + out + " --no-foot-fix";
  REQUIRE(run(blend).rc == 0);
  const std::string before = slurp(out), before_json = slurp(d + "/o.json");
  Run r = run(blend + " --seed 9");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[blend] " + out + " exists; pass --force"));
  CHECK(slurp(out) == before);
  CHECK(slurp(d + "/o.json") == before_json);
  // Only one of the targets exists: nothing at all is written.
  std::remove(out.c_str());
  std::remove((d + "/o.json").c_str());
  r = run(blend);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("o.contacts.csv exists"));
  CHECK_FALSE(exists(out));
  CHECK_FALSE(exists(d + "/o.json"));
  CHECK(run(blend + " --force --seed 9").rc == 0);
  CHECK(slurp(out) != before);
  // generate --count checks every file of the series before the first.
  REQUIRE(run("generate " + tm.path + " --motion 0 --count 3 -o " + d + "/c.bvh --no-foot-fix").rc == 0);
  std::remove((d + "/c_000.bvh").c_str());
  CHECK(run("generate " + tm.path + " --motion 0 --count 3 -o " + d + "/c.bvh --no-foot-fix").rc == 1);
  CHECK_FALSE(exists(d + "/c_000.bvh"));
  // Never over the model itself, even with --force.
  r = run("generate " + tm.path + " --motion 0 --no-foot-fix --force -o " + tm.path);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("is the model file"));

  // Usage errors: exit 2.
  const std::string o2 = " -o " + d + "/u.bvh";
  CHECK(run("blend " + tm.path + " --map 0:20").rc == 2);  // no -o
  CHECK(run("blend " + tm.path + o2).rc == 2);             // no --map
  CHECK(run("generate " + tm.path + o2).rc == 2);          // no --motion
  CHECK(run("generate " + tm.path + " --motion 0 --frames 40 --seconds 2" + o2).rc == 2);
  CHECK(run("reconstruct " + tm.path + " --motion 0 --bogus" + o2).rc == 2);
  CHECK(run("generate --motion 0" + o2).rc == 2);  // no MODEL
  r = run("blend " + tm.path + " --map 0:20 --set lambda_rec=2" + o2);
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::StartsWith("[blend] --set lambda_rec=2: 'lambda_rec' is a training option") &&
                        Catch::Contains("infer_noise"));
  r = run("blend " + tm.path + " --map 0:20 --set foot_fix=maybe" + o2);
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::StartsWith("[blend] --set foot_fix=maybe:") && Catch::Contains("robust | ganimator | off"));
  CHECK(run("blend " + tm.path + " --map 0:20 --set no_such_option=1" + o2).rc == 2);
  CHECK_FALSE(exists(d + "/u.bvh"));

  // Bad input: exit 1 with the message naming what is wrong.
  r = run("generate " + tm.path + " --motion 7" + o2);
  CHECK(r.rc == 1);
  CHECK(r.err == "[generate] motion 7 is not in " + tm.path + " (it has 2: normal, proud)\n");
  r = run("reconstruct " + tm.path + " --motion angry" + o2);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("motion 'angry' is not in"));
  r = run("blend " + tm.path + " --map 0:20,walk:10" + o2);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[idmap] token 2 'walk:10'") && Catch::Contains("unknown motion 'walk'"));
  r = run("blend " + tm.path + " --map 0:20,2:10" + o2);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("'2:10'") && Catch::Contains("not trained"));
  r = run("blend " + tm.path + " --map 0:-5" + o2);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("'0:-5'") && Catch::Contains("negative length"));
  r = run("blend " + tm.path + " --map 0:20,,1:5" + o2);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[idmap] token"));
  // A bad flag value is a usage error like any other (tests/tools/test_cli_usage.cpp).
  r = run("generate " + tm.path + " --motion 0 --frames -5" + o2);
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("--frames -5"));
  CHECK(run("generate " + tm.path + " --motion 0 --set skeleton_from=5" + o2).rc == 1);
  CHECK_FALSE(exists(d + "/u.bvh"));

  // Damaged or foreign model files: exit 1, the message names the file.
  const std::vector<uint8_t> good = io::read_file_bytes(tm.path);
  const std::string bad = d + "/bad.skb";
  std::vector<uint8_t> flipped = good;
  flipped[flipped.size() / 2] ^= 0x40;
  io::write_file_atomic(bad, flipped);
  for (const std::string& verb :
       std::vector<std::string>{"blend " + bad + " --map 0:20", "generate " + bad + " --motion 0",
                                "reconstruct " + bad + " --motion 0", "inspect " + bad}) {
    r = run(verb + (verb.rfind("inspect", 0) == 0 ? "" : o2));
    CHECK(r.rc == 1);
    CHECK_THAT(r.err, Catch::Contains(bad));
  }
  io::write_file_atomic(bad, std::vector<uint8_t>(good.begin(), good.begin() + static_cast<long>(good.size() / 3)));
  r = run("generate " + bad + " --motion 0" + o2);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains(bad) && Catch::Contains("truncated"));
  io::write_file_atomic(bad, slurp(data + "/ganimator/Xia/normal.bvh"));
  r = run("blend " + bad + " --map 0:20" + o2);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains(bad) && Catch::Contains("not a skelblend model file"));
  CHECK(run("blend /nonexistent/m.skb --map 0:20" + o2).rc == 1);
  CHECK_FALSE(exists(d + "/u.bvh"));
}

TEST_CASE("model file fuzz: damaged copies through load_model are errors, never crashes", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const TinyModel& tm = tiny_model(data);
  const std::vector<uint8_t> good = io::read_file_bytes(tm.path);
  REQUIRE(good.size() > 64);
  const std::string p = temp_dir() + "/fuzz.skb";
  std::mt19937_64 gen(20250817);
  auto pos = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(gen); };
  int n_raw = 0, n_crafted_errors = 0, n_crafted_loaded = 0;
  // Accidental damage (truncation, flipped bits, overwritten runs, inserted bytes): the checksum or the
  // declared size catches every one, so each must be an sb::Error naming the file.
  for (int i = 0; i < 300; ++i) {
    std::vector<uint8_t> b = good;
    switch (i % 4) {
      case 0:
        b.resize(pos(good.size()));
        break;
      case 1:
        b[pos(b.size())] ^= static_cast<uint8_t>(1u << (i % 8));
        break;
      case 2: {
        const size_t at = pos(b.size()), len = 1 + pos(16);
        for (size_t j = at; j < std::min(b.size(), at + len); ++j) b[j] = static_cast<uint8_t>(gen());
        if (b == good) b.back() ^= 1;
        break;
      }
      case 3:
        b.insert(b.begin() + static_cast<long>(pos(b.size())), static_cast<uint8_t>(gen()));
        break;
    }
    write_plain(p, b);
    INFO("raw case " << i);
    CHECK_THROWS_WITH(model::load_model(p), Catch::Contains(p));
    ++n_raw;
  }
  // Crafted damage behind a valid checksum (a writer bug or a hand-edited file): structure or values are
  // wrong while the container says the bytes are intact. Loading may succeed (a changed weight is still a
  // model) or fail, but only ever as an sb::Error.
  // (Fewer of these: a file that loads costs a whole network construction.)
  const int crafted = 60;
  for (int i = 0; i < crafted; ++i) {
    std::vector<uint8_t> b = good;
    const size_t body = b.size() - 8;
    // Mostly the first part of the file (the header, options, network, skeletons: the structured text).
    const size_t at = i % 3 ? pos(std::min<size_t>(body, 4096)) : pos(body);
    b[at] = static_cast<uint8_t>(gen());
    const uint64_t crc = io::crc64(b.data(), body);
    for (int k = 0; k < 8; ++k) b[body + k] = static_cast<uint8_t>(crc >> (8 * k));
    write_plain(p, b);
    INFO("crafted case " << i << " at byte " << at);
    try {
      model::load_model(p);
      ++n_crafted_loaded;
    } catch (const sb::Error&) {
      ++n_crafted_errors;
    } catch (const std::exception& e) {
      FAIL_CHECK("not an sb::Error: " << e.what());
    }
  }
  CHECK(n_raw == 300);
  CHECK(n_crafted_errors > 0);
  CHECK(n_crafted_errors + n_crafted_loaded == crafted);
}
