// The run-level guarantees of docs/outputs.md end to end through the built binary: the training log is never written
// through a link; no verb writes over a file it reads (the map, the sidecar, a hard or symbolic link to an input), with
// or without --force; SIGTERM and SIGHUP stop train like Ctrl-C (saved, resumable, exit 128 + signo), and a second
// signal during the save neither breaks it nor leaves temp files; a signal to the other verbs removes their temp files
// and partial outputs; a failed run (stdout on /dev/full, a foreign file that appears between two outputs of a series)
// leaves none of its outputs, and a train that fails before its first save removes the log it created; `view --png`
// runs the browser in a process group that dies with skelblend, within a time limit, and writes page and sheet together
// or neither. Signals go to child processes of the test; SIGSTOP holds a child at the moment under test.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "io/atomic_file.h"
#include "support/child.h"
#include "support/cli.h"
#include "support/data.h"
#include "support/files.h"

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
using sb::test::wait_exit;
using sb::test::wait_until;

namespace {

std::vector<std::string> temps_in(const std::string& dir) {
  std::vector<std::string> t;
  for (const auto& n : listing(dir))
    if (n.find(".tmp.") != std::string::npos) t.push_back(n);
  return t;
}

bool is_symlink(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISLNK(st.st_mode);
}

// A process that is gone or a zombie (killed, not yet reaped by whoever inherited it).
bool process_gone(long pid) {
  const std::string stat = slurp("/proc/" + std::to_string(pid) + "/stat");
  if (stat.empty()) return true;
  const auto p = stat.rfind(')');
  return p != std::string::npos && p + 2 < stat.size() && stat[p + 2] == 'Z';
}

std::vector<std::string> train_args(const std::string& data, const std::string& model) {
  return {"train",
          data + "/ganimator/Xia/normal.bvh@0:40",
          data + "/ganimator/Xia/proud.bvh@0:36",
          "-o",
          model,
          "--iters",
          "100000",
          "--set",
          "stages=2",
          "--quiet"};
}

}  // namespace

TEST_CASE("cli signals: the training log is never written through a link", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir(), victim = d + "/victim.skb", model = d + "/L.skb";
  const std::string log = model + ".log.jsonl";
  put_file(victim, "precious model");
  REQUIRE(::symlink(victim.c_str(), log.c_str()) == 0);
  // --force replaces the link, never its target.
  auto r = run_cli("train " + tiny_xia_clips(data) + " -o " + model + " --force" + kTinyTrain);
  REQUIRE(r.rc == 0);
  CHECK(slurp(victim) == "precious model");
  CHECK_FALSE(is_symlink(log));
  CHECK_THAT(slurp(log), Catch::StartsWith("{\"group\":"));
  // --resume refuses a log that is a link (before any work), and leaves the link's target alone.
  std::remove(log.c_str());
  REQUIRE(::symlink(victim.c_str(), log.c_str()) == 0);
  r = run_cli("train " + tiny_xia_clips(data) + " -o " + model + " --resume --quiet");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[train] " + log +
                                      " is a symbolic link; --resume appends to the log and "
                                      "never through a link"));
  CHECK(slurp(victim) == "precious model");
  CHECK(is_symlink(log));
  // A hard link shares the target's data: refused for --resume, replaced by --force.
  std::remove(log.c_str());
  REQUIRE(::link(victim.c_str(), log.c_str()) == 0);
  r = run_cli("train " + tiny_xia_clips(data) + " -o " + model + " --resume --quiet");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("has 2 hard links; --resume does not append"));
  r = run_cli("train " + tiny_xia_clips(data) + " -o " + model + " --force" + kTinyTrain);
  REQUIRE(r.rc == 0);
  CHECK(slurp(victim) == "precious model");
}

