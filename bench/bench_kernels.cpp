// Benchmark of the CPU kernels that training runs besides the skeleton convolution (which has
// bench/bench_skeleton_conv.cpp): SPADE/FiLM modulation forward and backward (kernels/modulate.h), linear
// resampling between the pyramid's stages and its adjoint (kernels/resample.h), the gradient-penalty seed
// (kernels/gradient_penalty.h), reflect padding and its adjoint (kernels/pad.h) and the per-channel segment
// sums and broadcast (kernels/segment_reduce.h), the fused contact loss forward and backward
// (kernels/contact_loss.h, a Mixamo-like 24-joint tree with four foot contacts). Shapes of SPEC §11: Mixamo C = 174
// (the layer widths 145 / 261 for padding and bias sums), batch 2 as two ragged segments, T = 360 and the stage lengths
// 72, 96, 128, 170, 226, 301, 360; float32 as training runs.
// Prints, per kernel, shape and thread count, the fastest and the median wall time of --reps repetitions
// (after two warm-up calls) and the memory traffic at the fastest one: GB/s = (bytes the kernel must read
// + bytes it writes) / time, each array counted once (a lower bound on what moves).
// Usage: bench_kernels [--threads 1,2] [--reps R] [--only NAME]. Results: docs/performance.md ("Other CPU kernels").
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "bench/timing.h"
#include "kernels/contact_loss.h"
#include "kernels/gradient_penalty.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"

using namespace sb::kern;

namespace {

constexpr int64_t kC = 174;                                              // Mixamo features per frame
const std::vector<int64_t> kStages = {72, 96, 128, 170, 226, 301, 360};  // SPEC §11 stage lengths
constexpr int64_t kBatch = 2;

struct Options {
  std::vector<int> threads = {1, 2};
  int reps = 41;
  std::string only;
};

// The fastest and the median of `reps` timed calls of f, after two warm-up calls.
struct Timing {
  double min_ms, median_ms;
};
Timing time_it(int reps, const std::function<void()>& f) {
  const std::vector<double> ms = sb::bench::sorted_times_ms(reps, f);
  return {ms.front(), ms[ms.size() / 2]};
}

std::vector<float> random_vec(int64_t n, uint32_t seed, float lo = -1.f, float hi = 1.f) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(static_cast<size_t>(n));
  for (float& x : v) x = u(gen);
  return v;
}

// A batch of equal segments with its own arrays (kern::Segments only points at them).
struct Batch {
  std::vector<int64_t> len, start;
  explicit Batch(int64_t L) : len(kBatch, L), start(kBatch) {
    for (int64_t k = 1; k < kBatch; ++k) start[k] = start[k - 1] + L;
  }
  Segments view() const { return {kBatch, len.data(), start.data(), kBatch * len[0]}; }
  int64_t frames() const { return kBatch * len[0]; }
};

// One benchmark entry: a name, its shape in words, the bytes it moves and the call.
struct Entry {
  std::string name, shape;
  double bytes;
  std::function<void()> call;
};

void run_entry(const Options& o, const Entry& e) {
  if (!o.only.empty() && e.name.find(o.only) == std::string::npos) return;
  for (int t : o.threads) {
#ifdef _OPENMP
    omp_set_num_threads(t);
#endif
    const Timing tm = time_it(o.reps, e.call);
    std::printf("%-28s %-30s %2d  %9.4f  %9.4f  %7.2f\n", e.name.c_str(), e.shape.c_str(), t, tm.min_ms, tm.median_ms,
                e.bytes / (tm.min_ms * 1e6));
  }
}

std::string shape_of(int64_t C, int64_t L) {
  std::ostringstream s;
  s << "C " << C << " x 2 x " << L;
  return s.str();
}

