// Training through the embedding API (skelblend::Training, sb_training_*), which trains through the same
// object as `skelblend train` (model/train/training_run.h): the same model file and log bytes as the CLI for the
// same clips, seed and settings, through both the C++ and the C API, and the same blend from them; the
// progress callback once per iteration with monotone counts; cancelling (a callback returning non-zero,
// sb_training_cancel or Training::cancel from another thread) stops within one iteration and leaves a
// resumable model and its log, nothing else, which the CLI's --resume and the API's resume finish to the
// uninterrupted run's bytes; bad arguments and refused outputs give their status and a "[module]" message
// and touch no file; a scene file's skeleton and take (by name or index) and lenient reading give the CLI's
// --skeleton / --take / --lenient model bytes, and names the file lacks are the reader's errors.
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <thread>

#include "io/atomic_file.h"
#include "io/json.h"
#include "kernels/cuda_backend.h"
#include "skelblend/skelblend.h"
#include "skelblend/skelblend.hpp"
#include "support/cli.h"
#include "support/data.h"
#include "support/files.h"

using sb::test::listing;
using sb::test::run_cli;
using sb::test::slurp;

namespace {

// One tiny training, as CLI flags and as API settings (2 stages in 2 groups, `iters` iterations each).
std::string cli_flags(int iters) {
  return " --preset quick --iters " + std::to_string(iters) +
         " --seed 7 --set stages=2 --set group_size=1 --set critic_steps=1 --quiet";
}
std::vector<std::string> api_settings(int iters) {
  return {"iterations=" + std::to_string(iters), "seed=7", "stages=2", "group_size=1", "critic_steps=1"};
}
std::vector<std::string> clips(const std::string& data) {
  return {data + "/ganimator/Xia/normal.bvh@0:40", data + "/ganimator/Xia/proud.bvh@0:36"};
}

struct Call {
  int group;
  int64_t iteration, done;
  double fraction;
};

// Progress counts are monotone: one call per iteration, (group, iteration) in order, done counting up.
void check_monotone(const std::vector<Call>& calls, int64_t first_done) {
  for (size_t i = 0; i < calls.size(); ++i) {
    INFO("call " << i << ": group " << calls[i].group << " iteration " << calls[i].iteration);
    CHECK(calls[i].done == first_done + static_cast<int64_t>(i));
    CHECK(calls[i].iteration >= 1);
    if (i == 0) continue;
    const Call& a = calls[i - 1];
    const Call& b = calls[i];
    CHECK((b.group > a.group || (b.group == a.group && b.iteration == a.iteration + 1)));
    CHECK(b.fraction > a.fraction);
  }
}

struct CRun {
  std::vector<Call> calls;
  int cancel_at = -1;  // the callback returns non-zero at this call count
};

int c_progress(const sb_train_progress* p, void* user) {
  auto* r = static_cast<CRun*>(user);
  r->calls.push_back({p->group, p->iteration, p->done, p->fraction});
  return static_cast<int>(r->calls.size()) == r->cancel_at ? 1 : 0;
}

// A C training of the tiny settings (or, with resume, of the stored ones); returns the run's status.
sb_status c_train(const std::string& data, const std::string& out, int iters, CRun* run, unsigned flags = 0) {
  sb_training* t = nullptr;
  REQUIRE(sb_training_create(out.c_str(), &t) == SB_OK);
  for (const auto& c : clips(data)) REQUIRE(sb_training_add_clip(t, c.c_str()) == SB_OK);
  if (!(flags & SB_TRAIN_RESUME)) {
    REQUIRE(sb_training_set_preset(t, "quick") == SB_OK);
    for (const auto& s : api_settings(iters)) REQUIRE(sb_training_set(t, s.c_str()) == SB_OK);
  }
  REQUIRE(sb_training_set_flags(t, flags) == SB_OK);
  REQUIRE(sb_training_set_checkpoint_minutes(t, 0) == SB_OK);
  REQUIRE(sb_training_set_progress(t, c_progress, run) == SB_OK);
  const sb_status st = sb_training_run(t);
  UNSCOPED_INFO("sb_training_run: " << st << " " << sb_last_error());
  sb_training_free(t);
  return st;
}

size_t lines(const std::string& text) { return static_cast<size_t>(std::count(text.begin(), text.end(), '\n')); }

}  // namespace

