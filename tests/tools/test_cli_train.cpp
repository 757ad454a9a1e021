// `skelblend train` end to end on real shared clips (--iters 2): train -> blend -> inspect; the model
// file is never overwritten without --force; --resume of a finished model; bad clips and options; the
// time report after training.
#include "io/atomic_file.h"
#include "support/cli.h"
#include "support/data.h"

using sb::test::run_cli;

TEST_CASE("cli train: train -> blend -> inspect on real clips", "[tools][slow]") {
  SB_REQUIRE_DATA(dir);
  const std::string d = sb::test::temp_dir(), model = d + "/m.skb";
  const std::string clips = dir + "/ganimator/Xia/normal.bvh@0:40 " + dir + "/ganimator/Xia/proud.bvh@0:36";
  auto r = run_cli("train " + clips + " -o " + model + " --preset quick --iters 2 --set stages=3 --set critic_steps=1");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("model: " + model));
  // Where the time went; two groups (stages 1-2, 3): a save after each, none repeated at the end; a CPU
  // run captures no CUDA graph.
  CHECK_THAT(r.err, Catch::Contains("[train] time: ") && Catch::Contains("set-up ") && Catch::Contains(", 2 saves "));
  CHECK_THAT(r.err, !Catch::Contains("CUDA graph"));
  CHECK(sb::io::path_exists(model + ".log.jsonl"));
  CHECK_THAT(sb::test::slurp(model + ".log.jsonl"), Catch::Contains("\"reconstruction\""));
  r = run_cli("blend " + model + " --map normal:20,ramp:10,proud:20 -o " + d + "/b.bvh");
  CHECK(r.rc == 0);
  CHECK(sb::io::path_exists(d + "/b.bvh"));
  r = run_cli("inspect " + model);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("normal") && Catch::Contains("proud") && Catch::Contains("finished"));
  // Never overwrite without --force; resume of a finished model says so.
  const auto before = sb::io::read_file_bytes(model);
  r = run_cli("train " + clips + " -o " + model + " --iters 2");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("exists") && Catch::Contains("--force"));
  CHECK(sb::io::read_file_bytes(model) == before);
  r = run_cli("train " + clips + " -o " + model + " --resume");
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("already fully trained"));
}

TEST_CASE("cli train: usage and input errors", "[tools][slow]") {
  SB_REQUIRE_DATA(dir);
  const std::string d = sb::test::temp_dir();
  auto r = run_cli("train -o " + d + "/m.skb");
  CHECK(r.rc == 2);
  r = run_cli("train " + dir + "/ganimator/Xia/normal.bvh -o " + d + "/m.skb --set cond_typ=film");
  CHECK(r.rc == 2);  // a bad option value is a usage error, as in every verb
  CHECK_THAT(r.err, Catch::Contains("did you mean 'cond_type'"));
  r = run_cli("train " + dir + "/ganimator/Xia/normal.bvh " + dir + "/bandai-namco-1/dataset-1_run_happy_001.bvh -o " +
              d + "/m.skb --iters 1");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("different skeletons") || Catch::Contains("keeps"));
  r = run_cli("train " + d + "/missing.bvh -o " + d + "/m.skb");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("missing.bvh"));
  CHECK_FALSE(sb::io::path_exists(d + "/m.skb"));
}

TEST_CASE("cli train: Ctrl-C saves a resumable model and exits with 130", "[tools][slow]") {
  SB_REQUIRE_DATA(dir);
  const std::string d = sb::test::temp_dir(), model = d + "/m.skb";
  const std::string clips = dir + "/ganimator/Xia/normal.bvh@0:40 " + dir + "/ganimator/Xia/proud.bvh@0:36";
  // SIGINT after 8 s, well after start-up; 100000 iterations never finish by then.
  const std::string cmd = "timeout --preserve-status -s INT 8 " + std::string(SKELBLEND_BINARY) + " train " + clips +
                          " -o " + model + " --iters 100000 --set stages=2 --quiet >/dev/null 2>" + d + "/err.txt";
  const int st = std::system(cmd.c_str());
  const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  INFO(sb::test::slurp(d + "/err.txt"));
  CHECK(rc == 130);
  CHECK_THAT(sb::test::slurp(d + "/err.txt"), Catch::Contains("interrupted: saved") && Catch::Contains("--resume"));
  REQUIRE(sb::io::path_exists(model));
  auto r = run_cli("inspect " + model);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("in progress"));
}
