// CUDA parity tests of the ragged-segment kernels (kernels/cuda/ragged.cu): modulation forward and
// backward (every norm, SPADE and FiLM, computed and given statistics, null gradient outputs), linear
// resampling and its adjoint (up- and down-sampling), reflect padding and its adjoint, per-channel
// segment sums and their broadcast. Each GPU result (kern::gpu, DeviceSegments::view()) is compared with
// the CPU kernel (kern::, host pointers, host_view()) on random non-zero inputs, with NaN-poisoned
// outputs so an element the GPU fails to write fails the bound. Tolerances (relative, norm-wise):
// float64 1e-12, float32 1e-5; padding and broadcast are copies and must be exact (0). The same GPU
// call twice must give identical bits. Tag [cuda]; skipped without a GPU (SB_REQUIRE_CUDA).
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "kernels/check.h"
#include "kernels/cuda/kernels.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"

#include "support/cuda.h"
#include "support/kernel_test.h"

using namespace sb::kern;

namespace {
using sb::test::DeviceBuffer;
using sb::test::DeviceSegments;
using sb::test::random_vec;
using sb::test::same_bits;

template <class T>
constexpr double tol() {
  return std::is_same<T, double>::value ? 1e-12 : 1e-5;
}
template <class T>
const char* type_name() {
  return std::is_same<T, double>::value ? "float64" : "float32";
}

int64_t total_of(const std::vector<int64_t>& len) {
  int64_t t = 0;
  for (auto v : len) t += v;
  return t;
}

// A poisoned device buffer of n elements (null when n == 0).
template <class T>
struct Out {
  DeviceBuffer<T> buf;
  explicit Out(size_t n) : buf(n) { buf.poison(); }
  T* get() const { return buf.get(); }
  std::vector<T> host() const { return buf.download(); }
};

const char* norm_name(NormKind n) {
  return n == NormKind::None ? "None" : n == NormKind::Instance ? "Instance" : "Batch";
}
std::vector<ModulateDesc> all_descs(int64_t C) {
  std::vector<ModulateDesc> v;
  for (NormKind n : {NormKind::None, NormKind::Instance, NormKind::Batch})
    for (bool one_plus : {true, false})
      for (bool given : {false, true}) {
        if (given && n == NormKind::None) continue;
        ModulateDesc d;
        d.channels = C;
        d.norm = n;
        d.one_plus = one_plus;
        d.use_given_stats = given;
        d.eps = 1e-5;
        v.push_back(d);
      }
  return v;
}
std::string describe(const ModulateDesc& d) {
  return std::string("norm ") + norm_name(d.norm) + (d.one_plus ? " SPADE" : " FiLM") +
         (d.use_given_stats ? " given-stats" : " computed-stats");
}
int64_t stats_size(const ModulateDesc& d, int64_t count) {
  return d.norm == NormKind::Instance ? count * d.channels : d.norm == NormKind::Batch ? d.channels : 0;
}

// Tables: ragged with a length-1 segment, one segment, and groups longer than a 256-thread block.
const std::vector<std::vector<int64_t>> kTables = {{3, 17, 64, 1}, {40}, {300, 5, 513}};

template <class T>
void modulate_forward_parity(const std::vector<int64_t>& len, int64_t C, unsigned seed) {
  const DeviceSegments ds(len);
  const int64_t count = static_cast<int64_t>(len.size()), n = C * total_of(len);
  const auto h = random_vec<T>(n, seed, -2.0, 3.0), g = random_vec<T>(n, seed + 1), b = random_vec<T>(n, seed + 2);
  const DeviceBuffer<T> dh(h), dg(g), db(b);
  for (const auto& d : all_descs(C)) {
    INFO(type_name<T>() << " " << describe(d) << " segments " << count << " C " << C);
    const int64_t ns = stats_size(d, count);
    const auto gm = random_vec<T>(ns, seed + 3), gr = random_vec<T>(ns, seed + 4, 0.5, 2.0);
    // CPU reference.
    std::vector<T> out(n), mean = d.use_given_stats ? gm : std::vector<T>(ns), rstd = d.use_given_stats ? gr : std::vector<T>(ns);
    modulate_forward<T>(d, ds.host_view(), h.data(), g.data(), b.data(), out.data(), ns ? mean.data() : nullptr,
                        ns ? rstd.data() : nullptr);
    // GPU, twice (determinism).
    std::vector<T> first_out, first_mean, first_rstd;
    for (int rep = 0; rep < 2; ++rep) {
      Out<T> dout(n), dmean(ns), drstd(ns);
      if (d.use_given_stats) {
        dmean.buf.upload(gm);
        drstd.buf.upload(gr);
      }
      gpu::modulate_forward<T>(d, ds.view(), dh.get(), dg.get(), db.get(), dout.get(), dmean.get(), drstd.get());
      const auto go = dout.host(), gmn = dmean.host(), grs = drstd.host();
      SB_REQUIRE_PARITY(go, out, tol<T>());
      if (ns) {
        SB_REQUIRE_PARITY(gmn, mean, tol<T>());
        SB_REQUIRE_PARITY(grs, rstd, tol<T>());
      }
      if (rep == 0) {
        first_out = go;
        first_mean = gmn;
        first_rstd = grs;
      } else {
        REQUIRE(same_bits(go, first_out));
        REQUIRE(same_bits(gmn, first_mean));
        REQUIRE(same_bits(grs, first_rstd));
      }
    }
  }
}

template <class T>
void modulate_backward_parity(const std::vector<int64_t>& len, int64_t C, unsigned seed) {
  const DeviceSegments ds(len);
  const int64_t count = static_cast<int64_t>(len.size()), n = C * total_of(len);
  const auto h = random_vec<T>(n, seed, -2.0, 3.0), g = random_vec<T>(n, seed + 1), b = random_vec<T>(n, seed + 2);
  const auto gout = random_vec<T>(n, seed + 5);
  const DeviceBuffer<T> dh(h), dg(g), dgout(gout);
  for (const auto& d : all_descs(C)) {
    const int64_t ns = stats_size(d, count);
    // The statistics both backwards read: given ones, or the CPU forward's saved ones.
    std::vector<T> mean = random_vec<T>(ns, seed + 3), rstd = random_vec<T>(ns, seed + 4, 0.5, 2.0);
    if (!d.use_given_stats && ns) {
      std::vector<T> out(n);
      modulate_forward<T>(d, ds.host_view(), h.data(), g.data(), b.data(), out.data(), mean.data(), rstd.data());
    }
    const DeviceBuffer<T> dmean(mean), drstd(rstd);
    // Every subset of {gh, ggamma, gbeta}, the others null (mask 0: nothing asked, nothing to check).
    for (int mask = 0; mask < 8; ++mask) {
      const bool want_h = mask & 1, want_g = mask & 2, want_b = mask & 4;
      INFO(type_name<T>() << " " << describe(d) << " segments " << count << " C " << C << " outputs gh " << want_h
                          << " ggamma " << want_g << " gbeta " << want_b);
      std::vector<T> gh(n), gg(n), gb(n);
      modulate_backward<T>(d, ds.host_view(), h.data(), g.data(), gout.data(), ns ? mean.data() : nullptr,
                           ns ? rstd.data() : nullptr, want_h ? gh.data() : nullptr, want_g ? gg.data() : nullptr,
                           want_b ? gb.data() : nullptr);
      std::vector<T> first_h;
      for (int rep = 0; rep < 2; ++rep) {
        Out<T> dgh(n), dgg(n), dgb(n);
        gpu::modulate_backward<T>(d, ds.view(), dh.get(), dg.get(), dgout.get(), dmean.get(), drstd.get(),
                                  want_h ? dgh.get() : nullptr, want_g ? dgg.get() : nullptr,
                                  want_b ? dgb.get() : nullptr);
        if (want_h) {
          const auto r = dgh.host();
          SB_REQUIRE_PARITY(r, gh, tol<T>());
          if (rep == 0) first_h = r;
          else REQUIRE(same_bits(r, first_h));
        }
        if (want_g) SB_REQUIRE_PARITY(dgg.host(), gg, tol<T>());
        if (want_b) SB_REQUIRE_PARITY(dgb.host(), gb, tol<T>());
        // An output passed as null is skipped: its poisoned buffer stays untouched.
        if (!want_h) REQUIRE(std::isnan(static_cast<double>(dgh.host()[0])));
        if (!want_g) REQUIRE(std::isnan(static_cast<double>(dgg.host()[0])));
        if (!want_b) REQUIRE(std::isnan(static_cast<double>(dgb.host()[0])));
      }
    }
  }
}

template <class T>
void resample_parity(const std::vector<int64_t>& in_len, const std::vector<int64_t>& out_len, int64_t C,
                     unsigned seed) {
  INFO(type_name<T>() << " resample segments " << in_len.size() << " C " << C);
  const DeviceSegments in(in_len), out(out_len);
  const int64_t ni = C * total_of(in_len), no = C * total_of(out_len);
  const auto x = random_vec<T>(ni, seed), gy = random_vec<T>(no, seed + 1);
  const DeviceBuffer<T> dx(x), dgy(gy);
  std::vector<T> y(no), gx(ni);
  resample_linear_forward<T>(C, in.host_view(), out.host_view(), x.data(), y.data());
  resample_linear_adjoint<T>(C, in.host_view(), out.host_view(), gy.data(), gx.data());
  std::vector<T> first_y, first_gx;
  for (int rep = 0; rep < 2; ++rep) {
    Out<T> dy(no), dgx(ni);
    gpu::resample_linear_forward<T>(C, in.view(), out.view(), dx.get(), dy.get());
    gpu::resample_linear_adjoint<T>(C, in.view(), out.view(), dgy.get(), dgx.get());
    const auto ry = dy.host(), rgx = dgx.host();
    SB_REQUIRE_PARITY(ry, y, tol<T>());
    SB_REQUIRE_PARITY(rgx, gx, tol<T>());
    if (rep == 0) {
      first_y = ry;
      first_gx = rgx;
    } else {
      REQUIRE(same_bits(ry, first_y));
      REQUIRE(same_bits(rgx, first_gx));
    }
  }
}

template <class T>
void pad_parity(const std::vector<int64_t>& len, int64_t pad, int64_t C, unsigned seed) {
  INFO(type_name<T>() << " reflect pad " << pad << " segments " << len.size() << " C " << C);
  const DeviceSegments s(len);
  const int64_t count = static_cast<int64_t>(len.size());
  const int64_t ni = C * total_of(len), np = C * (total_of(len) + 2 * pad * count);
  const auto x = random_vec<T>(ni, seed), gy = random_vec<T>(np, seed + 1);
  const DeviceBuffer<T> dx(x), dgy(gy);
  std::vector<T> y(np), gx(ni);
  reflect_pad_forward<T>(C, s.host_view(), pad, x.data(), y.data());
  reflect_pad_adjoint<T>(C, s.host_view(), pad, gy.data(), gx.data());
  Out<T> dy(np), dgx(ni);
  gpu::reflect_pad_forward<T>(C, s.view(), pad, dx.get(), dy.get());
  gpu::reflect_pad_adjoint<T>(C, s.view(), pad, dgy.get(), dgx.get());
  SB_REQUIRE_PARITY(dy.host(), y, 0.0);
  // The adjoint adds up to three padded frames in the CPU's order: expected exact too, held to the sum bound.
  SB_REQUIRE_PARITY(dgx.host(), gx, tol<T>());
}

template <class T>
void segment_sum_parity(const std::vector<int64_t>& len, int64_t C, unsigned seed) {
  const DeviceSegments s(len);
  const int64_t count = static_cast<int64_t>(len.size()), n = C * total_of(len);
  const auto x = random_vec<T>(n, seed);
  const DeviceBuffer<T> dx(x);
  for (bool per_segment : {true, false}) {
    INFO(type_name<T>() << " segments " << count << " C " << C << (per_segment ? " per segment" : " total"));
    const int64_t ny = per_segment ? count * C : C;
    std::vector<T> y(ny);
    segment_channel_sum<T>(C, s.host_view(), per_segment, x.data(), y.data());
    std::vector<T> first;
    for (int rep = 0; rep < 2; ++rep) {
      Out<T> dy(ny);
      gpu::segment_channel_sum<T>(C, s.view(), per_segment, dx.get(), dy.get());
      const auto r = dy.host();
      SB_REQUIRE_PARITY(r, y, tol<T>());
      if (rep == 0) first = r;
      else REQUIRE(same_bits(r, first));
    }
    const auto v = random_vec<T>(ny, seed + 7);
    const DeviceBuffer<T> dv(v);
    std::vector<T> xb(n);
    segment_channel_broadcast<T>(C, s.host_view(), per_segment, v.data(), xb.data());
    Out<T> dxb(n);
    gpu::segment_channel_broadcast<T>(C, s.view(), per_segment, dv.get(), dxb.get());
    SB_REQUIRE_PARITY(dxb.host(), xb, 0.0);
  }
}

}  // namespace

