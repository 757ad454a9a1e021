// CUDA parity tests of the modulation kernels (kernels/cuda/modulate.cu): forward and backward for
// every norm, SPADE and FiLM, computed and given statistics, null gradient outputs. Each GPU result
// (kern::gpu, DeviceSegments::view()) is compared with the CPU kernel (kern::, host pointers,
// host_view()) on random non-zero inputs, with NaN-poisoned outputs so an element the GPU fails to write
// fails the bound. Tolerances (relative, norm-wise): float64 1e-12, float32 1e-5. The same GPU call twice
// must give identical bits. Tag [cuda]; skipped without a GPU (SB_REQUIRE_CUDA).
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "base/check.h"
#include "kernels/modulate.h"

#include "support/parity.h"

using namespace sb::kern;
using namespace sb::test::parity;

namespace {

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
    std::vector<T> out(n), mean = d.use_given_stats ? gm : std::vector<T>(ns),
                           rstd = d.use_given_stats ? gr : std::vector<T>(ns);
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
          if (rep == 0)
            first_h = r;
          else
            REQUIRE(same_bits(r, first_h));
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

}  // namespace

TEST_CASE("cuda modulate_forward: CPU parity for every norm, SPADE and FiLM, computed and given stats", "[cuda]") {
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

TEST_CASE("cuda modulate_backward: CPU parity for every norm and every subset of null gradient outputs", "[cuda]") {
  SB_REQUIRE_CUDA();
  unsigned seed = 200;
  for (const auto& len : kTables) {
    modulate_backward_parity<double>(len, 5, seed++);
    modulate_backward_parity<float>(len, 5, seed++);
  }
}

TEST_CASE("cuda modulate: host-side checks name the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const DeviceSegments s({3, 2});
  DeviceBuffer<double> x(2 * 5);
  ModulateDesc d;
  d.channels = 2;
  d.norm = NormKind::Instance;
  // A table without its device copies is refused before any launch.
  CHECK_THROWS_WITH(
      gpu::modulate_forward<double>(d, s.host_view(), x.get(), x.get(), x.get(), x.get(), nullptr, nullptr),
      Catch::Contains("[modulate]") && Catch::Contains("d_len"));
  d.use_given_stats = true;
  CHECK_THROWS_WITH(gpu::modulate_forward<double>(d, s.view(), x.get(), x.get(), x.get(), x.get(), nullptr, nullptr),
                    Catch::Contains("[modulate] expected given mean and rstd"));
}