TEST_CASE("cli signals: no verb writes over a file it reads, with or without --force", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& m = tiny_xia_model(data);
  const std::string d = sb::test::temp_dir(), map = d + "/s3.json",
                    map_text =
                        "{\"segments\": [{\"motion\": 0, "
                        "\"frames\": 20}]}\n";
  put_file(map, map_text);
  // blend: the map file would become the sidecar of s3.bvh (by name, through a symbolic link, a hard link).
  REQUIRE(::symlink(map.c_str(), (d + "/ln.json").c_str()) == 0);
  REQUIRE(::link(map.c_str(), (d + "/hl.json").c_str()) == 0);
  for (const std::string out : {"s3", "ln", "hl"}) {
    const auto r = run_cli("blend " + m + " --map " + map + " --no-foot-fix -o " + d + "/" + out + ".bvh --force");
    CHECK(r.rc == 1);
    CHECK_THAT(r.err, Catch::StartsWith("[blend] " + d + "/" + out +
                                        ".json is an input of this command (the map "
                                        "file); choose another output name"));
  }
  CHECK(slurp(map) == map_text);
  CHECK(listing(d) == std::vector<std::string>{"hl.json", "ln.json", "s3.json"});
  // eval: the map as the report.
  auto r = run_cli("eval " + m + " --map " + map + " --samples 1 --json " + map + " --force");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[eval] " + map + " is the map file; choose another output name"));
  CHECK(slurp(map) == map_text);
  // view: the sidecar it reads beside the motion as its page.
  REQUIRE(run_cli("blend " + m + " --map 0:20 --no-foot-fix -o " + d + "/vb.bvh").rc == 0);
  const std::string sidecar = slurp(d + "/vb.json");
  r = run_cli("view " + d + "/vb.bvh -o " + d + "/vb.json --force");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[view] " + d + "/vb.json is the sidecar of " + d + "/vb.bvh; choose another"));
  CHECK(slurp(d + "/vb.json") == sidecar);
  // eval --motion: an --against clip (through a hard link) as the report.
  REQUIRE(::link((d + "/vb.bvh").c_str(), (d + "/against.json").c_str()) == 0);
  const std::string clip = slurp(d + "/vb.bvh");
  r = run_cli("eval --motion " + d + "/vb.bvh --against " + d + "/vb.bvh --json " + d + "/against.json --force");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("against.json is the input clip; choose another output name"));
  CHECK(slurp(d + "/vb.bvh") == clip);
  // crossfade: the map file as its output.
  r = run_cli("crossfade " + d + "/vb.bvh " + d + "/vb.bvh --map " + map + " -o " + map + " --force");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[crossfade] " + map + " is the map file; choose another output name"));
  CHECK(slurp(map) == map_text);
}

TEST_CASE("cli signals: SIGTERM and SIGHUP stop train like Ctrl-C: saved, resumable, exit 128 + signo",
          "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  for (const int sig : {SIGTERM, SIGHUP}) {
    const std::string d = sb::test::temp_dir(), model = d + "/m.skb", err = d + "/err.txt";
    const pid_t pid = spawn(train_args(data, model), err);
    wait_until(pid, [&] { return slurp(model + ".log.jsonl").find('\n') != std::string::npos; });
    ::kill(pid, sig);
    const int rc = wait_exit(pid);
    INFO("signal " << sig << ": " << slurp(err));
    CHECK(rc == 128 + sig);
    CHECK_THAT(slurp(err), Catch::Contains(std::string("[train] ") + (sig == SIGTERM ? "SIGTERM" : "SIGHUP") +
                                           ": stopping after the current iteration to save a resumable model") &&
                               Catch::Contains("interrupted: saved " + model));
    CHECK(listing(d) == std::vector<std::string>{"err.txt", "m.skb", "m.skb.log.jsonl"});
    const auto r = run_cli("inspect " + model);
    CHECK(r.rc == 0);
    CHECK_THAT(r.out, Catch::Contains("in progress"));
  }
}

TEST_CASE("cli signals: Ctrl-C, then SIGTERM and SIGHUP during the save, leave the saved model and no temp file",
          "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir(), model = d + "/t.skb", err = d + "/err.txt";
  const pid_t pid = spawn(train_args(data, model), err);
  wait_until(pid, [&] { return slurp(model + ".log.jsonl").find('\n') != std::string::npos; });
  ::kill(pid, SIGINT);
  // Acknowledged (so it is the first signal), then SIGTERM and SIGHUP while it stops and saves.
  wait_until(pid, [&] {
    return slurp(err).find("[train] Ctrl-C (SIGINT): stopping after the current iteration") != std::string::npos;
  });
  int st = 0, rc = 0;
  for (int i = 0;; ++i) {
    ::kill(pid, i % 2 ? SIGHUP : SIGTERM);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (::waitpid(pid, &st, WNOHANG) == pid) {
      rc = exit_code(st);
      break;
    }
  }
  INFO(slurp(err));
  CHECK(rc == 130);
  CHECK_THAT(slurp(err),
             Catch::Contains("Ctrl-C again does not stop the save") && Catch::Contains("interrupted: saved"));
  CHECK(listing(d) == std::vector<std::string>{"err.txt", "t.skb", "t.skb.log.jsonl"});
  const auto r = run_cli("inspect " + model);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("in progress"));
}