TEST_CASE("api train: the C++ and C API write the CLI's model and log bytes, and blend the same", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir();
  const std::string cli = d + "/cli.skb", cpp = d + "/cpp.skb", c = d + "/c.skb";
  const auto cl = clips(data);
  REQUIRE(run_cli("train " + cl[0] + " " + cl[1] + " -o " + cli + cli_flags(2)).rc == 0);

  // C++: progress and the messages the CLI prints.
  skelblend::TrainOptions o;
  o.preset = "quick";
  o.settings = api_settings(2);
  std::vector<Call> calls;
  std::vector<int> groups;
  o.progress = [&](const skelblend::TrainProgress& p) {
    calls.push_back({p.group, p.iteration, p.done, p.fraction});
    groups.push_back(p.groups);
    CHECK(p.iterations == 2);
    CHECK(p.stages == std::vector<int>{p.group});  // group_size=1: group g trains stage g
    CHECK(std::isfinite(p.critic + p.gp + p.adversarial + p.contact + p.reconstruction));
  };
  std::string messages;
  o.message = [&](const std::string& text, bool warning) { messages += (warning ? "W " : "I ") + text + "\n"; };
  skelblend::Training t(cl, cpp, o);
  REQUIRE(t.run() == skelblend::TrainOutcome::trained);
  CHECK(t.group() == 3);  // past the second and last group
  CHECK(t.iteration() == 0);
  REQUIRE(calls.size() == 4);
  check_monotone(calls, 1);
  CHECK(calls.back().fraction == Approx(1.0));
  CHECK(groups == std::vector<int>(4, 2));
  CHECK_THAT(messages, Catch::Contains("I [train] 2 motion(s), 2 stages in 2 groups, 2 iterations per group") &&
                           Catch::Contains("I [train] memory: about"));
  CHECK(slurp(cpp) == slurp(cli));
  CHECK(slurp(cpp + ".log.jsonl") == slurp(cli + ".log.jsonl"));
  CHECK(lines(slurp(cli + ".log.jsonl")) == 4);

  // C: the same bytes again.
  CRun run;
  REQUIRE(c_train(data, c, 2, &run) == SB_OK);
  REQUIRE(run.calls.size() == 4);
  check_monotone(run.calls, 1);
  CHECK(slurp(c) == slurp(cli));
  CHECK(slurp(c + ".log.jsonl") == slurp(cli + ".log.jsonl"));
  CHECK(listing(d) == std::vector<std::string>{"c.skb", "c.skb.log.jsonl", "cli.skb", "cli.skb.log.jsonl", "cpp.skb",
                                               "cpp.skb.log.jsonl"});

  // A blend with the API-trained model = the CLI's blend with the CLI-trained one.
  REQUIRE(run_cli("blend " + cli + " --map normal:20,ramp:10,proud:20 -o " + d + "/b.bvh").rc == 0);
  CHECK(skelblend::Model::open(cpp).blend("normal:20,ramp:10,proud:20").bvh() == slurp(d + "/b.bvh"));
}

