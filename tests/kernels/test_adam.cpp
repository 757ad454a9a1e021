// Kernel-level tests of the Adam update (kernels/adam.h), called directly on raw arrays: a hand-computed
// first step (|update| = lr for a non-zero gradient), several steps against PyTorch's textbook form
// written independently (bias-corrected m-hat and v-hat) in float64, the step count read through its
// pointer, size 0 and 1, sizes that cross the kernel's 2^14-element work items, float and double, and
// identical bits for 1, 2 and 3 threads.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/adam.h"

#include "support/kernel_test.h"

using namespace sb::kern;
using namespace sb::test;

namespace {

// One parameter vector with its moments, stepped `steps` times with the gradients g(step, i).
template <class T>
struct AdamState {
  std::vector<T> p, m, v;
  int64_t step = 0;
  explicit AdamState(std::vector<T> p0) : p(std::move(p0)), m(p.size(), T(0)), v(p.size(), T(0)) {}
  void update(const std::vector<T>& g, const AdamHyper& h) {
    ++step;
    adam_update<T>(static_cast<int64_t>(p.size()), p.data(), g.data(), m.data(), v.data(), &step, h);
  }
};

// PyTorch's documented form: m_hat = m / (1 - b1^t), v_hat = v / (1 - b2^t), p -= lr m_hat / (sqrt(v_hat) + eps).
// (kernels/adam.h folds the corrections differently; the two agree to rounding.)
struct NaiveAdam {
  std::vector<double> p, m, v;
  int t = 0;
  void update(const std::vector<double>& g, const AdamHyper& h) {
    ++t;
    for (size_t i = 0; i < p.size(); ++i) {
      m[i] = h.beta1 * m[i] + (1 - h.beta1) * g[i];
      v[i] = h.beta2 * v[i] + (1 - h.beta2) * g[i] * g[i];
      const double mh = m[i] / (1 - std::pow(h.beta1, t)), vh = v[i] / (1 - std::pow(h.beta2, t));
      p[i] -= h.lr * mh / (std::sqrt(vh) + h.eps);
    }
  }
};

}  // namespace

TEST_CASE("adam: the first step moves each parameter by lr against its gradient's sign", "[kernels]") {
  AdamHyper h;
  h.lr = 0.1;
  AdamState<double> s({1.0, 1.0, -2.0, 0.5});
  s.update({2.0, -0.5, 1e-3, 0.0}, h);
  // m = (1-b1) g, v = (1-b2) g^2: the corrected ratio is g / (|g| + eps), so the update is lr sign(g)
  // up to eps / |g|; a zero gradient leaves the parameter exactly where it was.
  CHECK(s.p[0] == Approx(0.9).epsilon(1e-7));
  CHECK(s.p[1] == Approx(1.1).epsilon(1e-7));
  CHECK(s.p[2] == Approx(-2.1).epsilon(1e-6));
  CHECK(s.p[3] == 0.5);
  CHECK(s.m[0] == Approx(0.2).epsilon(1e-15));
  CHECK(s.v[0] == Approx(0.004).epsilon(1e-13));
}

TEMPLATE_TEST_CASE("adam: ten steps match the textbook form in float64, sizes 1 to across work items", "[kernels]",
                   float, double) {
  AdamHyper h;
  h.lr = 2e-3, h.beta1 = 0.5, h.beta2 = 0.99, h.eps = 1e-8;
  // In units of lr (one update's size): float32 rounds |p| <= ~1 by 6e-8 a step, ten steps 6e-7 = 3e-4 lr.
  const double tol = sizeof(TestType) == 8 ? 1e-12 : 5e-4;
  unsigned seed = 400;
  for (size_t n : {size_t(1), size_t(7), size_t(2 * 16384 + 3)}) {
    INFO("n " << n);
    const auto p0 = random_vec<TestType>(n, seed++);
    AdamState<TestType> got(p0);
    NaiveAdam want{std::vector<double>(p0.begin(), p0.end()), std::vector<double>(n, 0.0), std::vector<double>(n, 0.0)};
    for (int step = 0; step < 10; ++step) {
      const auto g = random_vec<TestType>(n, seed++, -3.0, 3.0);
      got.update(g, h);
      want.update(std::vector<double>(g.begin(), g.end()), h);
    }
    CHECK(got.step == 10);
    double worst = 0;
    for (size_t i = 0; i < n; ++i) worst = std::max(worst, std::abs(static_cast<double>(got.p[i]) - want.p[i]) / h.lr);
    CHECK(worst <= tol);
  }
}

