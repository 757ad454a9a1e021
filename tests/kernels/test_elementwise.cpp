// Kernel-level tests of the elementwise family (kernels/elementwise.h), called directly on raw arrays:
// every unary formula on hand-picked values, unary/binary/where/copy_strided against naive index loops
// (broadcast and transposed strides, 0-d and size-1 shapes, sizes that cross the kernels' 2^14-element
// work items in the middle of a row), the concatenation copy, float <-> double conversion, the
// non-finite count, and identical bits for 1, 2 and 3 threads (each element is computed once).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "kernels/elementwise.h"
#include "kernels/elementwise_formulas.h"

#include "support/kernel_test.h"

using namespace sb::kern;
using namespace sb::test;

namespace {

int64_t numel(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (auto v : shape) n *= v;
  return n;
}
// The element offset of flat index i of `shape` under `strides`, by plain division.
int64_t offset_of(int64_t i, const std::vector<int64_t>& shape, const std::vector<int64_t>& strides) {
  int64_t off = 0;
  for (int d = static_cast<int>(shape.size()) - 1; d >= 0; --d) {
    off += (i % shape[d]) * strides[d];
    i /= shape[d];
  }
  return off;
}
// How many elements an operand with these strides spans (its largest offset + 1).
int64_t extent(const std::vector<int64_t>& shape, const std::vector<int64_t>& strides) {
  int64_t last = 0;
  for (size_t d = 0; d < shape.size(); ++d) last += (shape[d] - 1) * strides[d];
  return last + 1;
}

template <class T>
std::vector<T> run_binary(BinaryOp op, const std::vector<int64_t>& shape, const std::vector<T>& a,
                          const std::vector<int64_t>& sa, const std::vector<T>& b, const std::vector<int64_t>& sb_) {
  std::vector<T> out(static_cast<size_t>(numel(shape)), T(-7));
  binary<T>(op, static_cast<int>(shape.size()), shape.data(), a.data(), sa.data(), b.data(), sb_.data(), out.data());
  return out;
}

// One strided case: a shape and the strides of a and b (0 where broadcast).
struct StridedCase {
  std::vector<int64_t> shape, sa, sb;
};

std::vector<StridedCase> strided_cases() {
  return {
      {{}, {}, {}},                                // 0-d: one element
      {{1}, {1}, {1}},                             // size 1
      {{7}, {1}, {0}},                             // b a scalar broadcast along the row
      {{2, 3, 4}, {12, 4, 1}, {0, 1, 0}},          // b (1, 3, 1)
      {{2, 3, 4}, {1, 2, 6}, {12, 4, 1}},          // a a transposed (permuted) view
      {{3, 1, 5}, {5, 5, 1}, {0, 0, 1}},           // a size-1 middle axis
      {{4, 7001}, {7001, 1}, {1, 0}},              // 28004 elements: the 2^14 cut is mid-row
      {{5, 3, 1111}, {3333, 1111, 1}, {1, 0, 5}},  // odd sizes, a strided row in b
      {{2, 16385}, {1, 2}, {16385, 1}},            // column-major a, rows longer than a work item
      // Axes the kernels merge before walking (kernels/cpu/elementwise.cpp, Coalesced):
      {{2, 3, 4}, {12, 4, 1}, {12, 4, 1}},                    // both contiguous: one run
      {{2, 3, 4}, {12, 4, 1}, {3, 1, 0}},                     // b (2, 3, 1): the outer two axes merge
      {{3, 5}, {1, 0}, {5, 1}},                               // a broadcast along the row, b contiguous
      {{2, 1, 3, 1, 4}, {12, 12, 4, 4, 1}, {0, 0, 1, 1, 0}},  // size-1 axes between mergeable ones
      {{3, 2, 5000}, {10000, 5000, 1}, {0, 0, 1}},            // merged rows cross the 2^14 cut
  };
}

}  // namespace