TEST_CASE("api train: cancelling stops within one iteration and leaves a model the CLI's --resume finishes",
          "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir(), ref = d + "/ref/m.skb", m = d + "/m.skb";
  const auto cl = clips(data);
  REQUIRE(::mkdir((d + "/ref").c_str(), 0755) == 0);
  REQUIRE(run_cli("train " + cl[0] + " " + cl[1] + " -o " + ref + cli_flags(4)).rc == 0);

  // The C callback returns non-zero at its third call: no fourth iteration, a resumable model, its log.
  CRun run;
  run.cancel_at = 3;
  REQUIRE(c_train(data, m, 4, &run) == SB_CANCELLED);
  CHECK_THAT(std::string(sb_last_error()),
             Catch::StartsWith("[train] cancelled: saved " + m + " at group 1 iteration 3") &&
                 Catch::Contains("SB_TRAIN_RESUME"));
  CHECK(run.calls.size() == 3);
  CHECK(listing(d) == std::vector<std::string>{"m.skb", "m.skb.log.jsonl", "ref"});
  CHECK(lines(slurp(m + ".log.jsonl")) == 3);
  auto r = run_cli("inspect " + m);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("in progress"));

  SECTION("the CLI resumes it to the uninterrupted run's bytes") {
    r = run_cli("train " + cl[0] + " " + cl[1] + " -o " + m + " --resume --quiet");
    REQUIRE(r.rc == 0);
  }
  SECTION("the C API resumes it to the same bytes, counting on from the saved iteration") {
    CRun rest;
    REQUIRE(c_train(data, m, 4, &rest, SB_TRAIN_RESUME) == SB_OK);
    REQUIRE(rest.calls.size() == 5);
    CHECK(rest.calls.front().group == 1);
    CHECK(rest.calls.front().iteration == 4);
    check_monotone(rest.calls, 1);
    CHECK(rest.calls.front().fraction > run.calls.back().fraction);
    // Resuming a finished model leaves it alone.
    CRun none;
    CHECK(c_train(data, m, 4, &none, SB_TRAIN_RESUME) == SB_OK);
    CHECK(none.calls.empty());
  }
  CHECK(slurp(m) == slurp(ref));
  CHECK(slurp(m + ".log.jsonl") == slurp(ref + ".log.jsonl"));
  CHECK(listing(d) == std::vector<std::string>{"m.skb", "m.skb.log.jsonl", "ref"});
}

TEST_CASE("api train: cancel() from another thread and from the progress callback", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir();
  skelblend::TrainOptions o;
  o.preset = "quick";
  o.settings = api_settings(1000);
  o.checkpoint_minutes = 0;
  std::atomic<int> calls{0};

  // From another thread, while it trains: it stops after the iteration under way.
  std::atomic<int> at_cancel{-1};
  skelblend::TrainOptions x = o;
  x.progress = [&](const skelblend::TrainProgress&) {
    // The second iteration's callback holds the training thread until the canceller has run, so the
    // stop lands in that iteration.
    if (++calls == 2)
      while (at_cancel.load() < 0) std::this_thread::yield();
  };
  skelblend::Training t(clips(data), d + "/a.skb", x);
  std::thread canceller([&] {
    while (calls.load() < 2) std::this_thread::yield();
    t.cancel();
    at_cancel = calls.load();
  });
  REQUIRE(t.run() == skelblend::TrainOutcome::cancelled);
  canceller.join();
  CHECK(at_cancel.load() == 2);
  CHECK(calls.load() == 2);
  CHECK(t.group() == 1);
  CHECK(t.iteration() == 2);
  CHECK(lines(slurp(d + "/a.skb.log.jsonl")) == static_cast<size_t>(calls.load()));

  // From the callback itself, at the second iteration; and before run(): after the first.
  calls = 0;
  skelblend::Training* self = nullptr;
  o.progress = [&](const skelblend::TrainProgress& p) {
    ++calls;
    if (p.done == 2) self->cancel();
  };
  skelblend::Training u(clips(data), d + "/b.skb", o);
  self = &u;
  CHECK(u.run() == skelblend::TrainOutcome::cancelled);
  CHECK(calls.load() == 2);
  CHECK(u.iteration() == 2);
  calls = 0;
  skelblend::Training v(clips(data), d + "/c.skb", o);
  v.cancel();
  CHECK(v.run() == skelblend::TrainOutcome::cancelled);
  CHECK(calls.load() == 1);
  CHECK(listing(d) ==
        std::vector<std::string>{"a.skb", "a.skb.log.jsonl", "b.skb", "b.skb.log.jsonl", "c.skb", "c.skb.log.jsonl"});
}

