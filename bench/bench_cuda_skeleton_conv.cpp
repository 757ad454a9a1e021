// Benchmark of the CUDA skeleton-convolution kernels (kernels/cuda/skeleton_conv.cu, declared in
// kernels/skeleton_conv.h) on the SPEC §11 shapes of bench/bench_skeleton_conv.cpp: the 29-entity Mixamo
// topology (Σ|N| = 167), layers 174->145->261->261->174 (6/5/9/9/6 channels per entity) and the critic's
// plain 261->1 head, kernel 5 with reflect padding, T = 360, batch 2 and batch 8 (segments of T frames).
// Times forward (bias + leaky 0.2 epilogue), backward_data, backward_weight (+bias) and the GP double
// backward (weight part + eps_out) with cudaEvent pairs around each call on the default stream: warm-up,
// then the median (and minimum) of --reps calls. GFLOP/s are masked-effective as in docs/performance.md:
// 2 x masked weights x frames x batch per conv (the double backward counts two) divided by the time.
// Before timing, each kernel's output is compared once with the CPU kernel (kernels/skeleton_conv.h) on
// the same inputs: "rel err" is max|gpu - cpu| / max|cpu| (float32; the tests require ~1e-5).
//
// The problem is written to a JSON file (--geometry, default ./skeleton_conv_geometry.json): neighbour
// lists and channels per entity of every layer, ksize, T, batches, and after the run this bench's
// timings, so bench/peer_torch_skeleton_conv.py --geometry PATH times the same problem with cuDNN and
// prints the two side by side.
// Usage: bench_cuda_skeleton_conv [--reps R] [--warmup W] [--frames T] [--batches 2,8] [--geometry PATH|none]
//                                 [--budget-ms MS] [--no-parity]
// Builds in CUDA builds only (SKELBLEND_HAS_CUDA); a CPU-only build's binary says so and exits 0.
#include <cstdio>

#ifdef SKELBLEND_HAS_CUDA
#include <cuda_runtime.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <functional>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bench/mixamo_topology.h"
#include "kernels/segments.h"
#include "kernels/skeleton_conv.h"

using namespace sb::kern;
using sb::bench::mixamo_topology;
using sb::bench::Topology;

