// Benchmark of the skeleton-convolution CPU kernels on the SPEC §11 shapes: the 29-entity Mixamo topology
// (built here from the SPEC §3 rules, checked against its Σ|N| = 167), layers 174->145->261->261->174 and
// the critic's 261->1 head, T = 360, batch 2, 2 OpenMP threads by default. Times forward (bias + leaky
// epilogue), backward-data, backward-weight (+bias) and the GP double backward (weight part + eps_out)
// against (a) the same kernels on a dense geometry (one input entity read by every output entity: the
// same loops without block skipping) and (b) Eigen GEMM over an im2col, single-threaded
// (EIGEN_DONT_PARALLELIZE) and with the two batch elements on two OpenMP threads.
// GFLOP/s are masked-effective: 2 x masked weights x frames x batch per conv (the double backward does two)
// divided by the time, for every peer, so a column compares how fast the same layer result arrives;
// the dense peers' own raw rate is printed in parentheses. Median of --reps repetitions.
// Usage: bench_skeleton_conv [--threads N] [--frames T] [--reps R] [--stat median|min|cpu]. Results:
// docs/performance.md.
#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "bench/mixamo_topology.h"
#include "bench/timing.h"
#include "kernels/skeleton_conv.h"

using namespace sb::kern;
using sb::bench::mixamo_topology;
using sb::bench::Topology;

namespace {

// ---- timing -----------------------------------------------------------------------------------------

bool g_use_min = false;  // --stat min: the fastest repetition (for a machine shared with other work)
bool g_use_cpu = false;  // --stat cpu: min of the calling thread's CPU time (only meaningful with --threads 1)

double now_ms() { return g_use_cpu ? sb::bench::thread_cpu_ms() : sb::bench::wall_ms(); }

double median_ms(int reps, const std::function<void()>& f) {
  const std::vector<double> ms = sb::bench::sorted_times_ms(reps, f, now_ms);
  return g_use_min ? ms.front() : ms[ms.size() / 2];
}

std::vector<float> random_vec(size_t n, uint32_t seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> v(n);
  for (float& x : v) x = u(gen);
  return v;
}

// ---- Eigen im2col peer -------------------------------------------------------------------------------

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MapR = Eigen::Map<RowMat>;
using MapCR = Eigen::Map<const RowMat>;

// Dense conv of one segment as GEMMs: Y (Cout x L) = W (Cout x Cin*K) * cols (Cin*K x L),
// cols[i*K + m][t] = reflectpad(x)[i][t + m].
struct EigenConv {
  int64_t cin, cout, K, L;
  RowMat cols, gcols;

