// Every bad input to the C API gives its status code and a message naming the problem, never a crash or
// an exception across the boundary: null pointers, bad settings, a missing, damaged or foreign model
// file, a buffer that is too short, bad maps, unknown motions, bad weights, too small output arrays; the
// C++ API throws skelblend::Error with the same status.
#include <catch2/catch.hpp>
#include <fstream>

#include "io/atomic_file.h"
#include "kernels/cuda_backend.h"
#include "skelblend/skelblend.h"
#include "skelblend/skelblend.hpp"
#include "support/data.h"
#include "tiny_model.h"

namespace {

// The status and message of one C call, attached to the next checks.
struct Outcome {
  sb_status status;
  std::string message;
};
Outcome outcome(sb_status s) {
  Outcome o{s, s == SB_OK ? "" : sb_last_error()};
  UNSCOPED_INFO("status " << s << ": " << o.message);
  return o;
}

void write_plain(const std::string& p, const std::vector<uint8_t>& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  REQUIRE(f.good());
}

}  // namespace

TEST_CASE("api errors: null pointers and bad arguments", "[api]") {
  sb_model* m = reinterpret_cast<sb_model*>(1);  // must be reset to NULL on failure
  Outcome o = outcome(sb_model_open(nullptr, SB_DEVICE_CPU, nullptr, 0, &m));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("[sb_model_open] path is NULL"));
  CHECK(m == nullptr);
  CHECK(outcome(sb_model_open("x.skb", SB_DEVICE_CPU, nullptr, 0, nullptr)).status == SB_ERR_ARGUMENT);
  o = outcome(sb_model_open_buffer(nullptr, 10, "b", SB_DEVICE_CPU, nullptr, 0, &m));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("data is NULL"));
  o = outcome(sb_model_open("x.skb", SB_DEVICE_CPU, nullptr, 2, &m));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("settings is NULL"));
  o = outcome(sb_model_open("x.skb", static_cast<sb_device>(9), nullptr, 0, &m));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("unknown device 9"));
  sb_result* r = nullptr;
  o = outcome(sb_blend(nullptr, "0:10", 0, &r));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("[sb_blend] model is NULL"));
  CHECK(outcome(sb_generate(nullptr, 0, 0, 0, &r)).status == SB_ERR_ARGUMENT);
  CHECK(outcome(sb_reconstruct(nullptr, 0, &r)).status == SB_ERR_ARGUMENT);
  CHECK(outcome(sb_blend_weights(nullptr, nullptr, 1, 0, &r)).status == SB_ERR_ARGUMENT);
  int n = 0;
  CHECK(outcome(sb_model_motion_count(nullptr, &n)).status == SB_ERR_ARGUMENT);
  CHECK(outcome(sb_result_frames(nullptr, &n)).status == SB_ERR_ARGUMENT);
  o = outcome(sb_result_quaternions(nullptr, SB_POSE_FIXED, nullptr, 0));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("result is NULL"));
  sb_model_close(nullptr);  // ignored
  sb_result_free(nullptr);
  // SB_DEVICE_CUDA where it cannot run: a build without CUDA, or one with CUDA on a machine without a
  // usable GPU; the message says which, and it comes before the file is looked at (x.skb does not exist).
  if (!sb::cuda::available()) {
    const std::string why = sb::cuda::compiled() ? "no usable CUDA device" : "built without CUDA";
    m = reinterpret_cast<sb_model*>(1);
    o = outcome(sb_model_open("x.skb", SB_DEVICE_CUDA, nullptr, 0, &m));
    CHECK(o.status == SB_ERR_DEVICE);
    CHECK(m == nullptr);
    CHECK_THAT(o.message, Catch::Contains("[open] device cuda: ") && Catch::Contains(why));
    const char byte = 0;
    o = outcome(sb_model_open_buffer(&byte, 1, "b", SB_DEVICE_CUDA, nullptr, 0, &m));
    CHECK(o.status == SB_ERR_DEVICE);
    skelblend::OpenOptions oo;
    oo.device = skelblend::Device::cuda;
    try {
      skelblend::Model::open("x.skb", oo);
      FAIL("opened on cuda without a GPU");
    } catch (const skelblend::Error& e) {
      CHECK(e.status() == skelblend::Status::device);
      CHECK_THAT(e.what(), Catch::Contains(why));
    }
  }
  sb_device dev = SB_DEVICE_CPU;
  CHECK(outcome(sb_model_device(nullptr, &dev)).status == SB_ERR_ARGUMENT);
  // A failure leaves its message; the version functions work without a model.
  CHECK(std::string(sb_version()) == SKELBLEND_VERSION);
  CHECK(sb_abi_version() == SKELBLEND_ABI_VERSION);
}