namespace {

// ---- CUDA runtime checks ----------------------------------------------------------------------------

[[noreturn]] void cuda_fail(cudaError_t e, const char* call, const char* file, int line) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "CUDA error %s (%s) in %s at %s:%d", cudaGetErrorName(e), cudaGetErrorString(e), call,
                file, line);
  throw std::runtime_error(buf);
}
#define BENCH_CUDA(call)                                                             \
  do {                                                                               \
    cudaError_t bench_err_ = (call);                                                 \
    if (bench_err_ != cudaSuccess) cuda_fail(bench_err_, #call, __FILE__, __LINE__); \
  } while (0)

template <class T>
class DevBuf {
 public:
  DevBuf() = default;
  explicit DevBuf(size_t n) : n_(n) {
    if (n_) BENCH_CUDA(cudaMalloc(reinterpret_cast<void**>(&p_), n_ * sizeof(T)));
  }
  explicit DevBuf(const std::vector<T>& h) : DevBuf(h.size()) { upload(h); }
  ~DevBuf() {
    if (p_) cudaFree(p_);  // no check: may run while an exception unwinds
  }
  DevBuf(const DevBuf&) = delete;
  DevBuf& operator=(const DevBuf&) = delete;
  DevBuf(DevBuf&& o) noexcept : p_(std::exchange(o.p_, nullptr)), n_(std::exchange(o.n_, 0)) {}
  DevBuf& operator=(DevBuf&& o) noexcept {
    std::swap(p_, o.p_);
    std::swap(n_, o.n_);
    return *this;
  }
  T* get() const { return p_; }
  size_t size() const { return n_; }
  void upload(const std::vector<T>& h) {
    if (h.size() != n_) throw std::runtime_error("DevBuf::upload: size mismatch");
    if (n_) BENCH_CUDA(cudaMemcpy(p_, h.data(), n_ * sizeof(T), cudaMemcpyHostToDevice));
  }
  std::vector<T> download() const {
    std::vector<T> h(n_);
    if (n_) BENCH_CUDA(cudaMemcpy(h.data(), p_, n_ * sizeof(T), cudaMemcpyDeviceToHost));
    return h;
  }
  void zero() {
    if (n_) BENCH_CUDA(cudaMemset(p_, 0, n_ * sizeof(T)));
  }

 private:
  T* p_ = nullptr;
  size_t n_ = 0;
};

// ---- layers -----------------------------------------------------------------------------------------

struct LayerSpec {
  const char* name;
  int64_t cin_per, cout_per;  // per entity; the head is dense (1 x 1 entities)
  bool head;
};

struct LayerGeom {
  std::string name;
  bool head = false;
  int64_t eo = 1, ei = 1, cout_per = 1, cin_per = 1, ksize = 5;
  std::vector<int32_t> ptr, idx, rptr, ridx;
  int64_t cout() const { return eo * cout_per; }
  int64_t cin() const { return ei * cin_per; }
  double masked_weights() const { return static_cast<double>(idx.size()) * cout_per * cin_per * ksize; }
};

LayerGeom make_layer(const LayerSpec& s, const Topology& topo, int64_t K) {
  LayerGeom L;
  L.name = s.name;
  L.head = s.head;
  L.ksize = K;
  if (s.head) {  // plain dense conv: one entity holding all channels
    L.eo = L.ei = 1;
    L.cout_per = s.cout_per;
    L.cin_per = s.cin_per * topo.entities;
    L.ptr = {0, 1};
    L.idx = {0};
  } else {
    L.eo = L.ei = topo.entities;
    L.cout_per = s.cout_per;
    L.cin_per = s.cin_per;
    L.ptr = topo.ptr;
    L.idx = topo.idx;
  }
  SkelConvGeom g;
  g.entities_out = L.eo;
  g.entities_in = L.ei;
  g.nbr_ptr = L.ptr.data();
  g.nbr_idx = L.idx.data();
  skeleton_conv_reverse_lists(g, &L.rptr, &L.ridx);
  return L;
}

// The geometry's host lists plus their device copies.
struct DevGeom {
  DevBuf<int32_t> ptr, idx, rptr, ridx;
  SkelConvGeom g;
  explicit DevGeom(const LayerGeom& L) : ptr(L.ptr), idx(L.idx), rptr(L.rptr), ridx(L.ridx) {
    g.entities_out = L.eo;
    g.entities_in = L.ei;
    g.cout_per = L.cout_per;
    g.cin_per = L.cin_per;
    g.ksize = L.ksize;
    g.nbr_ptr = L.ptr.data();
    g.nbr_idx = L.idx.data();
    g.rev_ptr = L.rptr.data();
    g.rev_idx = L.ridx.data();
    g.d_nbr_ptr = ptr.get();
    g.d_nbr_idx = idx.get();
    g.d_rev_ptr = rptr.get();
    g.d_rev_idx = ridx.get();
  }
};

// B segments of T frames: host table plus device copies.
struct DevSegs {
  std::vector<int64_t> len, start;
  DevBuf<int64_t> dlen, dstart;
  Segments s;
  DevSegs(int64_t B, int64_t T) : len(static_cast<size_t>(B), T), start(static_cast<size_t>(B)) {
    for (int64_t b = 0; b < B; ++b) start[b] = b * T;
    dlen = DevBuf<int64_t>(len);
    dstart = DevBuf<int64_t>(start);
    s.count = B;
    s.len = len.data();
    s.start = start.data();
    s.total = B * T;
    s.d_len = dlen.get();
    s.d_start = dstart.get();
  }
};

// Uniform in [-1, -0.1] u [0.1, 1]: no zeros, so a skipped term cannot hide.
std::vector<float> random_nonzero(size_t n, uint32_t seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<float> mag(0.1f, 1.f);
  std::bernoulli_distribution neg(0.5);
  std::vector<float> v(n);
  for (float& x : v) x = neg(gen) ? -mag(gen) : mag(gen);
  return v;
}

// ---- timing -----------------------------------------------------------------------------------------

struct Timing {
  double median = NAN, min = NAN;
  int reps = 0;
};

struct Events {
  std::vector<cudaEvent_t> ev;
  explicit Events(size_t n) {
    ev.reserve(n);
    for (size_t i = 0; i < n; ++i) {
      cudaEvent_t e;
      BENCH_CUDA(cudaEventCreate(&e));
      ev.push_back(e);
    }
  }
  ~Events() {
    for (cudaEvent_t e : ev) cudaEventDestroy(e);
  }
  Events(const Events&) = delete;
  Events& operator=(const Events&) = delete;
};

// Warm-up calls, one call to size the run (at most budget_ms of timed calls, at least 3), then one event
// pair around each call, all enqueued back to back; a single synchronisation at the end. The median is
// the upper one (sorted[n/2]), as in the peer.
Timing time_kernel(const std::function<void()>& f, int warmup, int reps, double budget_ms) {
  for (int i = 0; i < warmup; ++i) f();
  BENCH_CUDA(cudaGetLastError());
  BENCH_CUDA(cudaDeviceSynchronize());
  Events probe(2);
  BENCH_CUDA(cudaEventRecord(probe.ev[0]));
  f();
  BENCH_CUDA(cudaEventRecord(probe.ev[1]));
  BENCH_CUDA(cudaEventSynchronize(probe.ev[1]));
  float est = 0;
  BENCH_CUDA(cudaEventElapsedTime(&est, probe.ev[0], probe.ev[1]));
  int n = reps;
  if (est > 0) n = static_cast<int>(std::min<double>(reps, std::max(3.0, budget_ms / est)));
  n = std::max(n, 1);
  Events ev(2 * static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    BENCH_CUDA(cudaEventRecord(ev.ev[2 * i]));
    f();
    BENCH_CUDA(cudaEventRecord(ev.ev[2 * i + 1]));
  }
  BENCH_CUDA(cudaEventSynchronize(ev.ev.back()));
  BENCH_CUDA(cudaGetLastError());
  std::vector<double> ms(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    float t = 0;
    BENCH_CUDA(cudaEventElapsedTime(&t, ev.ev[2 * i], ev.ev[2 * i + 1]));
    ms[i] = t;
  }
  std::sort(ms.begin(), ms.end());
  Timing r;
  r.median = ms[ms.size() / 2];
  r.min = ms.front();
  r.reps = n;
  return r;
}

// max|gpu - cpu| / max|cpu| over all entries; infinity if the GPU produced a non-finite value.
double rel_err(const std::vector<float>& gpu, const std::vector<float>& cpu) {
  double md = 0, mr = 0;
  for (size_t n = 0; n < cpu.size(); ++n) {
    if (!std::isfinite(gpu[n])) return INFINITY;
    md = std::max(md, std::fabs(static_cast<double>(gpu[n]) - cpu[n]));
    mr = std::max(mr, std::fabs(static_cast<double>(cpu[n])));
  }
  return mr > 0 ? md / mr : md;
}

// ---- one layer at one batch size --------------------------------------------------------------------

const char* const kKernels[4] = {"forward", "backward_data", "backward_weight", "double_backward"};
constexpr float kSlope = 0.2f;
constexpr double kParityTol = 1e-4;  // far above float32 reorder noise (the tests use 1e-5), far below a bug

struct Row {
  std::string layer, kernel;
  int64_t batch = 0;
  double flop = 0;  // masked, per call
  Timing t;
  double err = NAN;  // vs the CPU kernel; NaN when not checked
  std::string error;
};

double gflops(double flop, double ms) { return flop / (ms * 1e6); }

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '|' || c == '\n' || c == '\r') c = ' ';
  if (s.size() > 160) s = s.substr(0, 157) + "...";
  return s;
}