TEST_CASE("cuda modulate_forward: CPU parity for every norm, SPADE and FiLM, computed and given stats",
          "[cuda]") {
  SB_REQUIRE_CUDA();
  unsigned seed = 100;
  for (const auto& len : kTables) {
    modulate_forward_parity<double>(len, 6, seed++);
    modulate_forward_parity<float>(len, 6, seed++);
  }
  modulate_forward_parity<double>({2, 1, 9}, 1, seed++);  // one channel
}

TEST_CASE("cuda modulate_forward: computed statistics may go unsaved (null mean and rstd)", "[cuda]") {
  SB_REQUIRE_CUDA();
  const std::vector<int64_t> len{3, 17, 64, 1};
  const DeviceSegments ds(len);
  const int64_t C = 4, n = C * total_of(len);
  const auto h = random_vec<double>(n, 1, -2.0, 3.0), g = random_vec<double>(n, 2), b = random_vec<double>(n, 3);
  const DeviceBuffer<double> dh(h), dg(g), db(b);
  for (NormKind nk : {NormKind::Instance, NormKind::Batch}) {
    INFO(norm_name(nk));
    ModulateDesc d;
    d.channels = C;
    d.norm = nk;
    std::vector<double> out(n);
    modulate_forward<double>(d, ds.host_view(), h.data(), g.data(), b.data(), out.data(), nullptr, nullptr);
    Out<double> dout(n);
    gpu::modulate_forward<double>(d, ds.view(), dh.get(), dg.get(), db.get(), dout.get(), nullptr, nullptr);
    SB_REQUIRE_PARITY(dout.host(), out, 1e-12);
  }
}

