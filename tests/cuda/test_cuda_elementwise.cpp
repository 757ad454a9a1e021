// Parity of the CUDA elementwise, copy and conversion kernels (kernels/cuda/elementwise.cu) with their
// CPU references (kernels/cpu/elementwise.cpp): every UnaryOp, broadcasting binary ops and where (0-stride
// and transposed operands), strided copies, copy_into_axis, conversions, fill and
// count_nonfinite with planted NaN/Inf. Inputs are random and non-zero, GPU outputs start poisoned (NaN),
// sizes are ragged (1, 257, 10007). Tolerances (relative error, SB_REQUIRE_PARITY): exact (0) for every op
// that is a single IEEE operation or a copy; 1e-5 (float32) and 1e-12 (float64) where the device's
// exp/log/tanh/pow may round differently from the host's. Repeated calls must give identical bits.
// Tag [cuda]: skipped without a GPU, a failure under SKELBLEND_REQUIRE_GPU=1.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "kernels/elementwise.h"

#include "support/cuda.h"
#include "support/kernel_test.h"

namespace kern = sb::kern;
using sb::test::DeviceBuffer;
using sb::test::random_vec;
using sb::test::same_bits;

namespace {

const std::vector<int64_t> kSizes = {1, 257, 10007};

template <class T>
double transcendental_tol() {
  return std::is_same<T, float>::value ? 1e-5 : 1e-12;
}

// Random integers in [-1e6, 1e6] (random_vec's doubles would round to mostly 0, -1 and 1).
std::vector<int64_t> random_ints(size_t n, unsigned seed) {
  std::vector<double> d = random_vec<double>(n, seed, -1e6, 1e6);
  std::vector<int64_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<int64_t>(d[i]);
  return v;
}

// Row-major strides of a contiguous `shape`.
std::vector<int64_t> contiguous_strides(const std::vector<int64_t>& shape) {
  std::vector<int64_t> s(shape.size(), 1);
  for (int d = static_cast<int>(shape.size()) - 2; d >= 0; --d) s[d] = s[d + 1] * shape[d + 1];
  return s;
}

int64_t numel(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (auto v : shape) n *= v;
  return n;
}

// The elements a strided operand can reach: 1 + sum (shape - 1) stride.
int64_t span(const std::vector<int64_t>& shape, const std::vector<int64_t>& stride) {
  int64_t s = 1;
  for (size_t d = 0; d < shape.size(); ++d) s += (shape[d] - 1) * stride[d];
  return s;
}

template <class T>
std::vector<T> gpu_unary(kern::UnaryOp op, const std::vector<T>& x, double p) {
  DeviceBuffer<T> dx(x), dy(x.size());
  dy.poison();
  kern::gpu::unary<T>(op, static_cast<int64_t>(x.size()), dx.get(), dy.get(), p);
  return dy.download();
}

struct UnaryCase {
  kern::UnaryOp op;
  const char* name;
  double p;
  bool positive;  // inputs in [0.1, 2] (log, sqrt, fractional powers)
  bool exact;     // a single IEEE operation (or comparisons/copies): the bits must match
};

const std::vector<UnaryCase> kUnaryCases = {
    {kern::UnaryOp::Neg, "Neg", 0.0, false, true},
    {kern::UnaryOp::Abs, "Abs", 0.0, false, true},
    {kern::UnaryOp::Exp, "Exp", 0.0, false, false},
    {kern::UnaryOp::Log, "Log", 0.0, true, false},
    {kern::UnaryOp::Sqrt, "Sqrt", 0.0, true, true},  // correctly rounded on both sides
    {kern::UnaryOp::Sigmoid, "Sigmoid", 0.0, false, false},
    {kern::UnaryOp::Tanh, "Tanh", 0.0, false, false},
    {kern::UnaryOp::Square, "Square", 0.0, false, true},
    {kern::UnaryOp::LeakyRelu, "LeakyRelu", 0.2, false, true},
    {kern::UnaryOp::LeakyMask, "LeakyMask", 0.2, false, true},
    {kern::UnaryOp::PowScalar, "PowScalar 2", 2.0, false, true},  // x * x
    {kern::UnaryOp::PowScalar, "PowScalar 1.7", 1.7, true, false},
    {kern::UnaryOp::AddScalar, "AddScalar", 0.37, false, true},
    {kern::UnaryOp::MulScalar, "MulScalar", -1.3, false, true},
    {kern::UnaryOp::RsubScalar, "RsubScalar", 0.61, false, true},
    {kern::UnaryOp::ClampMin, "ClampMin", 0.25, false, true},
    {kern::UnaryOp::StepGt, "StepGt", 0.25, false, true},
    {kern::UnaryOp::ReciprocalOrZero, "ReciprocalOrZero", 0.0, false, true},
    {kern::UnaryOp::Sign, "Sign", 0.0, false, true},
};

}  // namespace