void print_row(const Row& r) {
  if (!r.error.empty()) {
    std::printf("| %s | %s | %lld | %.1f | error | | | | %s |\n", r.layer.c_str(), r.kernel.c_str(),
                static_cast<long long>(r.batch), r.flop / 1e6, one_line(r.error).c_str());
  } else {
    char err[64] = "-";
    if (!std::isnan(r.err)) std::snprintf(err, sizeof err, "%.1e%s", r.err, r.err > kParityTol ? " MISMATCH" : "");
    std::printf("| %s | %s | %lld | %.1f | %.4f | %.1f | %.4f | %d | %s |\n", r.layer.c_str(), r.kernel.c_str(),
                static_cast<long long>(r.batch), r.flop / 1e6, r.t.median, gflops(r.flop, r.t.median), r.t.min,
                r.t.reps, err);
  }
  std::fflush(stdout);
}

struct Options {
  int reps = 51, warmup = 5;
  int64_t T = 360;
  std::vector<int64_t> batches = {2, 8};
  std::string geometry = "skeleton_conv_geometry.json";
  double budget_ms = 300;  // timed calls per measurement, at most (the rep count shrinks for slow kernels)
  bool parity = true;
};

void bench_layer(const LayerGeom& L, int64_t B, const Options& o, std::vector<Row>& rows) {
  const int64_t T = o.T, K = L.ksize, Cin = L.cin(), Cout = L.cout();
  const size_t nx = static_cast<size_t>(Cin * B * T), ny = static_cast<size_t>(Cout * B * T);
  const size_t nw = static_cast<size_t>(Cout * Cin * K);
  const double fm = 2.0 * L.masked_weights() * T * B;
  const uint32_t seed = static_cast<uint32_t>(1000 * B + 10 * rows.size());

  DevGeom dg(L);
  DevSegs ds(B, T);
  const SkelConvGeom& g = dg.g;
  const Segments& s = ds.s;
  // Inputs: x also serves as the double backward's eps_in, gy as its delta, u as the saved pre-activation.
  const auto hx = random_nonzero(nx, seed + 1), hgy = random_nonzero(ny, seed + 2), hu = random_nonzero(ny, seed + 3);
  const auto hw = random_nonzero(nw, seed + 4), hb = random_nonzero(static_cast<size_t>(Cout), seed + 5);
  DevBuf<float> x(hx), gy(hgy), u(hu), w(hw), bias(hb);
  DevBuf<float> y(ny), gx(nx), gw(nw), gb(static_cast<size_t>(Cout)), eps(ny);

  for (int which = 0; which < 4; ++which) {
    Row r;
    r.layer = L.name;
    r.kernel = kKernels[which];
    r.batch = B;
    r.flop = fm * (which == 3 ? 2.0 : 1.0);  // double backward: weight gradient + a conv
    try {
      std::function<void()> call;
      switch (which) {
        case 0:
          call = [&] { gpu::skeleton_conv_forward<float>(g, s, x.get(), w.get(), bias.get(), y.get(), true, kSlope); };
          break;
        case 1:
          call = [&] { gpu::skeleton_conv_backward_data<float>(g, s, gy.get(), nullptr, 0.f, w.get(), gx.get()); };
          break;
        case 2:
          call = [&] {
            gpu::skeleton_conv_backward_weight<float>(g, s, x.get(), gy.get(), nullptr, 0.f, gw.get(), gb.get());
          };
          break;
        default:
          call = [&] {
            gpu::skeleton_conv_double_backward<float>(g, s, x.get(), gy.get(), nullptr, w.get(), u.get(), kSlope, true,
                                                      nullptr, gw.get(), eps.get());
          };
      }
      if (o.parity) {
        // One call on the device against the CPU kernel on the same inputs (gw from zero for the
        // accumulating double backward).
        gw.zero();
        call();
        BENCH_CUDA(cudaGetLastError());
        BENCH_CUDA(cudaDeviceSynchronize());
        std::vector<float> cy(ny), cgx(nx), cgw(nw, 0.f), cgb(static_cast<size_t>(Cout)), ceps(ny);
        if (which == 0) {
          skeleton_conv_forward<float>(g, s, hx.data(), hw.data(), hb.data(), cy.data(), true, kSlope);
          r.err = rel_err(y.download(), cy);
        } else if (which == 1) {
          skeleton_conv_backward_data<float>(g, s, hgy.data(), nullptr, 0.f, hw.data(), cgx.data());
          r.err = rel_err(gx.download(), cgx);
        } else if (which == 2) {
          skeleton_conv_backward_weight<float>(g, s, hx.data(), hgy.data(), nullptr, 0.f, cgw.data(), cgb.data());
          r.err = std::max(rel_err(gw.download(), cgw), rel_err(gb.download(), cgb));
        } else {
          skeleton_conv_double_backward<float>(g, s, hx.data(), hgy.data(), nullptr, hw.data(), hu.data(), kSlope, true,
                                               nullptr, cgw.data(), ceps.data());
          r.err = std::max(rel_err(gw.download(), cgw), rel_err(eps.download(), ceps));
        }
      }
      r.t = time_kernel(call, o.warmup, o.reps, o.budget_ms);
    } catch (const std::exception& e) {
      r.error = e.what();
      cudaGetLastError();  // clear a non-sticky error so the next kernel gets its own verdict
    }
    print_row(r);
    rows.push_back(r);
  }
}