// Modulation as the conditioned stages run it: SPADE (1 + gamma) without normalisation (the SPEC §12
// default) and with instance norm, C = 174 at every stage length.
void bench_modulate(const Options& o) {
  for (NormKind norm : {NormKind::None, NormKind::Instance}) {
    for (int64_t L : kStages) {
      const Batch b(L);
      const int64_t n = kC * b.frames();
      auto h = random_vec(n, 1), gamma = random_vec(n, 2), beta = random_vec(n, 3), gout = random_vec(n, 4);
      std::vector<float> out(n), gh(n), gg(n), gb(n), mean(kBatch * kC), rstd(kBatch * kC);
      ModulateDesc d;
      d.channels = kC;
      d.norm = norm;
      const std::string tag = norm == NormKind::None ? " spade" : " spade+inst";
      float* m = norm == NormKind::None ? nullptr : mean.data();  // statistics: instance norm only
      float* r = norm == NormKind::None ? nullptr : rstd.data();
      run_entry(o, {"modulate_forward" + tag, shape_of(kC, L), 4.0 * n * sizeof(float), [&] {
                      modulate_forward<float>(d, b.view(), h.data(), gamma.data(), beta.data(), out.data(), m, r);
                    }});
      run_entry(o, {"modulate_backward" + tag, shape_of(kC, L), 6.0 * n * sizeof(float), [&] {
                      modulate_backward<float>(d, b.view(), h.data(), gamma.data(), gout.data(), m, r, gh.data(),
                                               gg.data(), gb.data());
                    }});
    }
  }
}

// Upsampling between consecutive stages (the generator's chain), C = 174.
void bench_resample(const Options& o) {
  for (size_t s = 0; s + 1 < kStages.size(); ++s) {
    const Batch in(kStages[s]), out(kStages[s + 1]);
    const int64_t ni = kC * in.frames(), no = kC * out.frames();
    auto x = random_vec(ni, 5), gy = random_vec(no, 6);
    std::vector<float> y(no), gx(ni);
    std::ostringstream shape;
    shape << "C 174 x 2 x " << kStages[s] << " -> " << kStages[s + 1];
    const double bytes = static_cast<double>(ni + no) * sizeof(float);
    run_entry(o, {"resample_linear_forward", shape.str(), bytes,
                  [&] { resample_linear_forward<float>(kC, in.view(), out.view(), x.data(), y.data()); }});
    run_entry(o, {"resample_linear_adjoint", shape.str(), bytes,
                  [&] { resample_linear_adjoint<float>(kC, in.view(), out.view(), gy.data(), gx.data()); }});
  }
}

// The penalty seed on the critic's input gradient (C = 174) at every stage length.
void bench_gradient_penalty(const Options& o) {
  for (int64_t L : kStages) {
    const Batch b(L);
    const int64_t n = kC * b.frames();
    auto g = random_vec(n, 7);
    std::vector<float> coef(kBatch, 0.5f), penalty(kBatch), seed(n);
    run_entry(o, {"gradient_penalty_seed", shape_of(kC, L), 2.0 * n * sizeof(float), [&] {
                    gradient_penalty_seed<float>(kC, b.view(), g.data(), coef.data(), false, penalty.data(),
                                                 seed.data());
                  }});
  }
}

// Reflect padding by 2 (kernel 5) before a conv, at the layer input widths, at the shortest and longest
// stage.
void bench_pad(const Options& o) {
  for (int64_t C : {int64_t(174), int64_t(145), int64_t(261)}) {
    for (int64_t L : {kStages.front(), kStages.back()}) {
      const Batch b(L);
      const int64_t pad = 2, ni = C * b.frames(), np = C * (b.frames() + 2 * pad * kBatch);
      auto x = random_vec(ni, 8), gy = random_vec(np, 9);
      std::vector<float> y(np), gx(ni);
      const double bytes = static_cast<double>(ni + np) * sizeof(float);
      run_entry(o, {"reflect_pad_forward", shape_of(C, L), bytes,
                    [&] { reflect_pad_forward<float>(C, b.view(), pad, x.data(), y.data()); }});
      run_entry(o, {"reflect_pad_adjoint", shape_of(C, L), bytes,
                    [&] { reflect_pad_adjoint<float>(C, b.view(), pad, gy.data(), gx.data()); }});
    }
  }
}

