// The `inspect` and `convert` verbs end to end through the built binary: exit codes (0 ok, 1 error,
// 2 usage), --lenient, --json, and convert's refusal to overwrite without --force.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "support/cli.h"
#include "support/data.h"

namespace {
using Run = sb::test::CliRun;
Run run(const std::string& args) { return sb::test::run_cli(args); }
}  // namespace

TEST_CASE("io cli: inspect reports, fails on the malformed file, accepts it with --lenient", "[io]") {
  SB_REQUIRE_DATA(dir);
  Run r = run("inspect " + dir + "/ganimator/Xia/normal.bvh");
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("cmu31") && Catch::Contains("LeftToeBase") && Catch::Contains("x0.056444"));
  r = run("inspect --json " + dir + "/ganimator/Joe/Salsa-Dancing-6.bvh");
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::StartsWith("{\"files\":[{") && Catch::Contains("\"family\":\"mixamo24\"") &&
                        Catch::Contains("\"output_frames\":648") && Catch::Contains("\"unit_scale\":0.01"));
  r = run("inspect " + dir + "/_malformed/Boxing_Toes.bvh");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::StartsWith("[bvh]") && Catch::Contains("Frames: says 3069 but 3070"));
  r = run("inspect --lenient " + dir + "/_malformed/Boxing_Toes.bvh");
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("921 frames"));
  CHECK(run("inspect --no-such-flag x.bvh").rc == 2);
  CHECK(run("inspect").rc == 2);
  CHECK(run("inspect /nonexistent/file.bvh").rc == 1);
}

TEST_CASE("io cli: convert writes a 30 fps BVH and never overwrites without --force", "[io]") {
  SB_REQUIRE_DATA(dir);
  const std::string out = sb::test::temp_dir() + "/out.bvh";
  Run r = run("convert " + dir + "/ganimator/Xia/normal.bvh -o " + out + " --rig kept --from 0.5 --to 1.5");
  CHECK(r.rc == 0);
  r = run("inspect --json " + out);
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("\"frames\":31") && Catch::Contains("\"family\":\"cmu31\""));
  r = run("convert " + dir + "/ganimator/Xia/normal.bvh -o " + out);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("exists; pass --force"));
  CHECK(run("convert " + dir + "/ganimator/Xia/normal.bvh -o " + out + " --force").rc == 0);
  CHECK(run("convert " + dir + "/ganimator/Xia/normal.bvh -o " + out + " --force --rig sideways").rc == 2);
  CHECK(run("convert " + dir + "/ganimator/Xia/normal.bvh").rc == 2);
}