  void im2col(const float* x) {
    const int64_t p = (K - 1) / 2;
    cols.resize(cin * K, L);
    for (int64_t i = 0; i < cin; ++i)
      for (int64_t m = 0; m < K; ++m) {
        float* c = cols.data() + (i * K + m) * L;
        const float* xi = x + i * L;
        for (int64_t t = 0; t < L; ++t) {
          int64_t s = t + m - p;
          s = s < 0 ? -s : (s >= L ? 2 * (L - 1) - s : s);
          c[t] = xi[s];
        }
      }
  }
  void forward(const float* x, const float* w, const float* b, float* y) {
    im2col(x);
    MapR Y(y, cout, L);
    Y.noalias() = MapCR(w, cout, cin * K) * cols;
    for (int64_t o = 0; o < cout; ++o)
      for (int64_t t = 0; t < L; ++t) {
        const float v = Y(o, t) + b[o];
        Y(o, t) = v > 0 ? v : 0.2f * v;
      }
  }
  void backward_data(const float* gy, const float* w, float* gx) {
    const int64_t p = (K - 1) / 2;
    gcols.noalias() = MapCR(w, cout, cin * K).transpose() * MapCR(gy, cout, L);
    std::fill(gx, gx + cin * L, 0.f);
    for (int64_t i = 0; i < cin; ++i)
      for (int64_t m = 0; m < K; ++m) {
        const float* c = gcols.data() + (i * K + m) * L;
        for (int64_t t = 0; t < L; ++t) {
          int64_t s = t + m - p;
          s = s < 0 ? -s : (s >= L ? 2 * (L - 1) - s : s);
          gx[i * L + s] += c[t];
        }
      }
  }
  void backward_weight(const float* x, const float* gy, float* gw, float* gb, bool accumulate) {
    im2col(x);
    MapR GW(gw, cout, cin * K);
    if (accumulate)
      GW.noalias() += MapCR(gy, cout, L) * cols.transpose();
    else
      GW.noalias() = MapCR(gy, cout, L) * cols.transpose();
    if (gb)
      for (int64_t o = 0; o < cout; ++o) gb[o] = MapCR(gy, cout, L).row(o).sum();
  }
};

// ---- one layer ---------------------------------------------------------------------------------------

struct Layer {
  const char* name;
  int64_t cin_per, cout_per;  // per entity; the head is dense (1 x 1 entities)
  bool head;
};

struct Row {
  std::string layer, kernel;
  double flop_masked;  // per call
  double flop_dense;
  double ms_sparse, ms_dense, ms_eigen1, ms_eigen2;
};

template <class F>
void for_batch(int threads, int64_t B, F&& f) {
#ifdef _OPENMP
#pragma omp parallel for num_threads(threads) schedule(static)
#endif
  for (int64_t b = 0; b < B; ++b) f(b);
}

std::vector<Row> bench_layer(const Layer& ly, const Topology& topo, int64_t T, int64_t B, int reps, int threads) {
  const Topology dense1{1, {0, 1}, {0}};
  const int64_t E = topo.entities, K = 5;
  // Sparse geometry: the Mixamo mask (or the head: plain dense conv, which is its own dense peer).
  SkelConvGeom gs;
  if (ly.head) {
    gs.entities_out = gs.entities_in = 1;
    gs.cout_per = 1;
    gs.cin_per = ly.cin_per * E;
    gs.nbr_ptr = dense1.ptr.data();
    gs.nbr_idx = dense1.idx.data();
  } else {
    gs.entities_out = gs.entities_in = E;
    gs.cout_per = ly.cout_per;
    gs.cin_per = ly.cin_per;
    gs.nbr_ptr = topo.ptr.data();
    gs.nbr_idx = topo.idx.data();
  }
  gs.ksize = K;
  // Dense peer: the same entity split of the outputs (same parallel items), each reading all inputs.
  std::vector<int32_t> dptr(static_cast<size_t>(gs.entities_out + 1)), didx(static_cast<size_t>(gs.entities_out), 0);
  for (int64_t e = 0; e <= gs.entities_out; ++e) dptr[e] = static_cast<int32_t>(e);
  SkelConvGeom gd = gs;
  gd.entities_in = 1;
  gd.cin_per = gs.cin();
  gd.nbr_ptr = dptr.data();
  gd.nbr_idx = didx.data();

  const int64_t Cin = gs.cin(), Cout = gs.cout();
  std::vector<int64_t> len(static_cast<size_t>(B), T), start(static_cast<size_t>(B));
  for (int64_t b = 0; b < B; ++b) start[b] = b * T;
  Segments s{B, len.data(), start.data(), B * T};

  int64_t nbr_total = gs.nbr_ptr[gs.entities_out];
  const double masked_w = static_cast<double>(nbr_total) * gs.cin_per * gs.cout_per * K;
  const double dense_w = static_cast<double>(Cin) * Cout * K;
  const double fm = 2.0 * masked_w * T * B, fd = 2.0 * dense_w * T * B;

  auto x = random_vec(Cin * B * T, 1), gy = random_vec(Cout * B * T, 2), u = random_vec(Cout * B * T, 3);
  auto w = random_vec(Cout * Cin * K, 4), bias = random_vec(Cout, 5);
  std::vector<float> y(Cout * B * T), gx(Cin * B * T), gw(Cout * Cin * K), gb(Cout), eps(Cout * B * T);
  std::vector<EigenConv> ec(static_cast<size_t>(B), EigenConv{Cin, Cout, K, T, {}, {}});
  std::vector<std::vector<float>> gw_part(static_cast<size_t>(B), std::vector<float>(gw.size()));
  std::vector<float> gb_part(Cout * B);

  auto sparse_and_dense = [&](const SkelConvGeom& g, int which) -> std::function<void()> {
    switch (which) {
      case 0:
        return [&, g] { skeleton_conv_forward<float>(g, s, x.data(), w.data(), bias.data(), y.data(), true, 0.2f); };
      case 1:
        return [&, g] { skeleton_conv_backward_data<float>(g, s, gy.data(), nullptr, 0.f, w.data(), gx.data()); };
      case 2:
        return [&, g] {
          skeleton_conv_backward_weight<float>(g, s, x.data(), gy.data(), nullptr, 0.f, gw.data(), gb.data());
        };
      default:
        return [&, g] {
          skeleton_conv_double_backward<float>(g, s, x.data(), gy.data(), nullptr, w.data(), u.data(), 0.2f, true,
                                               nullptr, gw.data(), eps.data());
        };
    }
  };
  // Eigen: per batch element on `th` threads; weight gradients summed over the batch afterwards.
  auto eigen = [&](int which, int th) -> std::function<void()> {
    return [&, which, th] {
      for_batch(th, B, [&](int64_t b) {
        const float* xb = x.data() + Cin * T * b;
        const float* gyb = gy.data() + Cout * T * b;
        if (which == 0) ec[b].forward(xb, w.data(), bias.data(), y.data() + Cout * T * b);
        if (which == 1) ec[b].backward_data(gyb, w.data(), gx.data() + Cin * T * b);
        if (which == 2) ec[b].backward_weight(xb, gyb, gw_part[b].data(), gb_part.data() + Cout * b, false);
        if (which == 3) {
          ec[b].backward_weight(xb, gyb, gw_part[b].data(), nullptr, false);
          MapR Ev(eps.data() + Cout * T * b, Cout, T);
          Ev.noalias() = MapCR(w.data(), Cout, Cin * K) * ec[b].cols;
          const float* ub = u.data() + Cout * T * b;
          for (int64_t n = 0; n < Cout * T; ++n) Ev.data()[n] = ub[n] > 0 ? Ev.data()[n] : 0.2f * Ev.data()[n];
        }
      });
      if (which >= 2)
        for (int64_t b = 0; b < B; ++b)
          for (size_t n = 0; n < gw.size(); ++n) gw[n] += gw_part[b][n];
    };
  };

  const char* names[4] = {"forward", "backward_data", "backward_weight", "double_backward"};
  std::vector<Row> rows;
  for (int which = 0; which < 4; ++which) {
    const double mult = which == 3 ? 2.0 : 1.0;  // double backward: weight gradient + a conv
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    Row r{ly.name, names[which], fm * mult, fd * mult, 0, 0, 0, 0};
    r.ms_sparse = median_ms(reps, sparse_and_dense(gs, which));
    r.ms_dense = ly.head ? r.ms_sparse : median_ms(reps, sparse_and_dense(gd, which));
    r.ms_eigen1 = median_ms(reps, eigen(which, 1));
    r.ms_eigen2 = median_ms(reps, eigen(which, static_cast<int>(std::min<int64_t>(threads, B))));
    rows.push_back(r);
  }
  return rows;
}

double gflops(double flop, double ms) { return flop / (ms * 1e6); }

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, reps = 21;
  int64_t T = 360, B = 2;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string k = argv[a];
    if (k == "--threads")
      threads = std::atoi(argv[a + 1]);
    else if (k == "--frames")
      T = std::atoll(argv[a + 1]);
    else if (k == "--reps")
      reps = std::atoi(argv[a + 1]);
    else if (k == "--stat") {
      g_use_min = std::string(argv[a + 1]) != "median";
      g_use_cpu = std::string(argv[a + 1]) == "cpu";
    } else {
      std::fprintf(stderr,
                   "usage: bench_skeleton_conv [--threads N] [--frames T] [--reps R] [--stat median|min|cpu]\n");
      return 2;
    }
  }
  const Topology topo = mixamo_topology();
  const int64_t sum_n = topo.ptr.back();
  std::printf("Mixamo topology: %lld entities, sum |N| = %lld (%.1f%% of %lld)\n",
              static_cast<long long>(topo.entities), static_cast<long long>(sum_n),
              100.0 * sum_n / (topo.entities * topo.entities), static_cast<long long>(topo.entities * topo.entities));
  if (topo.entities != 29 || sum_n != 167) {
    std::fprintf(stderr, "bench_skeleton_conv: expected 29 entities and sum |N| = 167 (SPEC §3)\n");
    return 1;
  }
  std::printf("T = %lld, batch %lld, %d threads (Eigen: 1 thread, and %lld threads over the batch), %s of %d\n",
              static_cast<long long>(T), static_cast<long long>(B), threads,
              static_cast<long long>(std::min<int64_t>(threads, B)),
              g_use_cpu   ? "min thread-CPU time"
              : g_use_min ? "min"
                          : "median",
              reps);
  std::printf("GFLOP/s are masked-effective (2 x masked weights x frames x batch / time); (raw dense rate)\n\n");

  const std::vector<Layer> layers = {
      {"174->145", 6, 5, false}, {"145->261", 5, 9, false}, {"261->261", 9, 9, false},
      {"261->174", 9, 6, false}, {"261->1 D", 9, 1, true},
  };
  std::vector<Row> all;
  for (const Layer& ly : layers) {
    auto rows = bench_layer(ly, topo, T, B, reps, threads);
    all.insert(all.end(), rows.begin(), rows.end());
  }
  std::printf(
      "| layer | kernel | MFLOP masked | skeleton_conv ms | GFLOP/s | dense ref ms | GFLOP/s (raw) | Eigen 1T ms |"
      " GFLOP/s (raw) | Eigen batch-%dT ms | GFLOP/s (raw) |\n",
      static_cast<int>(std::min<int64_t>(threads, B)));
  std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : all)
    std::printf("| %s | %s | %.1f | %.3f | %.1f | %.3f | %.1f (%.1f) | %.3f | %.1f (%.1f) | %.3f | %.1f (%.1f) |\n",
                r.layer.c_str(), r.kernel.c_str(), r.flop_masked / 1e6, r.ms_sparse, gflops(r.flop_masked, r.ms_sparse),
                r.ms_dense, gflops(r.flop_masked, r.ms_dense), gflops(r.flop_dense, r.ms_dense), r.ms_eigen1,
                gflops(r.flop_masked, r.ms_eigen1), gflops(r.flop_dense, r.ms_eigen1), r.ms_eigen2,
                gflops(r.flop_masked, r.ms_eigen2), gflops(r.flop_dense, r.ms_eigen2));
  // Aggregates per kernel over the G trunk (first four layers) + head.
  std::printf(
      "\n| kernel (all 5 layers) | skeleton_conv GFLOP/s | dense ref | Eigen 1T | Eigen batch "
      "|\n|---|---:|---:|---:|---:|\n");
  double tot_time[4] = {0, 0, 0, 0}, tot_flop[4] = {0, 0, 0, 0};
  const char* names[4] = {"forward", "backward_data", "backward_weight", "double_backward"};
  for (int k = 0; k < 4; ++k) {
    double f = 0, ts = 0, td = 0, t1 = 0, t2 = 0;
    for (const Row& r : all)
      if (r.kernel == names[k]) {
        f += r.flop_masked;
        ts += r.ms_sparse;
        td += r.ms_dense;
        t1 += r.ms_eigen1;
        t2 += r.ms_eigen2;
      }
    tot_time[k] = ts;
    tot_flop[k] = f;
    std::printf("| %s | %.1f | %.1f | %.1f | %.1f |\n", names[k], gflops(f, ts), gflops(f, td), gflops(f, t1),
                gflops(f, t2));
  }
  // A training mix of forward : backward-data : backward-weight = 1 : 1 : 1 by FLOPs.
  const double mix = 3.0 / (tot_time[0] / tot_flop[0] + tot_time[1] / tot_flop[1] + tot_time[2] / tot_flop[2]) / 1e6;
  std::printf(
      "\nmix fwd:bwd-data:bwd-weight = 1:1:1 -> %.1f GFLOP/s masked; quick preset (19 TFLOP masked) ~ %.1f min of conv "
      "time\n",
      mix, 19e12 / (mix * 1e9) / 60.0);
  return 0;
}