TEST_CASE("cli signals: a train that fails before its first save removes the log it created, so the rerun runs",
          "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string d = sb::test::temp_dir(), model = d + "/m.skb", log = model + ".log.jsonl", err = d + "/err.txt";
  const pid_t pid = spawn(train_args(data, model), err);
  wait_until(pid, [&] { return slurp(log).find('\n') != std::string::npos; });
  // Every temp name the first save can take ("<model>.tmp.<pid>.<n>", io/atomic_file.h) is a directory
  // now, so that save fails: the run ends with an error before any model of it exists.
  std::vector<std::string> blockers;
  for (int n = 0; n < 64; ++n) {
    blockers.push_back("m.skb.tmp." + std::to_string(pid) + "." + std::to_string(n));
    REQUIRE(::mkdir((d + "/" + blockers.back()).c_str(), 0755) == 0);
  }
  ::kill(pid, SIGINT);
  const int rc = wait_exit(pid);
  INFO(slurp(err));
  CHECK(rc == 1);
  CHECK_THAT(slurp(err), !Catch::Contains("interrupted: saved") && Catch::Contains(model + ".tmp."));
  // The log it created is gone with the failed run; nothing else of it is left.
  std::vector<std::string> left{"err.txt"};
  left.insert(left.end(), blockers.begin(), blockers.end());
  std::sort(left.begin(), left.end());
  CHECK(listing(d) == left);
  for (const auto& b : blockers) ::rmdir((d + "/" + b).c_str());
  // The same output again, without --force: not blocked by a stale log.
  const auto r = run_cli("train " + tiny_xia_clips(data) + " -o " + model + kTinyTrain);
  CHECK(r.rc == 0);
  CHECK(listing(d) == std::vector<std::string>{"err.txt", "m.skb", "m.skb.log.jsonl"});
}

TEST_CASE("cli signals: a signal to blend or convert while temp files exist leaves no file of the run",
          "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& m = tiny_xia_model(data);
  struct Case {
    std::vector<std::string> args;  // the output is d + "/o.bvh"
    int sig;
  };
  const std::string clip = data + "/ganimator/Joe/Walk-In-Circle.bvh";
  const std::vector<Case> cases{
      {{"blend", m, "--map", "0:6000,ramp:20,1:6000", "--no-foot-fix", "--keep-raw"}, SIGINT},
      {{"blend", m, "--map", "0:6000", "--no-foot-fix", "--keep-raw"}, SIGTERM},
      {{"convert", clip}, SIGHUP},
  };
  const std::string logs = sb::test::temp_dir();
  for (const Case& c : cases) {
    INFO(c.args[0] << " with signal " << c.sig);
    bool caught = false;
    for (int attempt = 0; attempt < 30 && !caught; ++attempt) {
      const std::string d = sb::test::temp_dir(), err = logs + "/" + std::to_string(attempt) + ".err";
      std::vector<std::string> args = c.args;
      args.push_back("-o");
      args.push_back(d + "/o.bvh");
      const pid_t pid = spawn(args, err);
      // Held by SIGSTOP at the first look that finds a temp file; then the signal under test.
      int st = 0;
      bool done = false;
      while (!done) {
        ::kill(pid, SIGSTOP);
        if (::waitpid(pid, &st, WUNTRACED) == pid && !WIFSTOPPED(st)) {
          done = true;  // it finished before a temp was seen: try again
          break;
        }
        if (!temps_in(d).empty()) {
          caught = true;
          ::kill(pid, c.sig);
          ::kill(pid, SIGCONT);
          const int rc = wait_exit(pid);
          INFO(slurp(err));
          CHECK(rc == 128 + c.sig);
          CHECK(listing(d).empty());
          CHECK_THAT(slurp(err), Catch::Contains("nothing of this run is kept"));
          done = true;
          break;
        }
        ::kill(pid, SIGCONT);
        std::this_thread::sleep_for(std::chrono::microseconds(300));
      }
    }
    CHECK(caught);
  }
}