TEST_CASE("adam: the step count comes through the pointer, and size 0 touches nothing", "[kernels]") {
  AdamHyper h;
  h.lr = 0.01;
  // The same state stepped once as step 1 and once as step 5 must differ (bias correction reads *step).
  std::vector<double> p1 = {1.0}, m1 = {0.3}, v1 = {0.02}, p5 = p1, m5 = m1, v5 = v1;
  const std::vector<double> g = {0.7};
  const int64_t one = 1, five = 5;
  adam_update<double>(1, p1.data(), g.data(), m1.data(), v1.data(), &one, h);
  adam_update<double>(1, p5.data(), g.data(), m5.data(), v5.data(), &five, h);
  CHECK(m1 == m5);
  CHECK(v1 == v5);
  const double m = 0.9 * 0.3 + 0.1 * 0.7, v = 0.999 * 0.02 + 0.001 * 0.49;
  for (int64_t t : {one, five}) {
    const double want = 1.0 - 0.01 * (m / (1 - std::pow(0.9, t))) / (std::sqrt(v / (1 - std::pow(0.999, t))) + 1e-8);
    CHECK((t == 1 ? p1[0] : p5[0]) == Approx(want).epsilon(1e-14));
  }
  CHECK(p1[0] != p5[0]);
  std::vector<float> e = {-7.f};
  adam_update<float>(0, e.data(), e.data(), e.data(), e.data(), &one, h);
  CHECK(e[0] == -7.f);
}

TEST_CASE("adam: identical bits for 1, 2 and 3 threads", "[kernels]") {
  const size_t n = 5 * 16384 + 11;
  const auto p0 = random_vec<float>(n, 420);
  AdamHyper h;
  auto run = [&] {
    AdamState<float> s(p0);
    for (unsigned k = 0; k < 3; ++k) s.update(random_vec<float>(n, 421 + k), h);
    return std::vector<std::vector<float>>{s.p, s.m, s.v};
  };
  check_same_bits_for_1_2_3_threads(run);
}

namespace {

// A group of tensors of ragged sizes (empty, one element, odd, across work items), one of them updated
// over element runs, stepped three times by adam_update_multi and, separately, tensor by tensor by
// adam_update / adam_update_runs. The tensor at `skip` has no gradient; the gradients of the tensors in
// `two_terms` (the run-form one among them) come in two terms, which the per-tensor update gets added.
template <class T>
struct MultiGroup {
  std::vector<int64_t> sizes{1, 7, 0, 2 * 16384 + 3, 4099, 2048, 2049, 1};
  size_t skip = 4, with_runs = 3;
  std::vector<size_t> two_terms{1, 3, 6};
  std::vector<int64_t> runs{0, 5, 9, 9, 100, 16390, 20000, 2 * 16384 + 3};
  std::vector<std::vector<T>> p, m, v;
  explicit MultiGroup(unsigned seed) {
    for (size_t i = 0; i < sizes.size(); ++i) {
      const size_t n = static_cast<size_t>(sizes[i]);
      p.push_back(random_vec<T>(n, seed + 3 * static_cast<unsigned>(i)));
      m.push_back(random_vec<T>(n, seed + 3 * static_cast<unsigned>(i) + 1, -0.1, 0.1));
      v.push_back(random_vec<T>(n, seed + 3 * static_cast<unsigned>(i) + 2, 0.0, 0.01));
    }
  }
  std::vector<std::vector<T>> grads(unsigned step) const {
    std::vector<std::vector<T>> g;
    for (size_t i = 0; i < sizes.size(); ++i)
      g.push_back(random_vec<T>(static_cast<size_t>(sizes[i]), 900 + 17 * step + static_cast<unsigned>(i), -2.0, 2.0));
    return g;
  }
  // The second terms: those of the tensors in two_terms, empty for the others.
  std::vector<std::vector<T>> seconds(unsigned step) const {
    std::vector<std::vector<T>> g(sizes.size());
    for (size_t i : two_terms)
      g[i] = random_vec<T>(static_cast<size_t>(sizes[i]), 700 + 13 * step + static_cast<unsigned>(i), -1.0, 1.0);
    return g;
  }
  void step_multi(const std::vector<std::vector<T>>& g, const std::vector<std::vector<T>>& g2, const int64_t* step,
                  const AdamHyper& h) {
    std::vector<AdamSlot<T>> slots(sizes.size());
    std::vector<const T*> gp(sizes.size()), gp2(sizes.size(), nullptr);
    for (size_t i = 0; i < sizes.size(); ++i) {
      slots[i].p = p[i].data();
      slots[i].m = m[i].data();
      slots[i].v = v[i].data();
      slots[i].n = sizes[i];
      if (i == with_runs) {
        slots[i].nruns = static_cast<int64_t>(runs.size() / 2);
        slots[i].runs = runs.data();
      }
      gp[i] = i == skip ? nullptr : g[i].data();
      if (!g2.empty() && !g2[i].empty()) gp2[i] = g2[i].data();
    }
    std::vector<int64_t> cs(sizes.size() + 1);
    adam_chunk_starts<T>(static_cast<int64_t>(slots.size()), slots.data(), cs.data());
    AdamTable<T> t;
    t.count = static_cast<int64_t>(slots.size());
    t.slots = slots.data();
    t.chunk_start = cs.data();
    adam_update_multi<T>(t, gp.data(), g2.empty() ? nullptr : gp2.data(), step, h);
  }
  void step_each(const std::vector<std::vector<T>>& g, const std::vector<std::vector<T>>& g2, const int64_t* step,
                 const AdamHyper& h) {
    for (size_t i = 0; i < sizes.size(); ++i) {
      if (i == skip) continue;
      std::vector<T> gi = g[i];
      if (!g2.empty() && !g2[i].empty())
        for (size_t k = 0; k < gi.size(); ++k) gi[k] = gi[k] + g2[i][k];  // the engine's add, one rounding
      if (i == with_runs)
        adam_update_runs<T>(static_cast<int64_t>(runs.size() / 2), runs.data(), p[i].data(), gi.data(), m[i].data(),
                            v[i].data(), step, h);
      else
        adam_update<T>(sizes[i], p[i].data(), gi.data(), m[i].data(), v[i].data(), step, h);
    }
  }
};

}  // namespace