TEST_CASE("elementwise: every unary formula on hand-picked values", "[kernels]") {
  struct Case {
    UnaryOp op;
    double p;
    std::vector<double> x, want;
  };
  const double s = 1.0 / (1.0 + std::exp(-2.0));  // sigmoid(2)
  const std::vector<Case> cases = {
      {UnaryOp::Neg, 0, {1.5, -2, 0}, {-1.5, 2, 0}},       {UnaryOp::Abs, 0, {-3, 2.5, 0}, {3, 2.5, 0}},
      {UnaryOp::Exp, 0, {0, 1}, {1, std::exp(1.0)}},       {UnaryOp::Log, 0, {1, std::exp(2.0)}, {0, 2}},
      {UnaryOp::Sqrt, 0, {4, 2.25, 0}, {2, 1.5, 0}},       {UnaryOp::Sigmoid, 0, {0, 2, -2}, {0.5, s, 1 - s}},
      {UnaryOp::Tanh, 0, {0, 1}, {0, std::tanh(1.0)}},     {UnaryOp::Square, 0, {-3, 0.5}, {9, 0.25}},
      {UnaryOp::LeakyRelu, 0.2, {2, -2, 0}, {2, -0.4, 0}}, {UnaryOp::LeakyMask, 0.2, {2, -2, 0}, {1, 0.2, 0.2}},
      {UnaryOp::PowScalar, 3, {2, -1}, {8, -1}},           {UnaryOp::PowScalar, 2, {-3}, {9}},
      {UnaryOp::AddScalar, 1.5, {1, -1}, {2.5, 0.5}},      {UnaryOp::MulScalar, -2, {1.5, 0}, {-3, 0}},
      {UnaryOp::RsubScalar, 1, {0.25, 3}, {0.75, -2}},     {UnaryOp::ClampMin, 0.5, {0.25, 0.75}, {0.5, 0.75}},
      {UnaryOp::StepGt, 1, {1, 1.5, -3}, {0, 1, 0}},       {UnaryOp::ReciprocalOrZero, 0, {4, 0, -0.5}, {0.25, 0, -2}},
      {UnaryOp::Sign, 0, {-3, 0, 0.1}, {-1, 0, 1}},
  };
  for (const auto& c : cases) {
    INFO("op " << static_cast<int>(c.op) << " p " << c.p);
    std::vector<double> y(c.x.size(), -7);
    unary<double>(c.op, static_cast<int64_t>(c.x.size()), c.x.data(), y.data(), c.p);
    for (size_t i = 0; i < y.size(); ++i) CHECK(y[i] == Approx(c.want[i]).epsilon(1e-14).margin(1e-300));
    std::vector<float> xf(c.x.begin(), c.x.end()), yf(c.x.size(), -7);
    unary<float>(c.op, static_cast<int64_t>(c.x.size()), xf.data(), yf.data(), c.p);
    for (size_t i = 0; i < yf.size(); ++i) CHECK(yf[i] == Approx(c.want[i]).epsilon(2e-6).margin(1e-30));
  }
}

TEMPLATE_TEST_CASE("elementwise: unary over sizes 0, 1 and across work items matches the formula per element",
                   "[kernels]", float, double) {
  for (int64_t n : {int64_t(0), int64_t(1), int64_t(17), int64_t(3 * 16384 + 5)}) {
    INFO("n " << n);
    const auto x = random_vec<TestType>(static_cast<size_t>(n) + 1, 11);  // one guard element past n
    std::vector<TestType> y(static_cast<size_t>(n) + 1, TestType(-7));
    unary<TestType>(UnaryOp::LeakyRelu, n, x.data(), y.data(), 0.2);
    bool all = true;  // exact arithmetic, so the naive formula gives the same bits
    for (int64_t i = 0; i < n; ++i) all = all && y[i] == (x[i] > 0 ? x[i] : x[i] * TestType(0.2));
    CHECK(all);
    CHECK(y[n] == TestType(-7));  // nothing written past n
  }
}

TEMPLATE_TEST_CASE("elementwise: binary with broadcast and permuted strides matches a naive index loop", "[kernels]",
                   float, double) {
  unsigned seed = 40;
  for (const auto& c : strided_cases()) {
    INFO("ndim " << c.shape.size() << " numel " << numel(c.shape));
    const auto a = random_vec<TestType>(static_cast<size_t>(extent(c.shape, c.sa)), seed++);
    const auto b = random_vec<TestType>(static_cast<size_t>(extent(c.shape, c.sb)), seed++, 0.5, 2.0);
    for (BinaryOp op : {BinaryOp::Add, BinaryOp::Sub, BinaryOp::Mul, BinaryOp::Div}) {
      const auto got = run_binary(op, c.shape, a, c.sa, b, c.sb);
      std::vector<TestType> want(got.size());
      for (int64_t i = 0; i < numel(c.shape); ++i) {
        const TestType va = a[offset_of(i, c.shape, c.sa)], vb = b[offset_of(i, c.shape, c.sb)];
        want[i] = op == BinaryOp::Add   ? va + vb
                  : op == BinaryOp::Sub ? va - vb
                  : op == BinaryOp::Mul ? va * vb
                                        : va / vb;
      }
      CHECK(same_bits(got, want));
    }
  }
}

