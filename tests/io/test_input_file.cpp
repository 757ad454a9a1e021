// io/input_file: special files are refused at once (never a blocking open or an endless read), sizes are
// bounded, UTF-16/UTF-32 text is named; and the readers that use it (BVH, JSON map, model file) say so
// in their own words. (The BVH nesting bound and '+-1' are in test_bvh_fuzz.cpp.)
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <functional>

#include "base/check.h"
#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/checkpoint.h"
#include "io/input_file.h"
#include "model/infer/idmap.h"
#include "support/cli.h"
#include "support/data.h"
#include "support/files.h"

using namespace sb;
using sb::test::error_of;
using sb::test::put_file;

namespace {

const char* kTinyBvh =
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n End Site\n {\n  OFFSET 0 1 0\n"
    " }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 0 0\n1 0 0\n";

}  // namespace

TEST_CASE("input file: FIFOs, directories and devices are refused at once", "[io][inputs]") {
  const std::string d = sb::test::temp_dir(), fifo = d + "/pipe";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  // No writer ever comes: an open(2) without the check would block this test forever.
  CHECK(error_of([&] { io::read_input_file(fifo, 100, "io", "a file"); }) ==
        "[io] " + fifo + ": is a FIFO, not a regular file");
  CHECK(error_of([&] { io::read_input_file(d, 100, "io", "a file"); }) ==
        "[io] " + d + ": is a directory, not a regular file");
  CHECK(error_of([] { io::read_input_file("/dev/zero", 100, "io", "a file"); }) ==
        "[io] /dev/zero: is a character device, not a regular file");
  CHECK_THAT(error_of([&] { io::read_input_file(d + "/missing", 100, "io", "a file"); }),
             Catch::StartsWith("[io] " + d + "/missing: cannot open: No such file"));
  // Through the readers: a BVH, a model file, a JSON map.
  CHECK(error_of([&] { io::read_bvh(fifo); }) == "[bvh] " + fifo + ": is a FIFO, not a regular file");
  CHECK(error_of([&] { io::read_bvh(d); }) == "[bvh] " + d + ": is a directory, not a regular file");
  CHECK(error_of([] { io::read_bvh("/dev/zero"); }) == "[bvh] /dev/zero: is a character device, not a regular file");
  CHECK(error_of([&] { io::Checkpoint::load(fifo); }) == "[checkpoint] " + fifo + ": is a FIFO, not a regular file");
  model::MapContext ctx;
  ctx.motions = 2;
  const std::string fifo_json = d + "/map.json";
  REQUIRE(::mkfifo(fifo_json.c_str(), 0600) == 0);
  CHECK(error_of([&] { model::read_map_argument(fifo_json, ctx); }) ==
        "[idmap] cannot read the map file " + fifo_json + ": is a FIFO, not a regular file");
  // A FIFO without the .json ending is still a file given as the map, not map text.
  CHECK(error_of([&] { model::read_map_argument(fifo, ctx); }) ==
        "[idmap] cannot read the map file " + fifo + ": is a FIFO, not a regular file");
}

TEST_CASE("input file: sizes are bounded by the format", "[io][inputs]") {
  const std::string d = sb::test::temp_dir(), f = d + "/big.bin";
  put_file(f, std::string(1000, 'x'));
  CHECK(io::read_input_file(f, 1000, "io", "a file").size() == 1000);
  CHECK(error_of([&] { io::read_input_file(f, 999, "io", "a BVH file"); }) ==
        "[io] " + f + ": is 1000 bytes, more than a BVH file may have (999 bytes)");
  // A sparse 2 GiB "BVH" is refused from its size, without reading it.
  const std::string huge = d + "/huge.bvh";
  put_file(huge, "");
  REQUIRE(::truncate(huge.c_str(), off_t{2} << 30) == 0);
  CHECK(error_of([&] { io::read_bvh(huge); }) == "[bvh] " + huge + ": is 2 GiB, more than a BVH file may have (1 GiB)");
  CHECK(io::kMaxModelFileBytes >= (uint64_t{1} << 30));
}

TEST_CASE("input file: UTF-16 is named, a UTF-8 byte-order mark is skipped", "[io][inputs]") {
  const std::string d = sb::test::temp_dir();
  std::string u16le = "\xFF\xFE";
  for (char c : std::string(kTinyBvh)) u16le += std::string{c, '\0'};
  put_file(d + "/le.bvh", u16le);
  CHECK(error_of([&] { io::read_bvh(d + "/le.bvh"); }) ==
        "[bvh] " + d + "/le.bvh: is UTF-16 (little-endian) text; save it as UTF-8 or ASCII");
  std::string u16be = "\xFE\xFF";
  for (char c : std::string(kTinyBvh)) u16be += std::string{'\0', c};
  put_file(d + "/be.bvh", u16be);
  CHECK_THAT(error_of([&] { io::read_bvh(d + "/be.bvh"); }), Catch::Contains("is UTF-16 (big-endian) text"));
  put_file(d + "/nobom.bvh", u16le.substr(2));
  CHECK_THAT(error_of([&] { io::read_bvh(d + "/nobom.bvh"); }),
             Catch::Contains("is UTF-16 (little-endian, no byte-order mark) text"));
  // A UTF-8 BOM is harmless: skipped, with a warning naming it.
  put_file(d + "/bom.bvh", "\xEF\xBB\xBF" + std::string(kTinyBvh));
  const io::BvhData b = io::read_bvh(d + "/bom.bvh");
  CHECK(b.frames == 2);
  REQUIRE(b.warnings.size() == 1);
  CHECK_THAT(b.warnings[0], Catch::Contains("UTF-8 byte-order mark"));
  // JSON maps: the same.
  model::MapContext ctx;
  ctx.motions = 2;
  put_file(d + "/bom.json", "\xEF\xBB\xBF{\"segments\": [{\"motion\": 0, \"frames\": 5}]}");
  CHECK(model::read_map_argument(d + "/bom.json", ctx).frames == 5);
  std::string j16 = "\xFF\xFE";
  for (char c : std::string("{\"segments\": []}")) j16 += std::string{c, '\0'};
  put_file(d + "/u16.json", j16);
  CHECK_THAT(error_of([&] { model::read_map_argument(d + "/u16.json", ctx); }),
             Catch::Contains("is UTF-16 (little-endian) text"));
}
