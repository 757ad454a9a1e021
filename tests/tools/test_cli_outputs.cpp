// What the verbs guarantee about their outputs and inputs (docs/outputs.md), end to end through the
// built binary: train checks MODEL and MODEL.log.jsonl, its inputs, the directory and every stored string
// before it trains; a file created during training is never replaced; a second Ctrl-C never loses the
// model; stale temps of killed runs go; non-regular targets and special inputs are refused; stdout errors
// fail; exit codes and number rules of the flags; the clamp warning and the which-clip message.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <thread>

#include "io/atomic_file.h"
#include "io/json.h"
#include "model/train/training_set.h"
#include "support/child.h"
#include "support/cli.h"
#include "support/data.h"
#include "support/files.h"
#include "tools/clip_arg.h"

using namespace sb;
using sb::test::exit_code;
using sb::test::kTinyTrain;
using sb::test::listing;
using sb::test::put_file;
using sb::test::run_cli;
using sb::test::slurp;
using sb::test::spawn;
using sb::test::tiny_xia_clips;
using sb::test::tiny_xia_model;
using sb::test::wait_until;

namespace {

// Training runs (and its SIGINT handler is long installed) once the log has a line.
auto has_a_line(const std::string& log) {
  return [log] { return slurp(log).find('\n') != std::string::npos; };
}

}  // namespace

TEST_CASE("cli outputs: train checks every output, its inputs and its strings before training", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir(), model = d + "/m.skb";
  // An existing log is not overwritten without --force, and nothing is written.
  put_file(model + ".log.jsonl", "my notes\n");
  auto r = run_cli("train " + tiny_xia_clips(data) + " -o " + model + kTinyTrain);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[train] " + model + ".log.jsonl exists; pass --force"));
  CHECK(slurp(model + ".log.jsonl") == "my notes\n");
  CHECK(listing(d) == std::vector<std::string>{"m.skb.log.jsonl"});
  std::remove((model + ".log.jsonl").c_str());

  // Never over an input, even with --force (train and convert).
  const std::string clip = d + "/walk.bvh";
  put_file(clip, slurp(data + "/ganimator/Xia/normal.bvh"));
  const std::string original = slurp(clip);
  r = run_cli("train " + clip + " -o " + clip + " --force" + kTinyTrain);
  CHECK(r.rc == 1);
  CHECK(r.err == "[train] " + clip + " is the input clip; choose another output name\n");
  r = run_cli("convert " + clip + " -o " + clip + " --force");
  CHECK(r.rc == 1);
  CHECK(r.err == "[convert] " + clip + " is the input file; choose another output name\n");
  CHECK(slurp(clip) == original);

  // -o DIR, a name too long for its temp file, a clip name that is not UTF-8: refused before training
  // (no log is ever started).
  std::filesystem::create_directory(d + "/dir.skb");
  r = run_cli("train " + tiny_xia_clips(data) + " -o " + d + "/dir.skb --force" + kTinyTrain);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("dir.skb is a directory"));
  const std::string longname = d + "/" + std::string(240, 'm') + ".skb";
  r = run_cli("train " + tiny_xia_clips(data) + " -o " + longname + kTinyTrain);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("cannot create files there") && Catch::Contains("too long"));
  const std::string bad_name = d + "/n\xff.bvh";
  put_file(bad_name, original);
  r = run_cli("train '" + bad_name + "@0:30' -o " + model + kTinyTrain);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err,
             Catch::Contains("the model cannot be written, nothing was trained") && Catch::Contains("valid UTF-8"));
  CHECK(listing(d) == std::vector<std::string>{"dir.skb", "n\xff.bvh", "walk.bvh"});

  // Special files as inputs: at once, named.
  const std::string fifo = d + "/f.bvh";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  r = run_cli("train " + fifo + " -o " + model + kTinyTrain);
  CHECK(r.rc == 1);
  CHECK(r.err == "[bvh] " + fifo + ": is a FIFO, not a regular file\n");
  r = run_cli("inspect " + d);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains(d + ": is a directory, not a regular file"));
}

TEST_CASE("cli outputs: non-regular targets, stdout errors, flag numbers and exit codes", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& m = tiny_xia_model(data);
  const std::string d = sb::test::temp_dir();
  // Never over a device, even with --force (as root, a rename would replace the node).
  auto r = run_cli("blend " + m + " --map 0:20 --force --no-foot-fix -o /dev/full");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[blend] /dev/full is a character device; only a regular file can be replaced"));
  struct stat st {};
  REQUIRE(::stat("/dev/full", &st) == 0);
  CHECK(S_ISCHR(st.st_mode));

  // A full or closed stdout is an error.
  const std::string bin = SKELBLEND_BINARY, err = d + "/err.txt";
  int st2 = std::system((bin + " inspect " + m + " >/dev/full 2>" + err).c_str());
  CHECK(exit_code(st2) == 1);
  CHECK_THAT(slurp(err), Catch::Contains("[inspect] cannot write to standard output: No space left on device"));
  st2 = std::system((bin + " inspect " + m + " >&- 2>" + err).c_str());
  CHECK(exit_code(st2) == 1);
  CHECK_THAT(slurp(err), Catch::Contains("standard output is closed"));

  // Usage errors are 2 in every verb, bad option values of train included.
  const std::string o = " -o " + d + "/u.skb";
  CHECK(run_cli("train " + tiny_xia_clips(data) + o + " --iters abc").rc == 2);
  CHECK(run_cli("train " + tiny_xia_clips(data) + o + " --preset nope").rc == 2);
  CHECK(run_cli("train " + tiny_xia_clips(data) + o + " --set lr=+-1").rc == 2);
  CHECK(run_cli("train " + tiny_xia_clips(data) + o + " --seed -1").rc == 2);
  r = run_cli("train " + tiny_xia_clips(data) + o + " --seed 9223372036854775808");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err,
             Catch::StartsWith("[train] --seed 9223372036854775808: a training seed must be 0..9223372036854775807"));
  CHECK_FALSE(io::path_exists(d + "/u.skb"));
  // blend and generate take the whole uint64 range, and nothing else.
  r = run_cli("blend " + m + " --map 0:20 --no-foot-fix --seed 18446744073709551615 -o " + d + "/s.bvh");
  REQUIRE(r.rc == 0);
  CHECK(io::json::parse(slurp(d + "/s.json")).at("seed").number_text() == "18446744073709551615");
  for (const char* bad : {"18446744073709551616", "-1", "+-1", "1e3", " 5"}) {
    r = run_cli("blend " + m + " --map 0:20 --seed '" + std::string(bad) + "' -o " + d + "/t.bvh");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::StartsWith("[blend] --seed expects an integer 0..18446744073709551615"));
  }
  r = run_cli("generate " + m + " --motion 0 --count 2 --seed 18446744073709551615 -o " + d + "/g.bvh");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("would pass 2^64-1"));
  // The documented map limit, with its reason.
  r = run_cli("blend " + m + " --map 0:100001 -o " + d + "/l.bvh");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("exceeds the 100000-frame limit (a blend is held in memory whole"));
  CHECK_FALSE(io::path_exists(d + "/t.bvh"));
  CHECK_FALSE(io::path_exists(d + "/l.bvh"));
}