TEST_CASE("cuda modulate_backward: CPU parity for every norm and every subset of null gradient outputs",
          "[cuda]") {
  SB_REQUIRE_CUDA();
  unsigned seed = 200;
  for (const auto& len : kTables) {
    modulate_backward_parity<double>(len, 5, seed++);
    modulate_backward_parity<float>(len, 5, seed++);
  }
}

TEST_CASE("cuda resample_linear: forward and adjoint CPU parity, up- and down-sampling, ragged and single",
          "[cuda]") {
  SB_REQUIRE_CUDA();
  const std::vector<int64_t> in{3, 17, 64, 1};
  unsigned seed = 300;
  for (const auto& out : std::vector<std::vector<int64_t>>{
           {6, 34, 128, 5},  // up
           {2, 8, 31, 1},    // down
           {7, 9, 64, 1},    // mixed, including an identity segment
       }) {
    resample_parity<double>(in, out, 5, seed++);
    resample_parity<float>(in, out, 5, seed++);
  }
  resample_parity<double>({40}, {97}, 3, seed++);
  resample_parity<float>({40}, {97}, 3, seed++);
  resample_parity<double>({513}, {40}, 2, seed++);
  resample_parity<float>({513}, {40}, 2, seed++);
  resample_parity<double>({1, 2}, {5, 1}, 2, seed++);  // single-frame input and output
}