TEST_CASE("api errors: missing, damaged and short model files", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& path = sb::test::api_tiny_model(data);
  const std::string d = sb::test::temp_dir();
  sb_model* m = nullptr;
  Outcome o = outcome(sb_model_open((d + "/missing.skb").c_str(), SB_DEVICE_CPU, nullptr, 0, &m));
  CHECK(o.status == SB_ERR_IO);
  CHECK_THAT(o.message, Catch::Contains("missing.skb") && Catch::Contains("cannot open"));

  const std::vector<uint8_t> bytes = sb::io::read_file_bytes(path);
  // Too short: every prefix is truncated (a few lengths across header, entries and the end).
  for (size_t len : {size_t(0), size_t(5), size_t(40), bytes.size() / 2, bytes.size() - 1}) {
    o = outcome(sb_model_open_buffer(bytes.data(), len, "short.skb", SB_DEVICE_CPU, nullptr, 0, &m));
    CHECK(o.status == SB_ERR_MODEL);
    CHECK_THAT(o.message, Catch::Contains("short.skb") && Catch::Contains("truncated"));
    CHECK(m == nullptr);
  }
  // A flipped byte in the payload fails the checksum; a foreign file is not a model.
  std::vector<uint8_t> bad = bytes;
  bad[bad.size() / 2] ^= 0x5a;
  write_plain(d + "/bad.skb", bad);
  o = outcome(sb_model_open((d + "/bad.skb").c_str(), SB_DEVICE_CPU, nullptr, 0, &m));
  CHECK(o.status == SB_ERR_MODEL);
  CHECK_THAT(o.message, Catch::Contains("bad.skb"));
  write_plain(d + "/foreign.skb", std::vector<uint8_t>(200, 'x'));
  o = outcome(sb_model_open((d + "/foreign.skb").c_str(), SB_DEVICE_CPU, nullptr, 0, &m));
  CHECK(o.status == SB_ERR_MODEL);
  CHECK_THAT(o.message, Catch::Contains("not a skelblend model file"));
  // The C++ API: the same status as an exception.
  try {
    skelblend::Model::open_buffer(bytes.data(), 100);
    FAIL("no error");
  } catch (const skelblend::Error& e) {
    CHECK(e.status() == skelblend::Status::bad_model);
    CHECK_THAT(e.what(), Catch::Contains("<memory>") && Catch::Contains("truncated"));
  }
}