TEST_CASE("api train: bad arguments and refused outputs", "[api]") {
  const std::string d = sb::test::temp_dir(), out = d + "/m.skb";
  const auto status_of = [](sb_status s) {
    UNSCOPED_INFO("status " << s << ": " << (s == SB_OK ? "" : sb_last_error()));
    return s;
  };
  const auto last = [] { return std::string(sb_last_error()); };
  sb_training* t = reinterpret_cast<sb_training*>(1);
  CHECK(status_of(sb_training_create(nullptr, &t)) == SB_ERR_ARGUMENT);
  CHECK(t == nullptr);
  CHECK_THAT(last(), Catch::StartsWith("[sb_training_create] output is NULL"));
  CHECK(status_of(sb_training_create("", &t)) == SB_ERR_ARGUMENT);
  CHECK(status_of(sb_training_create(out.c_str(), nullptr)) == SB_ERR_ARGUMENT);
  CHECK(status_of(sb_training_run(nullptr)) == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::StartsWith("[sb_training_run] training is NULL"));
  REQUIRE(status_of(sb_training_create(out.c_str(), &t)) == SB_OK);

  // Checked as they are given.
  CHECK(status_of(sb_training_add_clip(t, nullptr)) == SB_ERR_ARGUMENT);
  CHECK(status_of(sb_training_add_clip(t, "walk.bvh@8:2")) == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::StartsWith("[clip] walk.bvh@8:2: the cut ends before it starts"));
  CHECK(status_of(sb_training_add_clip(t, "walk.bvh@x:2s")) == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::Contains("'x' is not a time"));
  CHECK(status_of(sb_training_set(t, "lambda_con=many")) == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::StartsWith("[train] setting lambda_con=many: "));
  CHECK(status_of(sb_training_set(t, "no_such_option=1")) == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::StartsWith("[train] setting no_such_option=1: "));
  CHECK(status_of(sb_training_set(t, "iterations")) == SB_ERR_ARGUMENT);
  CHECK(status_of(sb_training_set_preset(t, "fastest")) == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::StartsWith("[train] preset fastest: ") && Catch::Contains("quick"));
  CHECK(status_of(sb_training_set_flags(t, 4)) == SB_ERR_ARGUMENT);
  CHECK(status_of(sb_training_set_checkpoint_minutes(t, -1)) == SB_ERR_ARGUMENT);
  CHECK(status_of(sb_training_set_device(t, static_cast<sb_device>(7))) == SB_ERR_ARGUMENT);
  CHECK(status_of(sb_training_position(nullptr, nullptr, nullptr)) == SB_ERR_ARGUMENT);

  // Checked by the run, before anything is read or written.
  CHECK(status_of(sb_training_run(t)) == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::StartsWith("[train] expected at least one clip"));
  CHECK(status_of(sb_training_run(t)) == SB_ERR_ARGUMENT);  // once per handle
  CHECK_THAT(last(), Catch::Contains("already run"));
  sb_training_free(t);

  const auto run_with = [&](const std::string& clip, unsigned flags, const char* setting) {
    sb_training* h = nullptr;
    REQUIRE(sb_training_create(out.c_str(), &h) == SB_OK);
    REQUIRE(sb_training_add_clip(h, clip.c_str()) == SB_OK);
    if (setting) REQUIRE(sb_training_set(h, setting) == SB_OK);
    REQUIRE(sb_training_set_flags(h, flags) == SB_OK);
    const sb_status s = status_of(sb_training_run(h));
    sb_training_free(h);
    return s;
  };
  CHECK(run_with(d + "/missing.bvh", 0, nullptr) == SB_ERR_IO);
  CHECK_THAT(last(), Catch::StartsWith("[") && Catch::Contains("missing.bvh"));
  CHECK(run_with(d + "/missing.bvh", SB_TRAIN_RESUME, nullptr) == SB_ERR_IO);
  CHECK_THAT(last(), Catch::StartsWith("[train] --resume: " + out + " does not exist"));
  CHECK(run_with(d + "/missing.bvh", SB_TRAIN_RESUME, "iterations=3") == SB_ERR_ARGUMENT);
  CHECK_THAT(last(), Catch::StartsWith("[train] resume continues with the options stored in the model"));
  // Never clobbered: an existing model file is refused (and kept) without SB_TRAIN_FORCE.
  sb::test::put_file(out, "someone else's file");
  CHECK(run_with(d + "/missing.bvh", 0, nullptr) == SB_ERR_IO);
  CHECK_THAT(last(), Catch::StartsWith("[train] " + out) && Catch::Contains("exists"));
  CHECK(slurp(out) == "someone else's file");
  // The clip is an input: never the output, even with force.
  CHECK(run_with(out, SB_TRAIN_FORCE, nullptr) == SB_ERR_IO);
  CHECK_THAT(last(), Catch::Contains("input clip"));
  CHECK(slurp(out) == "someone else's file");
  CHECK(listing(d) == std::vector<std::string>{"m.skb"});

  // The C++ API throws the same.
  skelblend::TrainOptions o;
  o.settings = {"lambda_con=many"};
  try {
    skelblend::train({"walk.bvh"}, out, o);
    FAIL("no error");
  } catch (const skelblend::Error& e) {
    CHECK(e.status() == skelblend::Status::invalid_argument);
    CHECK_THAT(e.what(), Catch::StartsWith("[train] setting lambda_con=many: "));
  }
  if (!sb::cuda::available()) {
    o.settings.clear();
    o.device = skelblend::Device::cuda;
    try {
      skelblend::train({"walk.bvh"}, out, o);
      FAIL("no error");
    } catch (const skelblend::Error& e) {
      CHECK(e.status() == skelblend::Status::device);
      CHECK_THAT(e.what(), Catch::StartsWith("[train] device cuda: "));
    }
  }
  CHECK(slurp(out) == "someone else's file");
}