TEMPLATE_TEST_CASE("cuda unary: every UnaryOp matches the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  for (const UnaryCase& c : kUnaryCases) {
    for (int64_t n : kSizes) {
      INFO("op " << c.name << ", n " << n);
      std::vector<T> x = c.positive ? random_vec<T>(n, 11 + n, 0.1, 2.0) : random_vec<T>(n, 11 + n);
      // Exact zeros and the threshold itself for the piecewise ops (0 -> 0 for ReciprocalOrZero, Sign 0).
      if (!c.positive && n > 2) {
        x[1] = T(0);
        x[n / 2] = static_cast<T>(c.p);
      }
      std::vector<T> cpu(n);
      kern::unary<T>(c.op, n, x.data(), cpu.data(), c.p);
      const std::vector<T> gpu = gpu_unary<T>(c.op, x, c.p);
      SB_REQUIRE_PARITY(gpu, cpu, c.exact ? 0.0 : transcendental_tol<T>());
    }
  }
}

TEMPLATE_TEST_CASE("cuda unary: a repeated call gives identical bits", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  const std::vector<T> x = random_vec<T>(10007, 5);
  for (kern::UnaryOp op : {kern::UnaryOp::Tanh, kern::UnaryOp::Sigmoid, kern::UnaryOp::Exp}) {
    INFO("op " << static_cast<int>(op));
    CHECK(same_bits(gpu_unary<T>(op, x, 0.0), gpu_unary<T>(op, x, 0.0)));
  }
}

namespace {

// One binary/where operand: its shape-aligned strides and the storage they index.
struct Operand {
  std::vector<int64_t> stride;
  int64_t storage;
};

template <class T>
void check_binary(const std::vector<int64_t>& shape, const Operand& oa, const Operand& ob, unsigned seed) {
  const int ndim = static_cast<int>(shape.size());
  const int64_t n = numel(shape);
  const std::vector<T> a = random_vec<T>(oa.storage, seed);
  const std::vector<T> b = random_vec<T>(ob.storage, seed + 1, 0.5, 2.0);  // non-zero divisors
  DeviceBuffer<T> da(a), db(b), dout(n);
  for (kern::BinaryOp op : {kern::BinaryOp::Add, kern::BinaryOp::Sub, kern::BinaryOp::Mul, kern::BinaryOp::Div}) {
    INFO("op " << static_cast<int>(op) << ", ndim " << ndim << ", numel " << n);
    std::vector<T> cpu(n);
    kern::binary<T>(op, ndim, shape.data(), a.data(), oa.stride.data(), b.data(), ob.stride.data(), cpu.data());
    dout.poison();
    kern::gpu::binary<T>(op, ndim, shape.data(), da.get(), oa.stride.data(), db.get(), ob.stride.data(), dout.get());
    SB_REQUIRE_PARITY(dout.download(), cpu, 0.0);
  }
}

}  // namespace

TEMPLATE_TEST_CASE("cuda binary: add sub mul div with broadcast and transposed operands", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  {
    // (4, 5, 37): a contiguous, b broadcast along the middle axis (a 0-stride dimension).
    const std::vector<int64_t> shape = {4, 5, 37};
    check_binary<T>(shape, {contiguous_strides(shape), numel(shape)}, {{37, 0, 1}, 4 * 37}, 21);
  }
  {
    // (6, 43): a broadcast along the rows (a (1, 43) row), b the transpose of a contiguous (43, 6).
    const std::vector<int64_t> shape = {6, 43};
    check_binary<T>(shape, {{0, 1}, 43}, {{1, 6}, 43 * 6}, 22);
  }
  {
    // A scalar broadcast to a ragged 1-d length, against a contiguous operand.
    const std::vector<int64_t> shape = {10007};
    check_binary<T>(shape, {{1}, 10007}, {{0}, 1}, 23);
  }
  {
    // 0-d (a single element).
    const std::vector<int64_t> shape = {};
    check_binary<T>(shape, {{}, 1}, {{}, 1}, 24);
  }
}