// ---- the shared problem description -----------------------------------------------------------------

void json_ints(FILE* f, const std::vector<int32_t>& v) {
  std::fputc('[', f);
  for (size_t i = 0; i < v.size(); ++i) std::fprintf(f, "%s%d", i ? ", " : "", v[i]);
  std::fputc(']', f);
}

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) c = ' ';
    o += c;
  }
  return o + "\"";
}

void json_num(FILE* f, double v) {
  if (std::isfinite(v))
    std::fprintf(f, "%.6g", v);
  else
    std::fputs("null", f);
}

// Writes the geometry (and, when rows is non-null, this bench's results) to path. Returns false on an
// I/O failure (reported, not fatal: the timings still print).
bool write_json(const std::string& path, const Topology& topo, const std::vector<LayerGeom>& layers, const Options& o,
                const std::string& device, const std::vector<Row>* rows) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "bench_cuda_skeleton_conv: cannot write %s: %s\n", path.c_str(), std::strerror(errno));
    return false;
  }
  std::fprintf(f, "{\n  \"format\": \"skelblend-skeleton-conv-bench/1\",\n");
  std::fprintf(f, "  \"source\": \"bench/bench_cuda_skeleton_conv.cpp\",\n");
  std::fprintf(f, "  \"topology\": \"mixamo\",\n  \"entities\": %lld,\n", static_cast<long long>(topo.entities));
  std::fprintf(f, "  \"neighbours\": [");
  for (int64_t e = 0; e < topo.entities; ++e) {
    std::vector<int32_t> row(topo.idx.begin() + topo.ptr[e], topo.idx.begin() + topo.ptr[e + 1]);
    std::fprintf(f, "%s", e ? ", " : "");
    json_ints(f, row);
  }
  std::fprintf(f, "],\n  \"ksize\": %lld,\n  \"padding\": \"reflect\",\n  \"leaky_slope\": %.6g,\n",
               static_cast<long long>(layers.front().ksize), static_cast<double>(kSlope));
  std::fprintf(f, "  \"frames\": %lld,\n  \"batches\": [", static_cast<long long>(o.T));
  for (size_t i = 0; i < o.batches.size(); ++i)
    std::fprintf(f, "%s%lld", i ? ", " : "", static_cast<long long>(o.batches[i]));
  std::fprintf(f,
               "],\n  \"layout\": \"x (batch, Cin, frames) row-major; w (Cout, Cin, ksize); channel c of entity e is "
               "e*per + c\",\n");
  std::fprintf(f, "  \"layers\": [\n");
  for (size_t l = 0; l < layers.size(); ++l) {
    const LayerGeom& L = layers[l];
    std::fprintf(f,
                 "    {\"name\": %s, \"head\": %s, \"entities_out\": %lld, \"entities_in\": %lld, \"cout_per\": %lld, "
                 "\"cin_per\": %lld, \"cout\": %lld, \"cin\": %lld, \"masked_weights\": %.0f,\n     \"nbr_ptr\": ",
                 json_str(L.name).c_str(), L.head ? "true" : "false", static_cast<long long>(L.eo),
                 static_cast<long long>(L.ei), static_cast<long long>(L.cout_per), static_cast<long long>(L.cin_per),
                 static_cast<long long>(L.cout()), static_cast<long long>(L.cin()), L.masked_weights());
    json_ints(f, L.ptr);
    std::fprintf(f, ",\n     \"nbr_idx\": ");
    json_ints(f, L.idx);
    std::fprintf(f, "}%s\n", l + 1 < layers.size() ? "," : "");
  }
  std::fprintf(f, "  ]");
  if (rows) {
    std::fprintf(f, ",\n  \"device\": %s,\n  \"results\": [\n", json_str(device).c_str());
    for (size_t i = 0; i < rows->size(); ++i) {
      const Row& r = (*rows)[i];
      const bool ok = r.error.empty();
      std::fprintf(f, "    {\"layer\": %s, \"kernel\": %s, \"batch\": %lld, \"mflop\": ", json_str(r.layer).c_str(),
                   json_str(r.kernel).c_str(), static_cast<long long>(r.batch));
      json_num(f, r.flop / 1e6);
      std::fprintf(f, ", \"ms\": ");
      json_num(f, ok ? r.t.median : NAN);
      std::fprintf(f, ", \"min_ms\": ");
      json_num(f, ok ? r.t.min : NAN);
      std::fprintf(f, ", \"gflops\": ");
      json_num(f, ok ? gflops(r.flop, r.t.median) : NAN);
      std::fprintf(f, ", \"rel_err_cpu\": ");
      json_num(f, r.err);
      std::fprintf(f, ", \"error\": %s}%s\n", json_str(r.error).c_str(), i + 1 < rows->size() ? "," : "");
    }
    std::fprintf(f, "  ]");
  }
  std::fprintf(f, "\n}\n");
  const bool ok = std::fflush(f) == 0 && !std::ferror(f);
  std::fclose(f);
  if (!ok) std::fprintf(stderr, "bench_cuda_skeleton_conv: error writing %s\n", path.c_str());
  return ok;
}

