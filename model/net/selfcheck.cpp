// Engine self-check (model/net/selfcheck.h): fused kernels vs composites on a Mixamo-sized skeleton conv,
// the fused gradient penalty vs autograd of autograd, a finite-difference probe, thread determinism.
#include "model/net/selfcheck.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <random>

#include "engine/autograd.h"
#include "engine/ops.h"
#include "kernels/cuda_backend.h"
#include "kernels/parallel.h"
#include "model/net/topology.h"
#ifdef _OPENMP
#include <omp.h>
#endif

namespace sb {

namespace {

Tensor rnd(const Shape& s, uint32_t seed, double scale = 1.0) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> v(static_cast<size_t>(shape_numel(s)));
  for (auto& x : v) x = u(g) * scale;
  return from_vector(v, s, DType::F64);
}

double max_rel(const Tensor& a, const Tensor& b) {
  auto x = a.to_vector(), y = b.to_vector();
  double m = 0, scale = 1e-30;
  for (size_t i = 0; i < x.size(); ++i) {
    m = std::max(m, std::abs(x[i] - y[i]));
    scale = std::max(scale, std::abs(y[i]));
  }
  return m / scale;
}

// The SPEC §3 Mixamo neighbourhoods (24 joints, 4 contacts, the root entity: 29 entities).
Topology mixamo_topology(int64_t cout_per, int64_t cin_per) {
  const std::vector<int> parents = {-1, 0,  1,  2,  3,  4,  0,  6,  7,  8,  9,  0,
                                    11, 12, 13, 14, 13, 16, 17, 18, 13, 20, 21, 22};
  return model::conv_topology(model::neighbour_lists(parents, {5, 10, 4, 9}), cout_per, cin_per);
}

template <class F>
SelfCheckResult timed(const std::string& name, F&& f) {
  SelfCheckResult r;
  r.name = name;
  auto t0 = std::chrono::steady_clock::now();
  try {
    f(r);
  } catch (const std::exception& e) {
    r.passed = false;
    r.detail = e.what();
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

std::vector<SelfCheckResult> run_selfcheck(const std::function<void(const SelfCheckResult&)>& progress) {
  std::vector<SelfCheckResult> out;
  auto add = [&](SelfCheckResult r) {
    if (progress) progress(r);
    out.push_back(std::move(r));
  };
  Topology t1 = mixamo_topology(5, 6), t2 = mixamo_topology(9, 5);
  Segs segs = make_segments({15, 20});

  add(timed("skeleton_conv forward+backward, fused = composite (Mixamo 174->145, ragged 15+20)",
            [&](SelfCheckResult& r) {
              Tensor x = rnd({t1->cin() * segs->total}, 1).set_requires_grad(true);
              Tensor w = rnd({t1->cout(), t1->cin(), 5}, 2, 0.1).set_requires_grad(true);
              Tensor b = rnd({t1->cout()}, 3, 0.1).set_requires_grad(true);
              Tensor cot = rnd({t1->cout() * segs->total}, 4);
              Tensor yf = ops::skeleton_conv(x, w, b, t1, segs, 0.2),
                     yc = ops::skeleton_conv_composite(x, w, b, t1, segs, 0.2);
              auto gf = grad({yf}, {x, w, b}, {cot}), gc = grad({yc}, {x, w, b}, {cot});
              double e = max_rel(yf, yc);
              for (int i = 0; i < 3; ++i) e = std::max(e, max_rel(gf[i], gc[i]));
              r.passed = e < 1e-12;
              r.detail = fmt::format("max relative difference {:.2e} (tolerance 1e-12, float64)", e);
            }));

  add(timed("gradient penalty, fused double backward = autograd of autograd", [&](SelfCheckResult& r) {
    Topology head = ConvTopology::dense(1, t2->cout(), 5);
    std::vector<ops::CriticLayer> layers = {
        {rnd({t1->cout(), t1->cin(), 5}, 5, 0.2).set_requires_grad(true), rnd({t1->cout()}, 6, 0.1), t1},
        {rnd({t2->cout(), t2->cin(), 5}, 7, 0.2).set_requires_grad(true), rnd({t2->cout()}, 8, 0.1), t2},
        {rnd({1, t2->cout(), 5}, 9, 0.2).set_requires_grad(true), rnd({1}, 10, 0.1), head}};
    Tensor x = rnd({t1->cin() * segs->total}, 11);
    std::vector<double> coef = {0.5, 0.5};
    Tensor pf = ops::critic_gradient_penalty(x, layers, 0.2, segs, coef);
    Tensor pc = ops::critic_gradient_penalty_composite(x, layers, 0.2, segs, coef);
    std::vector<Tensor> ws = {layers[0].w, layers[1].w, layers[2].w};
    auto gf = grad({pf}, ws), gc = grad({pc}, ws);
    double e = max_rel(pf, pc);
    for (size_t i = 0; i < ws.size(); ++i) e = std::max(e, max_rel(gf[i], gc[i]));
    r.passed = e < 1e-10;
    r.detail = fmt::format("max relative difference {:.2e} (tolerance 1e-10, float64)", e);
  }));

  add(timed("skeleton_conv gradient vs central finite differences", [&](SelfCheckResult& r) {
    Tensor x = rnd({t1->cin() * segs->total}, 12);
    Tensor w = rnd({t1->cout(), t1->cin(), 5}, 13, 0.1).set_requires_grad(true);
    Tensor cot = rnd({t1->cout() * segs->total}, 14);
    Tensor gw = grad({ops::skeleton_conv(x, w, Tensor(), t1, segs, 0.2)}, {w}, {cot})[0];
    Tensor dir = rnd(w.shape(), 15);
    auto f = [&](double s) {
      NoGradGuard ng;
      Tensor y = ops::skeleton_conv(x, ops::add(w.detach(), ops::mul(dir, s)), Tensor(), t1, segs, 0.2);
      return ops::sum(ops::mul(y, cot)).item();
    };
    const double eps = 1e-6, numeric = (f(eps) - f(-eps)) / (2 * eps);
    const double analytic = ops::sum(ops::mul(gw, dir)).item();
    const double e = std::abs(numeric - analytic) / std::max(1e-30, std::abs(numeric));
    r.passed = e < 1e-6;
    r.detail = fmt::format("relative error {:.2e} (tolerance 1e-6)", e);
  }));

  add(timed("thread-count determinism (float32 conv + GP on 1 and all threads)", [&](SelfCheckResult& r) {
    auto run = [&](int threads) {
#ifdef _OPENMP
      const int prev = omp_get_max_threads();
      omp_set_num_threads(threads);
#endif
      Tensor x = rnd({t1->cin() * segs->total}, 16).to(DType::F32);
      Tensor w = rnd({t1->cout(), t1->cin(), 5}, 17, 0.1).to(DType::F32);
      w.set_requires_grad(true);
      Tensor y = ops::skeleton_conv(x, w, Tensor(), t1, segs, 0.2);
      Tensor g = grad({ops::sum(ops::square(y))}, {w})[0];
#ifdef _OPENMP
      omp_set_num_threads(prev);
#endif
      return std::make_pair(y, g);
    };
    const int n = std::max(2, kern::max_threads());
    auto a = run(1), b = run(n);
    auto same = [](const Tensor& p, const Tensor& q) {
      return std::memcmp(p.contiguous().raw_data(), q.contiguous().raw_data(), p.numel() * dtype_size(p.dtype())) == 0;
    };
    r.passed = same(a.first, b.first) && same(a.second, b.second);
    r.detail = fmt::format("1 vs {} threads: {}", n, r.passed ? "identical bits" : "bits differ");
  }));
  if (cuda::available())
    add(timed("CUDA = CPU: conv forward/backward and the fused gradient penalty (float64, " + cuda::device_name() + ")",
              [&](SelfCheckResult& r) {
                Topology head = ConvTopology::dense(1, t2->cout(), 5);
                auto run = [&](Device d) {
                  auto leaf = [d](Tensor t) { return t.to(d).set_requires_grad(true); };
                  std::vector<ops::CriticLayer> layers = {
                      {leaf(rnd({t1->cout(), t1->cin(), 5}, 18, 0.2)), rnd({t1->cout()}, 19, 0.1).to(d), t1},
                      {leaf(rnd({t2->cout(), t2->cin(), 5}, 20, 0.2)), rnd({t2->cout()}, 21, 0.1).to(d), t2},
                      {leaf(rnd({1, t2->cout(), 5}, 22, 0.2)), rnd({1}, 23, 0.1).to(d), head}};
                  Tensor x = leaf(rnd({t1->cin() * segs->total}, 24));
                  Tensor y = ops::critic_forward(x, layers, 0.2, segs);
                  Tensor loss = ops::add(ops::sum(ops::square(y)),
                                         ops::critic_gradient_penalty(x.detach(), layers, 0.2, segs, {0.5, 0.5}));
                  std::vector<Tensor> res = grad({loss}, {x, layers[0].w, layers[1].w, layers[2].w});
                  res.push_back(loss);
                  for (auto& t : res) t = t.to(Device::CPU);
                  return res;
                };
                auto c = run(Device::CPU), g = run(Device::CUDA);
                double e = 0;
                for (size_t i = 0; i < c.size(); ++i) e = std::max(e, max_rel(g[i], c[i]));
                r.passed = e < 1e-11;
                r.detail = fmt::format("max relative difference {:.2e} (tolerance 1e-11, float64)", e);
              }));
  return out;
}

}  // namespace sb