TEMPLATE_TEST_CASE(
    "adam multi-tensor: every tensor of a group gets the per-tensor update's bits, a gradient of two "
    "terms those of their sum",
    "[kernels]", float, double) {
  AdamHyper h;
  h.lr = 1e-3;
  MultiGroup<TestType> multi(500), each(500);
  const auto skipped = multi.p[multi.skip];
  for (int64_t step = 1; step <= 3; ++step) {
    // Steps 1 and 3 with second gradient terms, step 2 without (g2 null).
    const auto g = multi.grads(static_cast<unsigned>(step));
    const auto g2 = step == 2 ? std::vector<std::vector<TestType>>() : multi.seconds(static_cast<unsigned>(step));
    multi.step_multi(g, g2, &step, h);
    each.step_each(g, g2, &step, h);
  }
  for (size_t i = 0; i < multi.sizes.size(); ++i) {
    INFO("tensor " << i << " of " << multi.sizes[i] << " elements");
    CHECK(same_bits(multi.p[i], each.p[i]));
    CHECK(same_bits(multi.m[i], each.m[i]));
    CHECK(same_bits(multi.v[i], each.v[i]));
  }
  // The tensor without a gradient is untouched; the run-form tensor moved only inside its runs.
  CHECK(same_bits(multi.p[multi.skip], skipped));
  const MultiGroup<TestType> start(500);
  const auto& pr = multi.p[multi.with_runs];
  CHECK(pr[5] == start.p[multi.with_runs][5]);
  CHECK(pr[4] != start.p[multi.with_runs][4]);
  CHECK(pr[16390] == start.p[multi.with_runs][16390]);
}

TEST_CASE("adam multi-tensor: identical bits for 1, 2 and 3 threads, and refuses a missing table", "[kernels]") {
  AdamHyper h;
  auto run = [&] {
    MultiGroup<float> s(520);
    for (int64_t step = 1; step <= 2; ++step)
      s.step_multi(s.grads(static_cast<unsigned>(step)), s.seconds(static_cast<unsigned>(step)), &step, h);
    std::vector<std::vector<float>> out;
    for (size_t i = 0; i < s.sizes.size(); ++i) out.insert(out.end(), {s.p[i], s.m[i], s.v[i]});
    return out;
  };
  check_same_bits_for_1_2_3_threads(run);
  AdamTable<float> t;
  t.count = 2;
  const int64_t one = 1;
  CHECK_THROWS_WITH(adam_update_multi<float>(t, nullptr, nullptr, &one, h), Catch::Contains("[adam_update_multi]"));
}