TEST_CASE("cuda reflect_pad: forward exact and adjoint CPU parity, pads 0 to 3 and minimum lengths", "[cuda]") {
  SB_REQUIRE_CUDA();
  unsigned seed = 400;
  for (int64_t pad = 0; pad <= 3; ++pad) {
    // Ragged with segments at the minimum length pad + 1 (a frame mirrored from both sides), and a single one.
    const std::vector<int64_t> ragged{pad + 1, 17, 64, pad + 2}, single{pad + 1};
    pad_parity<double>(ragged, pad, 5, seed++);
    pad_parity<float>(ragged, pad, 5, seed++);
    pad_parity<double>(single, pad, 3, seed++);
    pad_parity<float>({300}, pad, 2, seed++);
  }
}

TEST_CASE("cuda segment_channel_sum and broadcast: CPU parity per segment and in total", "[cuda]") {
  SB_REQUIRE_CUDA();
  unsigned seed = 500;
  for (const auto& len : std::vector<std::vector<int64_t>>{{3, 17, 64, 1}, {40}, {300, 5, 513}, {4, 0, 6, 0}}) {
    segment_sum_parity<double>(len, 6, seed++);
    segment_sum_parity<float>(len, 6, seed++);
  }
}

TEST_CASE("cuda ragged kernels: host-side checks name the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const DeviceSegments s({3, 2});
  DeviceBuffer<double> x(2 * 5), y(2 * 13);
  CHECK_THROWS_WITH(gpu::reflect_pad_forward<double>(2, s.view(), 2, x.get(), y.get()),
                    Catch::Contains("[reflect_pad]") && Catch::Contains("pad + 1"));
  ModulateDesc d;
  d.channels = 2;
  d.norm = NormKind::Instance;
  // A table without its device copies is refused before any launch.
  CHECK_THROWS_WITH(gpu::modulate_forward<double>(d, s.host_view(), x.get(), x.get(), x.get(), x.get(), nullptr, nullptr),
                    Catch::Contains("[modulate]") && Catch::Contains("d_len"));
  d.use_given_stats = true;
  CHECK_THROWS_WITH(gpu::modulate_forward<double>(d, s.view(), x.get(), x.get(), x.get(), x.get(), nullptr, nullptr),
                    Catch::Contains("[modulate] expected given mean and rstd"));
  const DeviceSegments t({3});
  CHECK_THROWS_WITH(gpu::resample_linear_forward<double>(2, s.view(), t.view(), x.get(), y.get()),
                    Catch::Contains("[resample_linear]"));
}