TEMPLATE_TEST_CASE("cuda where: strided mask and operands match the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  // (3, 7, 29): mask broadcast along the last axis (one 0/1 per (i, j)), a contiguous, b transposed
  // from a contiguous (29, 7, 3).
  const std::vector<int64_t> shape = {3, 7, 29};
  const int64_t n = numel(shape);
  const std::vector<int64_t> sm = {7, 1, 0}, sa = contiguous_strides(shape), sb = {1, 3, 21};
  std::vector<T> mask = random_vec<T>(21, 31);
  for (auto& v : mask) v = v > T(0) ? T(1) : T(0);
  const std::vector<T> a = random_vec<T>(n, 32), b = random_vec<T>(n, 33);
  REQUIRE(span(shape, sb) == n);
  std::vector<T> cpu(n);
  kern::where<T>(3, shape.data(), mask.data(), sm.data(), a.data(), sa.data(), b.data(), sb.data(), cpu.data());
  DeviceBuffer<T> dm(mask), da(a), db(b), dout(n);
  dout.poison();
  kern::gpu::where<T>(3, shape.data(), dm.get(), sm.data(), da.get(), sa.data(), db.get(), sb.data(), dout.get());
  SB_REQUIRE_PARITY(dout.download(), cpu, 0.0);
}

namespace {

template <class T>
void check_copy_strided(const std::vector<int64_t>& shape, const std::vector<int64_t>& ss, const std::vector<T>& src) {
  const int ndim = static_cast<int>(shape.size());
  const int64_t n = numel(shape);
  REQUIRE(static_cast<int64_t>(src.size()) >= span(shape, ss));
  std::vector<T> cpu(n);
  kern::copy_strided<T>(ndim, shape.data(), src.data(), ss.data(), cpu.data());
  DeviceBuffer<T> dsrc(src), ddst(n);
  ddst.poison();
  kern::gpu::copy_strided<T>(ndim, shape.data(), dsrc.get(), ss.data(), ddst.get());
  const std::vector<T> gpu = ddst.download();
  SB_REQUIRE_PARITY(gpu, cpu, 0.0);
  CHECK(same_bits(gpu, cpu));
}

template <class T>
std::vector<T> random_of(size_t n, unsigned seed) {
  if constexpr (std::is_same<T, int64_t>::value)
    return random_ints(n, seed);
  else
    return random_vec<T>(n, seed);
}

}  // namespace

TEMPLATE_TEST_CASE("cuda copy_strided: transposed, broadcast and ragged reads", "[cuda]", float, double, int64_t) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  // The transpose of a contiguous (17, 31): read as (31, 17) with strides (1, 31).
  check_copy_strided<T>({31, 17}, {1, 31}, random_of<T>(17 * 31, 41));
  // A 3-d permutation (2, 0, 1) of a contiguous (5, 6, 7), read as (7, 5, 6).
  check_copy_strided<T>({7, 5, 6}, {1, 42, 7}, random_of<T>(5 * 6 * 7, 42));
  // A (9, 1) column expanded to (9, 13) (0-stride) and a strided 1-d slice (every third element).
  check_copy_strided<T>({9, 13}, {1, 0}, random_of<T>(9, 43));
  check_copy_strided<T>({10007}, {3}, random_of<T>(3 * 10007, 44));
  check_copy_strided<T>({1}, {1}, random_of<T>(1, 45));
}