TEST_CASE("cli signals: a run that fails leaves none of its outputs (stdout full, a file appearing mid-series)",
          "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& m = tiny_xia_model(data);
  const std::string d = sb::test::temp_dir(), err = sb::test::temp_dir() + "/err.txt";
  // The report cannot be written: exit 1 and the three outputs are gone again.
  const std::string cmd = std::string(SKELBLEND_BINARY) + " blend " + m + " --map 0:20 --no-foot-fix -o " + d +
                          "/b.bvh >/dev/full 2>" + err;
  CHECK(exit_code(std::system(cmd.c_str())) == 1);
  CHECK_THAT(slurp(err), Catch::Contains("[blend] cannot write to standard output") &&
                             Catch::Contains("removed the 3 output file(s) this run had written"));
  CHECK(listing(d).empty());
  // generate --count 4: a foreign file takes the last set's name after the first set landed.
  const pid_t pid = spawn(
      {"generate", m, "--motion", "0", "--count", "4", "--frames", "3000", "--no-foot-fix", "-o", d + "/g.bvh"}, err);
  wait_until(pid, [&] { return io::path_exists(d + "/g_000.contacts.csv"); });
  ::kill(pid, SIGSTOP);
  put_file(d + "/g_003.json", "someone else's");
  ::kill(pid, SIGCONT);
  const int rc = wait_exit(pid);
  INFO(slurp(err));
  CHECK(rc == 1);
  CHECK_THAT(slurp(err), Catch::Contains(d + "/g_003.json exists (it appeared while this command ran)") &&
                             Catch::Contains("removed the"));
  CHECK(listing(d) == std::vector<std::string>{"g_003.json"});
  CHECK(slurp(d + "/g_003.json") == "someone else's");
}

TEST_CASE("cli signals: view --png kills the browser's whole process group, on a signal and after its time limit",
          "[tools][viewer]") {
  SB_REQUIRE_DATA(data);
  if (!io::path_exists(std::string(SKELBLEND_SOURCE_DIR) + "/viewer/node_modules/three/package.json")) {
    WARN("skipped: three.js not installed (npm ci --prefix viewer)");
    return;
  }
  const std::string d = sb::test::temp_dir(), fake = d + "/chromium", err = d + "/err.txt";
  // A browser that hangs, with a helper process in its group, and says who they are.
  put_file(fake, "#!/bin/sh\necho \"$@\" > " + d + "/args.txt\nsleep 300 &\necho $! > " + d + "/pids.tmp\necho $$ >> " +
                     d + "/pids.tmp\nmv " + d + "/pids.tmp " + d + "/pids.txt\nwait\n");
  REQUIRE(::chmod(fake.c_str(), 0755) == 0);
  const std::string bvh = d + "/x.bvh";
  put_file(bvh, slurp(data + "/ganimator/Xia/normal.bvh"));
  auto check_cleaned = [&] {
    std::ifstream in(d + "/pids.txt");
    long p = 0;
    int n = 0;
    while (in >> p) {
      ++n;
      CHECK(process_gone(p));
    }
    CHECK(n == 2);
    const std::string args = slurp(d + "/args.txt");
    const auto at = args.find("--user-data-dir=");
    REQUIRE(at != std::string::npos);
    const std::string profile = args.substr(at + 16, args.find(' ', at) - at - 16);
    CHECK_FALSE(io::path_exists(std::filesystem::path(profile).parent_path().string()));
    CHECK(listing(d) == std::vector<std::string>{"args.txt", "chromium", "err.txt", "pids.txt", "x.bvh"});
  };
  for (const int sig : {SIGTERM, SIGINT}) {
    INFO("signal " << sig);
    std::remove((d + "/pids.txt").c_str());
    const pid_t pid = spawn({"view", bvh, "--png", d + "/x.png"}, err, {"SKELBLEND_CHROMIUM=" + fake});
    wait_until(pid, [&] { return io::path_exists(d + "/pids.txt"); });
    ::kill(pid, sig);
    CHECK(wait_exit(pid, std::chrono::seconds(20)) == 128 + sig);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    check_cleaned();
  }
  // The time limit: the run fails, names the limit, and leaves nothing (no page without its sheet).
  std::remove((d + "/pids.txt").c_str());
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid =
      spawn({"view", bvh, "--png", d + "/x.png"}, err, {"SKELBLEND_CHROMIUM=" + fake, "SKELBLEND_CHROMIUM_TIMEOUT=1"});
  CHECK(wait_exit(pid, std::chrono::seconds(30)) == 1);
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(15));
  CHECK_THAT(slurp(err), Catch::Contains("did not finish rendering " + d + "/x.html within 1 s") &&
                             Catch::Contains("30 s + 10 s per MiB"));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  check_cleaned();
}
