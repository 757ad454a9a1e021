// Pyramid lengths (SPEC §5 table, short clips, blend_code rate), stage count, inference extension
// (SPEC §9) and the §4 linear resampling.
#include <catch2/catch.hpp>

#include "io/pyramid.h"

using namespace sb::io;
using V = std::vector<int>;

TEST_CASE("io pyramid: SPEC §5 table", "[io]") {
  CHECK(pyramid_lengths(75) == V{15, 20, 26, 34, 45, 60, 75});
  CHECK(pyramid_lengths(150) == V{30, 40, 53, 70, 93, 124, 150});
  CHECK(pyramid_lengths(300) == V{60, 80, 106, 141, 188, 250, 300});
  CHECK(pyramid_lengths(360) == V{72, 96, 128, 170, 226, 301, 360});
  CHECK(pyramid_lengths(600) == V{120, 160, 213, 284, 378, 504, 600});
  CHECK(pyramid_lengths(900) == V{180, 240, 320, 426, 568, 757, 900});
}

TEST_CASE("io pyramid: 7 levels for T in 75..900 except T = 89 (8)", "[io]") {
  for (int T = 75; T <= 900; ++T) {
    INFO("T = " << T);
    CHECK(pyramid_lengths(T).size() == (T == 89 ? 8u : 7u));
  }
  CHECK(pyramid_lengths(89) == V{17, 22, 29, 38, 50, 66, 88, 89});
}

TEST_CASE("io pyramid: short clips give 8-9 levels, S capped by stages, coarsest dropped", "[io]") {
  CHECK(pyramid_lengths(31) == V{6, 8, 10, 13, 17, 22, 29, 31});
  CHECK(pyramid_lengths(19) == V{3, 4, 5, 6, 8, 10, 13, 17, 19});
  CHECK(pyramid_lengths(15) == V{3, 4, 5, 6, 8, 10, 13, 15});
  // The rule gives 8-9 levels for T = 15..34; from 35 to 74 some lengths already give 7 (e.g. 35:
  // 7 9 12 16 21 28 35), so the SPEC's "shorter clips give 8-9" holds for the shortest clips only.
  for (int T = 15; T < 75; ++T) {
    INFO("T = " << T);
    const size_t n = pyramid_lengths(T).size();
    if (T <= 34)
      CHECK((n == 8 || n == 9));
    else
      CHECK((n >= 7 && n <= 8));
  }
  CHECK(pyramid_lengths(35) == V{7, 9, 12, 16, 21, 28, 35});
  CHECK_THROWS_WITH(pyramid_lengths(14), Catch::Contains(">= 3"));
  CHECK(stage_count({75, 31}) == 7);
  CHECK(stage_count({19, 31}, 9) == 8);
  CHECK(stage_count({360}, 5) == 5);
  CHECK(training_levels(19, 7) == V{5, 6, 8, 10, 13, 17, 19});
  CHECK(training_levels(360, 7) == V{72, 96, 128, 170, 226, 301, 360});
}

TEST_CASE("io pyramid: blend_code rate 1.333", "[io]") {
  CHECK(pyramid_lengths(360, PyramidRate::blend_code) == V{72, 95, 126, 167, 222, 295, 360});
}

TEST_CASE("io pyramid: inference lengths (SPEC §9)", "[io]") {
  CHECK(inference_levels(100, 7) == V{20, 26, 34, 45, 60, 80, 100});
  CHECK(inference_levels(19, 7) == V{5, 6, 8, 10, 13, 17, 19});
  // fewer levels than S: extended at the coarse end by floor(3L/4) while L >= 3
  CHECK(inference_levels(75, 9) == V{8, 11, 15, 20, 26, 34, 45, 60, 75});
  CHECK(inference_levels(11, 7) == V{3, 4, 5, 6, 8, 10, 11});
  CHECK_THROWS_WITH(inference_levels(10, 7), Catch::Contains("minimum length is 11"));
}

TEST_CASE("io pyramid: linear resampling, align_corners = False", "[io]") {
  Eigen::MatrixXd x(2, 4);
  x << 0, 1, 2, 3, 10, 20, 30, 40;
  const Eigen::MatrixXd y = resample_frames_linear(x, 2);
  CHECK(y(0, 0) == Approx(0.5));
  CHECK(y(0, 1) == Approx(2.5));
  CHECK(y(1, 1) == Approx(35));
  CHECK((resample_frames_linear(x, 4) - x).norm() == 0.0);
  const Eigen::MatrixXd up = resample_frames_linear(x, 8);  // src_j = 0.5 (j + 0.5) - 0.5, clamped at 0
  CHECK(up(0, 0) == Approx(0.0));
  CHECK(up(0, 1) == Approx(0.25));
  CHECK(up(0, 7) == Approx(3.0));
}
