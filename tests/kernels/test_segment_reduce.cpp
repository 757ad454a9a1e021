// Kernel-level tests of the per-channel segment sums and their broadcast (kernels/segment_reduce.h),
// called directly on raw arrays: hand-built ragged tables (segments of length 1 and 0, C = 1), random
// tables against a naive loop in the kernel's documented order (each row left to right, then the
// segments in order: bit for bit), the adjoint identity <S x, v> = <x, S^T v> in float64, and identical
// bits for 1, 2 and 3 threads.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/segment_reduce.h"

#include "support/kernel_test.h"

using namespace sb::kern;
using namespace sb::test;

namespace {

template <class T>
std::vector<T> seg_sum(int64_t C, const Seg& s, bool per_segment, const std::vector<T>& x) {
  std::vector<T> y(static_cast<size_t>(per_segment ? s.count() * C : C), T(-7));
  segment_channel_sum<T>(C, s.view(), per_segment, x.data(), y.data());
  return y;
}
template <class T>
std::vector<T> seg_bcast(int64_t C, const Seg& s, bool per_segment, const std::vector<T>& v) {
  std::vector<T> x(static_cast<size_t>(C * s.total()), T(-7));
  segment_channel_broadcast<T>(C, s.view(), per_segment, v.data(), x.data());
  return x;
}

template <class T>
std::vector<T> naive_sum(int64_t C, const Seg& s, bool per_segment, const std::vector<T>& x) {
  std::vector<T> rows(static_cast<size_t>(s.count() * C));
  for (int64_t k = 0; k < s.count(); ++k)
    for (int64_t c = 0; c < C; ++c) {
      T acc = 0;
      for (int64_t t = 0; t < s.len[k]; ++t) acc += x[C * s.start[k] + c * s.len[k] + t];
      rows[k * C + c] = acc;
    }
  if (per_segment) return rows;
  std::vector<T> y(static_cast<size_t>(C), T(0));
  for (int64_t c = 0; c < C; ++c)
    for (int64_t k = 0; k < s.count(); ++k) y[c] += rows[k * C + c];
  return y;
}

}  // namespace

TEST_CASE("segment_reduce: hand-built sums over ragged segments of lengths 2, 1 and 3", "[kernels]") {
  const Seg s({2, 1, 3});
  // C = 2: segment 0 is (2 x 2), segment 1 (2 x 1), segment 2 (2 x 3).
  const std::vector<double> x = {1, 2, 3, 4, /**/ 5, 6, /**/ 7, 8, 9, 10, 11, 12};
  CHECK(seg_sum(2, s, true, x) == std::vector<double>{3, 7, 5, 6, 24, 33});
  CHECK(seg_sum(2, s, false, x) == std::vector<double>{32, 46});
  CHECK(seg_bcast(2, s, true, std::vector<double>{1, 2, 3, 4, 5, 6}) ==
        std::vector<double>{1, 1, 2, 2, 3, 4, 5, 5, 5, 6, 6, 6});
  CHECK(seg_bcast(2, s, false, std::vector<double>{-1, 9}) ==
        std::vector<double>{-1, -1, 9, 9, -1, 9, -1, -1, -1, 9, 9, 9});
}

TEST_CASE("segment_reduce: an empty segment sums to 0 and receives nothing, and no segments at all give zeros",
          "[kernels]") {
  const Seg s({2, 0, 1});
  const std::vector<double> x = {1, 2, 3};  // C = 1
  CHECK(seg_sum(1, s, true, x) == std::vector<double>{3, 0, 3});
  CHECK(seg_sum(1, s, false, x) == std::vector<double>{6});
  CHECK(seg_bcast(1, s, true, std::vector<double>{4, 5, 6}) == std::vector<double>{4, 4, 6});
  const Seg none(std::vector<int64_t>{});
  CHECK(seg_sum(3, none, false, std::vector<double>{}) == std::vector<double>{0, 0, 0});
}

TEMPLATE_TEST_CASE("segment_reduce: random ragged tables match the naive loop bit for bit", "[kernels]", float,
                   double) {
  unsigned seed = 300;
  for (const auto& len : std::vector<std::vector<int64_t>>{{1}, {1, 1, 1}, {360, 360}, {72, 1, 97, 3}, {5, 0, 1025}}) {
    for (int64_t C : {1, 7, 174}) {
      const Seg s(len);
      INFO("segments " << len.size() << " first length " << len[0] << " C " << C);
      const auto x = random_vec<TestType>(static_cast<size_t>(C * s.total()), seed++);
      for (bool per : {true, false}) CHECK(same_bits(seg_sum(C, s, per, x), naive_sum(C, s, per, x)));
      // The broadcast is a copy: every frame of (k, c) holds v[k, c] (or v[c]).
      const auto v = random_vec<TestType>(static_cast<size_t>(s.count() * C), seed++);
      const auto b = seg_bcast(C, s, true, v), bt = seg_bcast(C, s, false, v);
      bool all = true;
      for (int64_t k = 0; k < s.count(); ++k)
        for (int64_t c = 0; c < C; ++c)
          for (int64_t t = 0; t < s.len[k]; ++t) {
            const int64_t at = C * s.start[k] + c * s.len[k] + t;
            all = all && b[at] == v[k * C + c] && bt[at] == v[c];
          }
      CHECK(all);
    }
  }
}

TEST_CASE("segment_reduce: the broadcast is the adjoint of the sum (<S x, v> = <x, S^T v>)", "[kernels]") {
  const Seg s({4, 1, 9, 2});
  const int64_t C = 5;
  const auto x = random_vec<double>(static_cast<size_t>(C * s.total()), 320);
  for (bool per : {true, false}) {
    const auto v = random_vec<double>(static_cast<size_t>(per ? s.count() * C : C), per ? 321 : 322);
    const auto Sx = seg_sum(C, s, per, x), Stv = seg_bcast(C, s, per, v);
    CHECK(std::abs(dot(Sx, v) - dot(x, Stv)) <= 1e-13 * abs_dot(x, Stv));
  }
}

TEST_CASE("segment_reduce: sums and broadcasts give identical bits for 1, 2 and 3 threads", "[kernels]") {
  const Seg s({360, 1, 72, 97, 3});
  const int64_t C = 174;
  const auto x = random_vec<float>(static_cast<size_t>(C * s.total()), 330);
  const auto v = random_vec<float>(static_cast<size_t>(C * s.count()), 331);
  auto run = [&] {
    return std::vector<std::vector<float>>{seg_sum(C, s, true, x), seg_sum(C, s, false, x), seg_bcast(C, s, true, v),
                                           seg_bcast(C, s, false, v)};
  };
  check_same_bits_for_1_2_3_threads(run);
}