TEST_CASE("cli outputs: a cut past the end warns, and a too-short clip among several is named", "[tools]") {
  SB_REQUIRE_DATA(data);
  const model::Options o = model::Options::preset("quick");
  const std::string normal = data + "/ganimator/Xia/normal.bvh", proud = data + "/ganimator/Xia/proud.bvh";
  const auto ms = model::load_training_motions(
      {cli::parse_clip_arg(normal + "@0:40"), cli::parse_clip_arg(proud + "@0:99999")}, o, false);
  CHECK(ms[0].clip.warnings.empty());
  REQUIRE(ms[1].clip.warnings.size() == 1);
  CHECK_THAT(ms[1].clip.warnings[0], Catch::StartsWith("[clip] " + proud + ": the cut ends at") &&
                                         Catch::Contains("past the clip's end") && Catch::Contains("clamped"));
  CHECK_THROWS_WITH(model::load_training_motions(
                        {cli::parse_clip_arg(normal + "@0:40"), cli::parse_clip_arg(proud + "@0:10")}, o, false),
                    Catch::StartsWith("[train] " + proud + ": 10 frames at 30 fps is too short to train on"));
}

TEST_CASE("cli outputs: a second Ctrl-C waits for the save, and stale temps of killed runs go", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir(), model = d + "/m.skb", err = d + "/err.txt";
  // The temp file of a killed earlier run of this output (a dead pid, a model file's header), and one
  // that is not ours (kept).
  const std::vector<uint8_t> tiny = io::read_file_bytes(tiny_xia_model(data));
  pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  int st = 0;
  ::waitpid(dead, &st, 0);
  const std::string stale = model + ".tmp." + std::to_string(dead) + ".0";
  put_file(stale, std::string(tiny.begin(), tiny.begin() + 100));
  put_file(model + ".tmp." + std::to_string(dead) + ".1", "my own file");

  std::vector<std::string> args{"train"};
  for (const std::string a : {"@0:40", "@0:36"})
    args.push_back(data + "/ganimator/Xia/" + (a == "@0:40" ? "normal" : "proud") + ".bvh" + a);
  for (const std::string a : {"-o", model.c_str(), "--iters", "100000", "--set", "stages=2", "--quiet"})
    args.push_back(a);
  const pid_t pid = spawn(args, err);
  wait_until(pid, has_a_line(model + ".log.jsonl"));
  // Ctrl-C, then Ctrl-C again and again while it saves, until it exits.
  int rc = 0;
  while (true) {
    ::kill(pid, SIGINT);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (::waitpid(pid, &st, WNOHANG) == pid) {
      rc = exit_code(st);
      break;
    }
  }
  INFO(slurp(err));
  CHECK(rc == 130);
  CHECK_THAT(slurp(err),
             Catch::Contains("Ctrl-C again does not stop the save") && Catch::Contains("interrupted: saved"));
  CHECK(listing(d) ==
        std::vector<std::string>{"err.txt", "m.skb", "m.skb.log.jsonl", "m.skb.tmp." + std::to_string(dead) + ".1"});
  const auto r = run_cli("inspect " + model);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("in progress"));
}

TEST_CASE("cli outputs: a model file created during training is never replaced", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir(), model = d + "/m.skb", err = d + "/err.txt";
  std::vector<std::string> args{
      "train",  data + "/ganimator/Xia/normal.bvh@0:40", "-o", model, "--iters", "100000", "--set", "stages=2",
      "--quiet"};
  const pid_t pid = spawn(args, err);
  wait_until(pid, has_a_line(model + ".log.jsonl"));
  put_file(model, "someone else's file");  // appears while it trains
  ::kill(pid, SIGINT);
  int st = 0;
  REQUIRE(::waitpid(pid, &st, 0) == pid);
  INFO(slurp(err));
  CHECK(exit_code(st) == 1);
  const std::string unsaved = model + ".unsaved." + std::to_string(pid);
  CHECK_THAT(slurp(err), Catch::Contains(model + " exists (it appeared while this command ran)") &&
                             Catch::Contains("the model is saved as " + unsaved + " instead"));
  CHECK(slurp(model) == "someone else's file");
  const auto r = run_cli("inspect " + unsaved);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("in progress"));
}