// Bias gradients (the sum over all segments and frames) and their broadcast, at the layer output widths.
void bench_segment_reduce(const Options& o) {
  for (int64_t C : {int64_t(174), int64_t(261)}) {
    for (int64_t L : {kStages.front(), kStages.back()}) {
      const Batch b(L);
      const int64_t n = C * b.frames();
      auto x = random_vec(n, 10), v = random_vec(C, 11);
      std::vector<float> y(C), xb(n);
      const double bytes = static_cast<double>(n + C) * sizeof(float);
      run_entry(o, {"segment_channel_sum", shape_of(C, L), bytes,
                    [&] { segment_channel_sum<float>(C, b.view(), false, x.data(), y.data()); }});
      run_entry(o, {"segment_channel_broadcast", shape_of(C, L), bytes,
                    [&] { segment_channel_broadcast<float>(C, b.view(), false, v.data(), xb.data()); }});
    }
  }
}

// The generator's contact loss for both motions of a stage: a Mixamo-like tree of 24 joints (hips, spine,
// neck, head, arms, legs with toes and toe ends) whose 29 entities give C = 174, contacts on the feet and toes.
void bench_contact_loss(const Options& o) {
  const std::vector<int> parents = {-1, 0, 1, 2, 3, 4, 3, 6, 7, 8, 3, 10, 11, 12, 0, 14, 15, 16, 17, 0, 19, 20, 21, 22};
  const std::vector<int> contacts = {16, 17, 21, 22};
  ContactChains g;
  g.joints = static_cast<int64_t>(parents.size());
  g.contacts = static_cast<int>(contacts.size());
  for (size_t c = 0; c < contacts.size(); ++c) {
    std::vector<int> up;
    for (int j = contacts[c]; j >= 0; j = parents[static_cast<size_t>(j)]) up.push_back(j);
    g.path_len[c] = static_cast<int>(up.size());
    for (size_t i = 0; i < up.size(); ++i) g.path[c][i] = up[up.size() - 1 - i];
  }
  const int64_t C = g.channels();
  for (int64_t L : {kStages.front(), kStages.back()}) {
    const Batch b(L);
    const int64_t n = C * b.frames(), nl = b.frames() * g.contacts * 3;
    auto f = random_vec(n, 20), off = random_vec(kBatch * g.joints * 3, 21, -0.3f, 0.3f);
    std::vector<float> local(static_cast<size_t>(nl)), seg(kBatch), out(1), gf(static_cast<size_t>(n));
    const float gout = 1.f;
    run_entry(o, {"contact_loss_forward", shape_of(C, L), static_cast<double>(n + nl) * sizeof(float), [&] {
                    contact_loss_forward<float>(g, b.view(), f.data(), off.data(), 0.5f, local.data(), seg.data(),
                                                out.data());
                  }});
    run_entry(o, {"contact_loss_backward", shape_of(C, L), static_cast<double>(2 * n + nl) * sizeof(float), [&] {
                    contact_loss_backward<float>(g, b.view(), f.data(), off.data(), local.data(), &gout, 0.5f,
                                                 gf.data());
                  }});
  }
}

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> v;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) v.push_back(std::atoi(item.c_str()));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string k = argv[a];
    if (k == "--threads" && a + 1 < argc) {
      o.threads = parse_list(argv[++a]);
    } else if (k == "--reps" && a + 1 < argc) {
      o.reps = std::max(1, std::atoi(argv[++a]));
    } else if (k == "--only" && a + 1 < argc) {
      o.only = argv[++a];
    } else {
      std::fprintf(stderr, "usage: bench_kernels [--threads 1,2] [--reps R] [--only NAME]\n");
      return 2;
    }
  }
  std::printf("%-28s %-30s %2s  %9s  %9s  %7s\n", "kernel", "shape (float32)", "th", "min ms", "median ms", "GB/s");
  bench_modulate(o);
  bench_resample(o);
  bench_gradient_penalty(o);
  bench_pad(o);
  bench_segment_reduce(o);
  bench_contact_loss(o);
  return 0;
}