namespace {

// Xia's normal.glb (Blender's export) with a second take, "hips_only": the first take's channels of the
// Hips node alone (the other joints stay at their rest pose), so which take was read shows in the model.
std::string two_take_glb(const std::string& src, const std::string& out) {
  const std::string glb = slurp(src);
  const auto u32 = [&](size_t at) {
    uint32_t v = 0;
    for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(glb[at + static_cast<size_t>(k)]);
    return v;
  };
  REQUIRE(glb.size() > 20);
  REQUIRE(glb.compare(0, 4, "glTF") == 0);
  const size_t json_len = u32(12);
  sb::io::json::Value doc = sb::io::json::parse(glb.substr(20, json_len));
  const std::string bin_chunk = glb.substr(20 + json_len);  // length, "BIN\0", the buffer
  const auto& nodes = doc.at("nodes").as_array();
  sb::io::json::Value take = doc.at("animations")[0];
  sb::io::json::Value chans = sb::io::json::Value::array();
  for (const auto& c : take.at("channels").as_array())
    if (nodes[static_cast<size_t>(c.at("target").at("node").as_int())].at("name").as_string() == "Hips") chans.push(c);
  REQUIRE(chans.size() > 0);
  take.set("name", "hips_only");
  take.set("channels", chans);
  sb::io::json::Value anims = doc.at("animations");
  anims.push(take);
  doc.set("animations", anims);
  std::string json = sb::io::json::dump(doc);
  json.append((4 - json.size() % 4) % 4, ' ');
  const auto le = [](size_t v) {
    std::string b(4, '\0');
    for (int k = 0; k < 4; ++k) b[static_cast<size_t>(k)] = static_cast<char>((v >> (8 * k)) & 0xFF);
    return b;
  };
  sb::test::put_file(
      out, "glTF" + le(2) + le(12 + 8 + json.size() + bin_chunk.size()) + le(json.size()) + "JSON" + json + bin_chunk);
  return out;
}

}  // namespace

