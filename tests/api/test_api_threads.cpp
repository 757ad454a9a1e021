// One model handle, many threads: 8 threads each running their own blend (different maps and seeds) on
// one open model give exactly the bytes of the same 8 requests run one after another, through the C API.
#include <catch2/catch.hpp>
#include <thread>

#include "skelblend/skelblend.h"
#include "support/data.h"
#include "tiny_model.h"

namespace {

std::string blend_text(const sb_model* m, const std::string& map, uint64_t seed, sb_status* status) {
  sb_result* r = nullptr;
  *status = sb_blend(m, map.c_str(), seed, &r);
  if (*status != SB_OK) return sb_last_error();
  size_t n = 0;
  sb_result_text(r, SB_TEXT_BVH, nullptr, 0, &n);
  std::string text(n + 1, '\0');
  *status = sb_result_text(r, SB_TEXT_BVH, &text[0], text.size(), &n);
  text.resize(n);
  int frames = 0, joints = 0;  // the array readers run concurrently too
  sb_result_frames(r, &frames);
  sb_result_joint_count(r, &joints);
  std::vector<double> q(static_cast<size_t>(frames) * joints * 4);
  if (sb_result_quaternions(r, SB_POSE_FIXED, q.data(), q.size()) != SB_OK) *status = SB_ERR_INTERNAL;
  sb_result_free(r);
  return text;
}

}  // namespace

TEST_CASE("api threads: 8 concurrent blends on one handle = 8 serial blends", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& path = sb::test::api_tiny_model(data);
  const char* settings[] = {"foot_fix_iters=30"};
  sb_model* m = nullptr;
  REQUIRE(sb_model_open(path.c_str(), SB_DEVICE_CPU, settings, 1, &m) == SB_OK);
  constexpr int kThreads = 8;
  auto map_of = [](int i) {
    return std::to_string(i % 2) + ":" + std::to_string(15 + i) + ",ramp:6," + std::to_string(1 - i % 2) + ":20";
  };
  std::vector<std::string> serial(kThreads), parallel(kThreads);
  std::vector<sb_status> ss(kThreads), ps(kThreads);
  for (int i = 0; i < kThreads; ++i) serial[i] = blend_text(m, map_of(i), 100 + i, &ss[i]);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i)
    threads.emplace_back([&, i] { parallel[i] = blend_text(m, map_of(i), 100 + i, &ps[i]); });
  for (auto& t : threads) t.join();
  for (int i = 0; i < kThreads; ++i) {
    INFO("request " << i << ": " << map_of(i));
    REQUIRE(ss[i] == SB_OK);
    CHECK(ps[i] == SB_OK);
    CHECK(parallel[i] == serial[i]);
  }
  CHECK(serial[0] != serial[2]);  // different seeds: the comparison is not between identical texts
  sb_model_close(m);
}
