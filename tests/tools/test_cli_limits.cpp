// `train` refuses, before any training and without writing anything, what no model can hold or this
// machine cannot run (issue 18 items 2 and 5): a joint name with a NUL, 1 MB long, a 70,000-joint rig, an
// offset beyond the bound after --scale (each named with its file and line by the BVH reader or the clip
// loader, the rules of io/limits.h that the model reader applies too), more clips than a model holds
// (before any clip is read), and a run whose memory estimate exceeds what the process may use.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <string>

#include "support/cli.h"
#include "support/files.h"
#include "support/model_edit.h"

using sb::test::run_cli;

namespace {

// The synthetic 11-joint clip of the model tests with one joint renamed (or its offset changed).
std::string with_joint(const std::string& bvh, const std::string& from, const std::string& to) {
  const size_t p = bvh.find(from);
  REQUIRE(p != std::string::npos);
  return bvh.substr(0, p) + to + bvh.substr(p + from.size());
}

void refused_before_training(const std::string& d, const std::string& clip, const std::string& flags,
                             const std::string& message) {
  const sb::test::CliRun r = run_cli("train " + clip + " -o " + d + "/m.skb --preset quick " + flags);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains(message));
  CHECK(sb::test::listing(d) == std::vector<std::string>{"clip.bvh"});  // no model, no log, no temp
}

}  // namespace

TEST_CASE("cli limits: train refuses clips no model can hold before any training", "[tools][limits]") {
  const std::string d = sb::test::temp_dir(), clip = d + "/clip.bvh";
  const std::string good = sb::test::synthetic_bvh(40, 0);
  // A NUL in a joint name: refused from the first bytes, the line shown escaped (the message goes on).
  sb::test::put_file(clip, with_joint(good, "JOINT Spine", std::string("JOINT Sp\0ine", 12)));
  refused_before_training(d, clip, "", "[bvh] " + clip + ":10: a NUL byte (at offset");
  refused_before_training(d, clip, "", "in '  JOINT Sp\\0ine'): binary data, not BVH text");
  sb::test::put_file(clip, with_joint(good, "JOINT Spine", "JOINT " + std::string(1 << 20, 's')));
  refused_before_training(d, clip, "", "is 1048576 bytes long, at most 1024");
  std::string extra;
  for (int i = 0; i < 70000; ++i) extra += "JOINT x" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n}\n";
  sb::test::put_file(clip, with_joint(good, "  JOINT Spine", extra + "  JOINT Spine"));
  refused_before_training(d, clip, "", "more than 65536 joints (no model holds such a rig)");
  sb::test::put_file(clip, with_joint(good, "OFFSET 0 10 0", "OFFSET 0 1e9 0"));
  refused_before_training(d, clip, "--scale 1000", "[clip] " + clip + ":10: joint 'Spine': its OFFSET is 1e+12 m");
  // The same offset at --scale 1 is a model that trains (and loads: the trial save applies the reader).
  sb::test::put_file(clip, good);
  const sb::test::CliRun ok = run_cli("train " + clip + " -o " + d +
                                      "/m.skb --preset quick --iters 1 --set stages=2 "
                                      "--set group_size=2 --set critic_steps=1 --quiet");
  CHECK(ok.rc == 0);
  CHECK(run_cli("inspect " + d + "/m.skb").rc == 0);
}

TEST_CASE("cli limits: more clips than a model holds are refused before any is read", "[tools][limits]") {
  const std::string d = sb::test::temp_dir();
  std::string clips;
  for (int i = 0; i < 1025; ++i) clips += " " + d + "/c.bvh";  // absent: a read would fail differently
  const sb::test::CliRun r = run_cli("train" + clips + " -o " + d + "/m.skb");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[train] 1025 clips given; a model holds at most 1024"));
  CHECK(sb::test::listing(d).empty());
}

TEST_CASE("cli limits: a run that needs more memory than the process may use is refused up front", "[tools][limits]") {
#if defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer reserves terabytes of shadow address space at start-up, which no ulimit -v admits.
  WARN("skipped under AddressSanitizer: an address-space limit stops the sanitized binary before main()");
  return;
#endif
  const std::string d = sb::test::temp_dir(), clip = d + "/clip.bvh";
  sb::test::put_file(clip, sb::test::synthetic_bvh(3000, 0));
  // 300 MB of address space: enough to start and load the clip, not for the paper preset on 3000 frames.
  const std::string err = d + "/err.txt";
  const std::string cmd = "ulimit -v 300000; " + std::string(SKELBLEND_BINARY) + " train " + clip + " " + clip +
                          " -o " + d + "/m.skb 2>" + err + " >/dev/null";
  const int st = std::system(cmd.c_str());
  const std::string e = sb::test::slurp(err);
  INFO(e);
  CHECK((WIFEXITED(st) ? WEXITSTATUS(st) : -1) == 1);
  CHECK_THAT(e, Catch::Contains("[train] " + d + "/m.skb: this run needs about") &&
                    Catch::Contains("MiB are available (the address-space limit (ulimit -v) less what is in use); "
                                    "nothing was trained"));
  std::remove(err.c_str());
  CHECK(sb::test::listing(d) == std::vector<std::string>{"clip.bvh"});
}