TEST_CASE("elementwise: binary on a hand-built (2, 3) + (1, 3) broadcast", "[kernels]") {
  const std::vector<double> a = {1, 2, 3, 4, 5, 6}, b = {10, 20, 30};
  const auto got = run_binary<double>(BinaryOp::Sub, {2, 3}, a, {3, 1}, b, {0, 1});
  CHECK(got == std::vector<double>{-9, -18, -27, -6, -15, -24});
}

TEMPLATE_TEST_CASE("elementwise: where and copy_strided match naive index loops", "[kernels]", float, double) {
  unsigned seed = 70;
  for (const auto& c : strided_cases()) {
    INFO("ndim " << c.shape.size() << " numel " << numel(c.shape));
    const int64_t n = numel(c.shape);
    // The mask broadcasts like b; a and b read with a's and b's strides.
    auto mask = random_vec<TestType>(static_cast<size_t>(extent(c.shape, c.sb)), seed++);
    for (auto& m : mask) m = m > 0 ? TestType(1) : TestType(0);
    const auto a = random_vec<TestType>(static_cast<size_t>(extent(c.shape, c.sa)), seed++);
    const auto b = random_vec<TestType>(static_cast<size_t>(extent(c.shape, c.sb)), seed++);
    std::vector<TestType> out(static_cast<size_t>(n), TestType(-7)), want(static_cast<size_t>(n));
    const int nd = static_cast<int>(c.shape.size());
    where<TestType>(nd, c.shape.data(), mask.data(), c.sb.data(), a.data(), c.sa.data(), b.data(), c.sb.data(),
                    out.data());
    for (int64_t i = 0; i < n; ++i)
      want[i] =
          mask[offset_of(i, c.shape, c.sb)] != 0 ? a[offset_of(i, c.shape, c.sa)] : b[offset_of(i, c.shape, c.sb)];
    CHECK(same_bits(out, want));
    std::vector<TestType> dst(static_cast<size_t>(n), TestType(-7));
    copy_strided<TestType>(nd, c.shape.data(), a.data(), c.sa.data(), dst.data());
    for (int64_t i = 0; i < n; ++i) want[i] = a[offset_of(i, c.shape, c.sa)];
    CHECK(same_bits(dst, want));
  }
}

TEST_CASE("elementwise: more than 16 dimensions is an error, not an overrun", "[kernels]") {
  const std::vector<int64_t> shape(17, 1), st(17, 0);
  float a = 1, b = 2, out = 0;
  CHECK_THROWS_WITH(binary<float>(BinaryOp::Add, 17, shape.data(), &a, st.data(), &b, st.data(), &out),
                    Catch::Contains("[binary] at most 16 dimensions"));
  CHECK_THROWS_WITH(where<float>(17, shape.data(), &a, st.data(), &a, st.data(), &b, st.data(), &out),
                    Catch::Contains("[where] at most 16 dimensions"));
  CHECK_THROWS_WITH(copy_strided<float>(17, shape.data(), &a, st.data(), &out),
                    Catch::Contains("[copy_strided] at most 16 dimensions"));
}

TEST_CASE("elementwise: copy_strided on int64 transposes a (2, 3) matrix and copies contiguous data", "[kernels]") {
  const std::vector<int64_t> src = {0, 1, 2, 3, 4, 5};  // (2, 3) row-major
  const std::vector<int64_t> shape = {3, 2}, st = {1, 3};
  std::vector<int64_t> dst(6, -1);
  copy_strided<int64_t>(2, shape.data(), src.data(), st.data(), dst.data());
  CHECK(dst == std::vector<int64_t>{0, 3, 1, 4, 2, 5});
  const std::vector<int64_t> flat = {6}, one = {1};
  copy_strided<int64_t>(1, flat.data(), src.data(), one.data(), dst.data());
  CHECK(dst == src);
}