TEST_CASE("api errors: bad settings, maps, motions, weights and output arrays", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& path = sb::test::api_tiny_model(data);
  sb_model* m = nullptr;
  const char* training[] = {"stages=3"};
  Outcome o = outcome(sb_model_open(path.c_str(), SB_DEVICE_CPU, training, 1, &m));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("'stages' is a training option"));
  const char* bad_value[] = {"foot_fix=maybe"};
  o = outcome(sb_model_open(path.c_str(), SB_DEVICE_CPU, bad_value, 1, &m));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("foot_fix=maybe") && Catch::Contains("robust | ganimator | off"));
  const char* no_eq[] = {"foot_fix"};
  CHECK(outcome(sb_model_open(path.c_str(), SB_DEVICE_CPU, no_eq, 1, &m)).status == SB_ERR_ARGUMENT);
  const char* skel[] = {"skeleton_from=5"};
  o = outcome(sb_model_open(path.c_str(), SB_DEVICE_CPU, skel, 1, &m));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("skeleton_from=5") && Catch::Contains("2 motions"));

  const char* fast[] = {"foot_fix_iters=5"};
  REQUIRE(outcome(sb_model_open(path.c_str(), SB_DEVICE_CPU, fast, 1, &m)).status == SB_OK);
  sb_result* r = reinterpret_cast<sb_result*>(1);
  o = outcome(sb_blend(m, "walk:10", 0, &r));
  CHECK(o.status == SB_ERR_MAP);
  CHECK_THAT(o.message, Catch::StartsWith("[idmap] token 1 'walk:10'") && Catch::Contains("unknown motion 'walk'"));
  CHECK(r == nullptr);
  o = outcome(sb_blend(m, "0:-5", 0, &r));
  CHECK(o.status == SB_ERR_MAP);
  CHECK_THAT(o.message, Catch::Contains("negative length"));
  o = outcome(sb_blend(m, "{\"segments\": [", 0, &r));
  CHECK(o.status == SB_ERR_MAP);
  CHECK(outcome(sb_blend(m, "", 0, &r)).status == SB_ERR_MAP);
  CHECK(outcome(sb_blend(m, nullptr, 0, &r)).status == SB_ERR_ARGUMENT);

  o = outcome(sb_generate(m, 7, 0, 0, &r));
  CHECK(o.status == SB_ERR_MOTION);
  CHECK_THAT(o.message, Catch::Contains("motion 7 is not in") && Catch::Contains("normal, proud"));
  CHECK(outcome(sb_reconstruct(m, -1, &r)).status == SB_ERR_MOTION);
  int k = -1;
  o = outcome(sb_model_find_motion(m, "angry", &k));
  CHECK(o.status == SB_ERR_MOTION);
  CHECK_THAT(o.message, Catch::Contains("motion 'angry' is not in"));
  REQUIRE(outcome(sb_model_find_motion(m, "proud", &k)).status == SB_OK);
  CHECK(k == 1);
  const char* name = nullptr;
  CHECK(outcome(sb_model_motion_name(m, 2, &name)).status == SB_ERR_MOTION);
  CHECK(outcome(sb_model_joint(m, 0, 99, &name, nullptr, nullptr, nullptr)).status == SB_ERR_ARGUMENT);
  o = outcome(sb_generate(m, 0, 2000000, 0, &r));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("2000000 frames"));

  const std::vector<double> negative = {1, 0, -1, 2, 0.5, 0.5};
  o = outcome(sb_blend_weights(m, negative.data(), 3, 0, &r));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_FALSE(o.message.empty());
  CHECK(outcome(sb_blend_weights(m, negative.data(), 0, 0, &r)).status == SB_ERR_ARGUMENT);
  // Over the map's 100 000-frame limit (docs/id-map.md): refused before the weights are read, so the
  // 6 doubles given for 100 001 frames are never overrun (the limit was 1 000 000 here before).
  o = outcome(sb_blend_weights(m, negative.data(), 100001, 0, &r));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK(r == nullptr);
  CHECK_THAT(o.message, Catch::Contains("[sb_blend_weights] frames must be 1..100000") && Catch::Contains("100001"));
  try {  // the C++ twin: the same limit, before the weights' count is compared
    skelblend::Model::open(path).blend_weights(negative, 100001);
    FAIL("a 100001-frame blend was accepted");
  } catch (const skelblend::Error& e) {
    CHECK(e.status() == skelblend::Status::invalid_argument);
    CHECK_THAT(e.what(), Catch::Contains("100001 frames: the length must be 1..100000"));
  }

  REQUIRE(outcome(sb_blend(m, "0:10", 0, &r)).status == SB_OK);
  std::vector<double> small(10);
  o = outcome(sb_result_quaternions(r, SB_POSE_FIXED, small.data(), small.size()));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK_THAT(o.message, Catch::Contains("needs room for 1240 doubles, got 10"));  // 10 frames x 31 joints x 4
  CHECK(outcome(sb_result_root_positions(r, SB_POSE_RAW, nullptr, 30)).status == SB_ERR_ARGUMENT);
  std::vector<double> room(1240);
  o = outcome(sb_result_quaternions(r, static_cast<sb_pose>(7), room.data(), room.size()));
  CHECK(o.status == SB_ERR_ARGUMENT);  // an unknown pose is an error, not a silent "fixed"
  CHECK_THAT(o.message, Catch::Contains("unknown pose 7"));
  char buf[8];
  size_t n = 0;
  o = outcome(sb_result_text(r, SB_TEXT_BVH, buf, sizeof buf, &n));
  CHECK(o.status == SB_ERR_ARGUMENT);
  CHECK(n > 100);  // the size is still reported
  o = outcome(sb_result_write_bvh(r, SB_POSE_FIXED, "/nonexistent-dir/x.bvh"));
  CHECK(o.status == SB_ERR_IO);
  CHECK_THAT(o.message, Catch::Contains("/nonexistent-dir/x.bvh"));
  sb_result_free(r);
  sb_model_close(m);
}