TEST_CASE("api train: --skeleton, --take and --lenient as the CLI takes them", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string exports = data + "/../blender-exports/xia";
  if (!sb::test::is_directory(exports)) {
    if (sb::test::in_ci()) FAIL("CI=true but " << exports << " is missing");
    WARN("skipped: " << exports << " is missing");
    return;
  }
  const std::string d = sb::test::temp_dir();
  const std::string glb = two_take_glb(exports + "/normal.glb", d + "/two_takes.glb");
  const std::string clip = glb + "@0:40";
  // The CLI's model of the second take of the one skeleton, named as inspect lists them.
  REQUIRE(run_cli("train " + clip + " -o " + d + "/cli.skb --skeleton Hips --take hips_only" + cli_flags(2)).rc == 0);
  skelblend::TrainOptions o;
  o.preset = "quick";
  o.settings = api_settings(2);
  o.skeleton = "Hips";
  o.take = "hips_only";
  REQUIRE(skelblend::train({clip}, d + "/cpp.skb", o) == skelblend::TrainOutcome::trained);
  CHECK(slurp(d + "/cpp.skb") == slurp(d + "/cli.skb"));
  // C: by the take's index, the skeleton left to the default.
  {
    sb_training* t = nullptr;
    REQUIRE(sb_training_create((d + "/c.skb").c_str(), &t) == SB_OK);
    REQUIRE(sb_training_add_clip(t, clip.c_str()) == SB_OK);
    REQUIRE(sb_training_set_preset(t, "quick") == SB_OK);
    for (const auto& s : api_settings(2)) REQUIRE(sb_training_set(t, s.c_str()) == SB_OK);
    REQUIRE(sb_training_set_scene(t, nullptr, "1") == SB_OK);
    CHECK(sb_training_run(t) == SB_OK);
    sb_training_free(t);
  }
  CHECK(slurp(d + "/c.skb") == slurp(d + "/cli.skb"));
  // The default take (the first) is another motion, so another model.
  o.skeleton = o.take = "";
  REQUIRE(skelblend::train({clip}, d + "/default.skb", o) == skelblend::TrainOutcome::trained);
  CHECK(slurp(d + "/default.skb") != slurp(d + "/cli.skb"));
  // Names the file lacks: the reader's error, naming what it has, and no model.
  const auto error_with = [&](const std::string& skeleton, const std::string& take) {
    skelblend::TrainOptions bad = o;
    bad.skeleton = skeleton;
    bad.take = take;
    try {
      skelblend::train({clip}, d + "/bad.skb", bad);
    } catch (const skelblend::Error& e) {
      CHECK(e.status() == skelblend::Status::io);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(error_with("", "jump"), Catch::Contains("[scene] " + glb + ": no take 'jump' (--take)") &&
                                         Catch::Contains("'normal', 'hips_only'"));
  CHECK_THAT(error_with("Tail", ""),
             Catch::Contains("no skeleton 'Tail' (--skeleton)") && Catch::Contains("Hips (31 joints)"));
  CHECK_FALSE(std::filesystem::exists(d + "/bad.skb"));

  // --lenient: a BVH whose Frames: line says 5 more frames than it has.
  std::string bvh = slurp(data + "/ganimator/Xia/normal.bvh");
  const size_t at = bvh.find("Frames:");
  REQUIRE(at != std::string::npos);
  const size_t eol = bvh.find('\n', at);
  const int frames = std::stoi(bvh.substr(at + 7, eol - at - 7));
  bvh.replace(at, eol - at, "Frames: " + std::to_string(frames + 5));
  sb::test::put_file(d + "/short.bvh", bvh);
  const std::string bvh_clip = d + "/short.bvh@0:40";
  REQUIRE(run_cli("train " + bvh_clip + " -o " + d + "/lenient_cli.skb --lenient" + cli_flags(2)).rc == 0);
  o.lenient = false;
  try {
    skelblend::train({bvh_clip}, d + "/strict.skb", o);
    FAIL("a wrong Frames: count trains without lenient");
  } catch (const skelblend::Error& e) {
    CHECK(e.status() == skelblend::Status::io);
    CHECK_THAT(e.what(), Catch::StartsWith("[bvh] " + d + "/short.bvh") && Catch::Contains("Frames:"));
  }
  o.lenient = true;
  std::vector<std::string> warnings;
  o.message = [&](const std::string& text, bool warning) {
    if (warning) warnings.push_back(text);
  };
  REQUIRE(skelblend::train({bvh_clip}, d + "/lenient.skb", o) == skelblend::TrainOutcome::trained);
  CHECK(slurp(d + "/lenient.skb") == slurp(d + "/lenient_cli.skb"));
  std::string all_warnings;
  for (const auto& w : warnings) all_warnings += w + "\n";
  CHECK_THAT(all_warnings, Catch::Contains("Frames:"));
  sb_training* t = nullptr;
  REQUIRE(sb_training_create((d + "/lenient_c.skb").c_str(), &t) == SB_OK);
  REQUIRE(sb_training_add_clip(t, bvh_clip.c_str()) == SB_OK);
  REQUIRE(sb_training_set_preset(t, "quick") == SB_OK);
  for (const auto& s : api_settings(2)) REQUIRE(sb_training_set(t, s.c_str()) == SB_OK);
  REQUIRE(sb_training_set_lenient(t, 1) == SB_OK);
  CHECK(sb_training_run(t) == SB_OK);
  sb_training_free(t);
  CHECK(slurp(d + "/lenient_c.skb") == slurp(d + "/lenient_cli.skb"));
}