TEMPLATE_TEST_CASE("elementwise: copy_into_axis writes one block of a concatenation", "[kernels]", float, double,
                   int64_t) {
  // dst (outer 2, n_dst 5, inner 3); src (2, 2, 3) goes to positions 1..2 of the middle axis.
  std::vector<TestType> src(12), dst(30, TestType(-1));
  for (size_t i = 0; i < src.size(); ++i) src[i] = static_cast<TestType>(i + 1);
  copy_into_axis<TestType>(2, 2, 3, src.data(), 5, 1, dst.data());
  for (int64_t o = 0; o < 2; ++o)
    for (int64_t j = 0; j < 5; ++j)
      for (int64_t i = 0; i < 3; ++i) {
        const TestType got = dst[(o * 5 + j) * 3 + i];
        const TestType want = (j >= 1 && j < 3) ? src[(o * 2 + (j - 1)) * 3 + i] : TestType(-1);
        CHECK(got == want);
      }
  // Many outer rows (the parallel path) and a single-row block.
  std::vector<TestType> s2(200), d2(600, TestType(0));
  for (size_t i = 0; i < s2.size(); ++i) s2[i] = static_cast<TestType>(i);
  copy_into_axis<TestType>(200, 1, 1, s2.data(), 3, 2, d2.data());
  bool all = true;
  for (int64_t o = 0; o < 200; ++o) all = all && d2[o * 3 + 2] == s2[o] && d2[o * 3] == 0 && d2[o * 3 + 1] == 0;
  CHECK(all);
}

TEST_CASE("elementwise: convert rounds double to float and widens float exactly", "[kernels]") {
  const std::vector<double> d = {0.1, -3.5, 1e-40, 1e300};
  std::vector<float> f(4, -7.f);
  convert<double>(4, d.data(), f.data());
  for (size_t i = 0; i < d.size(); ++i) CHECK(f[i] == static_cast<float>(d[i]));
  CHECK(std::isinf(f[3]));
  std::vector<double> back(4, -7);
  convert<float>(4, f.data(), back.data());
  for (size_t i = 0; i < f.size(); ++i) CHECK(back[i] == static_cast<double>(f[i]));
  convert<float>(0, f.data(), back.data());  // size 0 writes nothing
  CHECK(back[0] == static_cast<double>(f[0]));
}

TEMPLATE_TEST_CASE("elementwise: count_nonfinite counts NaN and both infinities", "[kernels]", float, double) {
  using L = std::numeric_limits<TestType>;
  const std::vector<TestType> x = {1, L::quiet_NaN(), L::infinity(), -L::infinity(), L::max(), L::denorm_min(), 0};
  CHECK(count_nonfinite<TestType>(static_cast<int64_t>(x.size()), x.data()) == 3);
  CHECK(count_nonfinite<TestType>(1, x.data()) == 0);
  CHECK(count_nonfinite<TestType>(0, x.data()) == 0);
}

TEST_CASE("elementwise: unary, binary, where and copy_strided give identical bits for 1, 2 and 3 threads",
          "[kernels]") {
  const std::vector<int64_t> shape = {5, 3, 4001}, sa = {12003, 4001, 1}, sb_ = {1, 0, 5};
  const auto a = random_vec<float>(static_cast<size_t>(extent(shape, sa)), 90);
  const auto b = random_vec<float>(static_cast<size_t>(extent(shape, sb_)), 91);
  const int64_t n = numel(shape);
  auto run = [&] {
    std::vector<float> u(static_cast<size_t>(n)), bin(u.size()), w(u.size()), cp(u.size());
    unary<float>(UnaryOp::Sigmoid, n, a.data(), u.data(), 0.0);
    bin = run_binary(BinaryOp::Div, shape, a, sa, b, sb_);
    where<float>(3, shape.data(), b.data(), sb_.data(), a.data(), sa.data(), b.data(), sb_.data(), w.data());
    copy_strided<float>(3, shape.data(), b.data(), sb_.data(), cp.data());
    return std::vector<std::vector<float>>{u, bin, w, cp};
  };
  check_same_bits_for_1_2_3_threads(run);
}
