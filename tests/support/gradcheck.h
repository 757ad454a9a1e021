// Finite-difference gradient checks for engine ops, in float64 on the CPU.
//  - check_gradients: for a random cotangent v, compares the analytic J^T v (autograd) with central
//    differences of <v, f(x)>, either for every input element (full, tiny shapes) or along a few random
//    directions (real shapes).
//  - check_second_order: the same check applied to the first-order gradient itself, computed with
//    create_graph = true, i.e. it verifies that backward formulas are differentiable and correct.
#pragma once
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "engine/autograd.h"
#include "engine/ops.h"

namespace sb::test {

using Fn = std::function<Tensor(const std::vector<Tensor>&)>;

struct GradcheckOptions {
  double eps = 1e-6;
  double rtol = 1e-5;
  double atol = 1e-7;
  int directions = 0;  // 0: every input element; >0: that many random directions per input
  uint32_t seed = 1234;
};

// A random float64 tensor with entries of magnitude in [lo, hi] and random sign (away from 0 and kinks).
inline Tensor random_tensor(const Shape& shape, uint32_t seed, double lo = 0.2, double hi = 1.0,
                            bool positive = false) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> mag(lo, hi);
  std::bernoulli_distribution sgn(0.5);
  std::vector<double> v(static_cast<size_t>(shape_numel(shape)));
  for (auto& x : v) x = mag(gen) * ((positive || sgn(gen)) ? 1.0 : -1.0);
  return from_vector(v, shape, DType::F64);
}

inline double dot_values(const Tensor& a, const Tensor& b) {
  auto va = a.to_vector(), vb = b.to_vector();
  double s = 0;
  for (size_t i = 0; i < va.size(); ++i) s += va[i] * vb[i];
  return s;
}

namespace detail_gc {
inline std::vector<Tensor> leaves_like(const std::vector<Tensor>& xs) {
  std::vector<Tensor> out;
  for (auto& x : xs) {
    Tensor t = x.detach().clone();
    t.set_requires_grad(true);
    out.push_back(t);
  }
  return out;
}
inline double eval_scalar(const Fn& f, const std::vector<Tensor>& xs, const Tensor& v) {
  NoGradGuard ng;
  Tensor y = f(xs);
  return dot_values(y, v);
}
}  // namespace detail_gc

// Returns true when every check passed; reports each failure with CHECK-style INFO.
inline void check_gradients(const Fn& f, const std::vector<Tensor>& inputs_in, GradcheckOptions opt = {}) {
  std::vector<Tensor> inputs = detail_gc::leaves_like(inputs_in);
  Tensor y = f(inputs);
  REQUIRE(y.dtype() == DType::F64);
  Tensor v = random_tensor(y.shape(), opt.seed + 7, 0.5, 1.5);
  std::vector<Tensor> g = grad({y}, inputs, {v}, false, false);
  std::mt19937 gen(opt.seed);
  std::normal_distribution<double> nd;
  for (size_t a = 0; a < inputs.size(); ++a) {
    std::vector<double> base = inputs[a].to_vector();
    std::vector<double> ga = g[a].to_vector();
    for (double x : ga) REQUIRE(std::isfinite(x));
    auto perturbed = [&](const std::vector<double>& delta, double s) {
      std::vector<Tensor> xs = inputs;
      std::vector<double> p(base);
      for (size_t i = 0; i < p.size(); ++i) p[i] += s * delta[i];
      xs[a] = from_vector(p, inputs[a].shape(), DType::F64);
      return detail_gc::eval_scalar(f, xs, v);
    };
    const int nd_dirs = opt.directions > 0 ? opt.directions : static_cast<int>(base.size());
    for (int d = 0; d < nd_dirs; ++d) {
      std::vector<double> delta(base.size(), 0.0);
      double analytic = 0;
      if (opt.directions > 0) {
        for (size_t i = 0; i < delta.size(); ++i) {
          delta[i] = nd(gen);
          analytic += delta[i] * ga[i];
        }
      } else {
        delta[d] = 1.0;
        analytic = ga[d];
      }
      const double numeric = (perturbed(delta, opt.eps) - perturbed(delta, -opt.eps)) / (2 * opt.eps);
      INFO("input " << a << (opt.directions > 0 ? " direction " : " element ") << d << ": analytic " << analytic
                    << " numeric " << numeric);
      REQUIRE(std::isfinite(numeric));
      CHECK(std::abs(analytic - numeric) <= opt.atol + opt.rtol * std::abs(numeric));
    }
  }
}

// Second order: checks the gradient of x -> <w, grad_x <v, f(x)>> (create_graph) by finite differences.
inline void check_second_order(const Fn& f, const std::vector<Tensor>& inputs_in, GradcheckOptions opt = {}) {
  Tensor probe;
  {
    NoGradGuard ng;
    probe = f(inputs_in);
  }
  Tensor v = random_tensor(probe.shape(), opt.seed + 11, 0.5, 1.5);
  std::vector<Tensor> ws;
  for (size_t i = 0; i < inputs_in.size(); ++i)
    ws.push_back(random_tensor(inputs_in[i].shape(), opt.seed + 13 + i, 0.5, 1.5));
  Fn first_order = [f, v, ws](const std::vector<Tensor>& xs) -> Tensor {
    // The inputs may be plain constants (numeric probes): give them gradients here.
    std::vector<Tensor> leaves;
    for (auto& x : xs) {
      if (x.requires_grad()) {
        leaves.push_back(x);
      } else {
        Tensor t = x.detach();
        t.set_requires_grad(true);
        leaves.push_back(t);
      }
    }
    GradModeGuard on(true);
    Tensor y = f(leaves);
    std::vector<Tensor> g = grad({y}, leaves, {v}, /*create_graph=*/true, /*allow_unused=*/false);
    Tensor s = zeros({}, DType::F64);
    for (size_t i = 0; i < g.size(); ++i) s = ops::add(s, ops::sum(ops::mul(g[i], ws[i])));
    return s;
  };
  check_gradients(first_order, inputs_in, opt);
}

}  // namespace sb::test
