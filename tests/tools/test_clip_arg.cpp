// The command line's clip syntax (tools/clip_arg.h): cuts in frames at 30 fps or in seconds, the end
// exclusive, and errors that name the argument.
#include <catch2/catch.hpp>

#include <cmath>

#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::cli;

TEST_CASE("clip arguments: cuts in frames and seconds, end exclusive", "[tools]") {
  model::ClipSource c = parse_clip_arg("walk.bvh@60:240");
  CHECK(c.name == "walk");
  CHECK(std::abs(*c.from_s - 2.0) < 1e-12);
  CHECK(*c.to_s < 8.0);
  CHECK(*c.to_s > 8.0 - 1.0 / 30.0);
  model::ClipSource s = parse_clip_arg("dir/salsa.bvh@2s:8s");
  CHECK(s.name == "salsa");
  CHECK(std::abs(*s.from_s - 2.0) < 1e-12);
  CHECK_THROWS_WITH(parse_clip_arg("walk.bvh@8:2"), Catch::Contains("ends before it starts"));
  CHECK_THROWS_WITH(parse_clip_arg("walk.bvh@abc:2"), Catch::Contains("'abc' is not a time"));
  CHECK_THROWS_WITH(parse_clip_arg("walk.bvh@60"), Catch::Contains("PATH@FROM:TO"));
}