TEMPLATE_TEST_CASE("cuda copy_into_axis: a block lands at its offset and nothing else changes", "[cuda]", float, double,
                   int64_t) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  struct Case {
    int64_t outer, n_src, inner, n_dst, dst_off;
  };
  for (const Case& c : {Case{3, 5, 7, 12, 4}, Case{1, 257, 1, 300, 43}, Case{10007, 1, 1, 2, 1}, Case{2, 3, 4, 3, 0}}) {
    INFO("outer " << c.outer << ", n_src " << c.n_src << ", inner " << c.inner << ", n_dst " << c.n_dst);
    const std::vector<T> src = random_of<T>(c.outer * c.n_src * c.inner, 51);
    // The destination starts with the same distinct values on both sides, so an untouched element
    // must keep its value and a wrongly placed write shows.
    std::vector<T> cpu = random_of<T>(c.outer * c.n_dst * c.inner, 52);
    DeviceBuffer<T> dsrc(src), ddst(cpu);
    if constexpr (std::is_same<T, int64_t>::value) {
      // The CPU kernel has no int64 instantiation: its definition, spelled out.
      for (int64_t o = 0; o < c.outer; ++o)
        for (int64_t j = 0; j < c.n_src * c.inner; ++j)
          cpu[(o * c.n_dst + c.dst_off) * c.inner + j] = src[o * c.n_src * c.inner + j];
    } else {
      kern::copy_into_axis<T>(c.outer, c.n_src, c.inner, src.data(), c.n_dst, c.dst_off, cpu.data());
    }
    kern::gpu::copy_into_axis<T>(c.outer, c.n_src, c.inner, dsrc.get(), c.n_dst, c.dst_off, ddst.get());
    const std::vector<T> gpu = ddst.download();
    SB_REQUIRE_PARITY(gpu, cpu, 0.0);
    CHECK(same_bits(gpu, cpu));
  }
}

TEST_CASE("cuda convert: float to double and double to float match the CPU kernel", "[cuda]") {
  SB_REQUIRE_CUDA();
  for (int64_t n : kSizes) {
    INFO("n " << n);
    const std::vector<float> f = random_vec<float>(n, 61, -1e3, 1e3);
    const std::vector<double> d = random_vec<double>(n, 62, -1e3, 1e3);
    std::vector<double> f2d(n);
    std::vector<float> d2f(n);
    kern::convert<float>(n, f.data(), f2d.data());
    kern::convert<double>(n, d.data(), d2f.data());
    DeviceBuffer<float> df(f), dd2f(n);
    DeviceBuffer<double> dd(d), df2d(n);
    dd2f.poison();
    df2d.poison();
    kern::gpu::convert<float>(n, df.get(), df2d.get());
    kern::gpu::convert<double>(n, dd.get(), dd2f.get());
    const std::vector<double> g_f2d = df2d.download();
    const std::vector<float> g_d2f = dd2f.download();
    SB_REQUIRE_PARITY(g_f2d, f2d, 0.0);
    SB_REQUIRE_PARITY(g_d2f, d2f, 0.0);
    CHECK(same_bits(g_f2d, f2d));
    CHECK(same_bits(g_d2f, d2f));
  }
}

TEMPLATE_TEST_CASE("cuda fill: every element gets the value", "[cuda]", float, double, int64_t) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  for (int64_t n : kSizes) {
    for (double v : {0.3, -2.0, 42.0}) {
      INFO("n " << n << ", value " << v);
      const std::vector<T> cpu(n, static_cast<T>(v));
      DeviceBuffer<T> d(n);
      d.poison();
      kern::gpu::fill<T>(n, d.get(), v);
      const std::vector<T> gpu = d.download();
      SB_REQUIRE_PARITY(gpu, cpu, 0.0);
      CHECK(same_bits(gpu, cpu));
    }
  }
}

TEMPLATE_TEST_CASE("cuda count_nonfinite: counts planted NaN and Inf like the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  const T nan = std::numeric_limits<T>::quiet_NaN(), inf = std::numeric_limits<T>::infinity();
  // 524291 = 2 * 1024 * 256 + 3: more blocks than the kernel's cap of 1024, so threads stride.
  for (int64_t n : {int64_t(1), int64_t(257), int64_t(10007), int64_t(524291)}) {
    INFO("n " << n);
    std::vector<T> x = random_vec<T>(n, 71);
    DeviceBuffer<T> clean(x);
    CHECK(kern::gpu::count_nonfinite<T>(n, clean.get()) == 0);
    x[0] = nan;
    if (n > 2) {
      x[n - 1] = -inf;
      x[n / 2] = inf;
      x[n / 3 + 1] = -nan;
    }
    const int64_t cpu = kern::count_nonfinite<T>(n, x.data());
    CHECK(cpu == (n > 2 ? 4 : 1));
    DeviceBuffer<T> dx(x);
    const int64_t gpu = kern::gpu::count_nonfinite<T>(n, dx.get());
    CHECK(gpu == cpu);
    CHECK(kern::gpu::count_nonfinite<T>(n, dx.get()) == gpu);
  }
  CHECK(kern::gpu::count_nonfinite<T>(0, static_cast<const T*>(nullptr)) == 0);
}