int usage() {
  std::fprintf(stderr,
               "usage: bench_cuda_skeleton_conv [--reps R] [--warmup W] [--frames T] [--batches 2,8] "
               "[--geometry PATH|none] [--budget-ms MS] [--no-parity]\n");
  return 2;
}

int run(int argc, char** argv) {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string k = argv[a];
    if (k == "--no-parity") {
      o.parity = false;
      continue;
    }
    if (k == "-h" || k == "--help") return usage();
    if (a + 1 >= argc) return usage();
    const std::string v = argv[++a];
    if (k == "--reps")
      o.reps = std::atoi(v.c_str());
    else if (k == "--warmup")
      o.warmup = std::atoi(v.c_str());
    else if (k == "--frames")
      o.T = std::atoll(v.c_str());
    else if (k == "--budget-ms")
      o.budget_ms = std::atof(v.c_str());
    else if (k == "--geometry")
      o.geometry = v;
    else if (k == "--batches") {
      o.batches.clear();
      size_t p = 0;
      while (p < v.size()) {
        size_t q = v.find(',', p);
        if (q == std::string::npos) q = v.size();
        o.batches.push_back(std::atoll(v.substr(p, q - p).c_str()));
        p = q + 1;
      }
    } else {
      return usage();
    }
  }
  if (o.reps < 1 || o.warmup < 0 || o.T < 3 || o.batches.empty() || o.budget_ms <= 0) return usage();
  for (int64_t B : o.batches)
    if (B < 1) return usage();

  const Topology topo = mixamo_topology();
  const int64_t sum_n = topo.ptr.back();
  if (topo.entities != 29 || sum_n != 167) {
    std::fprintf(stderr,
                 "bench_cuda_skeleton_conv: expected 29 entities and sum |N| = 167 (SPEC §3), got %lld and %lld\n",
                 static_cast<long long>(topo.entities), static_cast<long long>(sum_n));
    return 1;
  }
  const int64_t K = 5;
  const std::vector<LayerSpec> specs = {
      {"174->145", 6, 5, false}, {"145->261", 5, 9, false}, {"261->261", 9, 9, false},
      {"261->174", 9, 6, false}, {"261->1 D", 9, 1, true},
  };
  std::vector<LayerGeom> layers;
  for (const LayerSpec& sp : specs) layers.push_back(make_layer(sp, topo, K));
  const bool write_geometry = !o.geometry.empty() && o.geometry != "none";
  // The geometry first, so the peer has its problem even if a kernel below fails.
  if (write_geometry && write_json(o.geometry, topo, layers, o, "", nullptr))
    std::printf("geometry written to %s (bench/peer_torch_skeleton_conv.py --geometry %s)\n", o.geometry.c_str(),
                o.geometry.c_str());

  int ndev = 0;
  const cudaError_t de = cudaGetDeviceCount(&ndev);
  if (de != cudaSuccess || ndev == 0) {
    std::printf("bench_cuda_skeleton_conv: no usable CUDA device (%s); nothing timed\n",
                de != cudaSuccess ? cudaGetErrorString(de) : "0 devices");
    return 0;
  }
  int dev = 0;
  BENCH_CUDA(cudaGetDevice(&dev));
  cudaDeviceProp prop;
  BENCH_CUDA(cudaGetDeviceProperties(&prop, dev));
  int rt = 0, drv = 0;
  BENCH_CUDA(cudaRuntimeGetVersion(&rt));
  BENCH_CUDA(cudaDriverGetVersion(&drv));
  char devname[512];
  std::snprintf(devname, sizeof devname, "%s (cuda:%d, sm_%d%d, %d SMs)", prop.name, dev, prop.major, prop.minor,
                prop.multiProcessorCount);
  const std::string device = devname;

  std::printf("## skelblend CUDA skeleton_conv kernels (bench_cuda_skeleton_conv)\n\n");
  std::printf("device: %s; CUDA runtime %d.%d, driver %d.%d\n", devname, rt / 1000, (rt % 1000) / 10, drv / 1000,
              (drv % 1000) / 10);
  std::printf(
      "Mixamo topology: %lld entities, sum |N| = %lld (%.1f%% of %lld); ksize %lld, reflect padding; T = %lld; batches",
      static_cast<long long>(topo.entities), static_cast<long long>(sum_n),
      100.0 * sum_n / (topo.entities * topo.entities), static_cast<long long>(topo.entities * topo.entities),
      static_cast<long long>(K), static_cast<long long>(o.T));
  for (int64_t B : o.batches) std::printf(" %lld", static_cast<long long>(B));
  std::printf(" (segments of T frames)\n");
  std::printf(
      "float32; cudaEvent pair per call on the default stream, %d warm-up calls, median (and min) of up to %d calls"
      " (fewer when a call is slow: %.0f ms of timed calls at most)\n",
      o.warmup, o.reps, o.budget_ms);
  std::printf(
      "GFLOP/s are masked-effective: 2 x masked weights x frames x batch / time (double_backward counts two convs)\n");
  std::printf("rel err: max|gpu - cpu| / max|cpu| against the CPU kernel on the same inputs (MISMATCH above %.0e)\n\n",
              kParityTol);

  std::printf("| layer | kernel | batch | MFLOP masked | median ms | GFLOP/s | min ms | reps | rel err vs CPU |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
  std::fflush(stdout);
  std::vector<Row> rows;
  for (int64_t B : o.batches)
    for (const LayerGeom& L : layers) {
      try {
        bench_layer(L, B, o, rows);
      } catch (const std::exception& e) {  // setup (allocation, upload) failed: report the layer, go on
        for (const char* kname : kKernels) {
          Row r;
          r.layer = L.name;
          r.kernel = kname;
          r.batch = B;
          r.flop = 2.0 * L.masked_weights() * o.T * B * (std::strcmp(kname, "double_backward") == 0 ? 2.0 : 1.0);
          r.error = std::string("setup: ") + e.what();
          print_row(r);
          rows.push_back(r);
        }
        cudaGetLastError();
      }
    }

  // Aggregates per kernel over the five layers, per batch size.
  bool failed = false, mismatch = false;
  for (const Row& r : rows) {
    failed = failed || !r.error.empty();
    mismatch = mismatch || (!std::isnan(r.err) && !(r.err <= kParityTol));
  }
  std::printf("\n| batch | kernel (all 5 layers) | total ms | masked GFLOP/s |\n|---:|---|---:|---:|\n");
  std::vector<std::string> mix_lines;
  for (int64_t B : o.batches) {
    double tot_time[4] = {0, 0, 0, 0}, tot_flop[4] = {0, 0, 0, 0};
    bool complete = true;
    for (int k = 0; k < 4; ++k) {
      for (const Row& r : rows)
        if (r.batch == B && r.kernel == kKernels[k]) {
          if (!r.error.empty()) {
            complete = false;
          } else {
            tot_time[k] += r.t.median;
            tot_flop[k] += r.flop;
          }
        }
      std::printf("| %lld | %s | %.4f | %.1f |\n", static_cast<long long>(B), kKernels[k], tot_time[k],
                  tot_time[k] > 0 ? gflops(tot_flop[k], tot_time[k]) : 0.0);
    }
    if (complete && tot_time[0] > 0 && tot_time[1] > 0 && tot_time[2] > 0) {
      // A training mix of forward : backward-data : backward-weight = 1 : 1 : 1 by FLOPs, as in docs/performance.md.
      const double mix =
          3.0 / (tot_time[0] / tot_flop[0] + tot_time[1] / tot_flop[1] + tot_time[2] / tot_flop[2]) / 1e6;
      char line[256];
      std::snprintf(line, sizeof line,
                    "batch %lld: mix fwd:bwd-data:bwd-weight = 1:1:1 -> %.1f GFLOP/s masked; quick preset (19 TFLOP "
                    "masked) ~ %.1f s of conv time at this rate",
                    static_cast<long long>(B), mix, 19e12 / (mix * 1e9));
      mix_lines.push_back(line);
    }
  }
  std::printf("\n");
  for (const std::string& l : mix_lines) std::printf("%s\n", l.c_str());
  if (write_geometry && write_json(o.geometry, topo, layers, o, device, &rows))
    std::printf("results added to %s\n", o.geometry.c_str());
  if (failed) std::printf("bench_cuda_skeleton_conv: some kernels failed (see the error rows)\n");
  if (mismatch) std::printf("bench_cuda_skeleton_conv: some kernels disagree with the CPU kernel (MISMATCH rows)\n");
  return failed ? 1 : mismatch ? 3 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_cuda_skeleton_conv: %s\n", e.what());
    return 1;
  }
}

#else  // !SKELBLEND_HAS_CUDA

int main() {
  std::printf("bench_cuda_skeleton_conv: built without CUDA\n");
  return 0;
}

#endif
