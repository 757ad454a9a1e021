// Parity of the CUDA skeleton convolution (kernels/cuda/skeleton_conv.cu) with its CPU reference
// (kernels/cpu/skeleton_conv.cpp): forward with and without bias and leaky epilogue, the data gradient,
// the weight/bias gradient and the double backward (the penalty seed: test_cuda_gradient_penalty.cpp),
// on a sparse 7-entity skeleton (irregular lists, an entity reading only itself, one reading nothing, an
// input entity read by nobody) with ksize 5, 3 and 1, a dense 1x1-entity conv, the critic's one-channel head and a
// 29-joint Mixamo-like skeleton; segments ragged {3, 17, 64}, one long {700} (and {1, 4, 9} for ksize 1). Inputs are
// random and non-zero; GPU outputs start poisoned (NaN) except the accumulated gw of the double backward, which starts
// from the same random values on both sides. Tolerances (relative error, SB_REQUIRE_PARITY): 1e-12 float64, 1e-5
// float32. Also: gw exactly +0 outside the mask, a repeated call gives identical bits, and the host-side checks. Tag
// [cuda]: skipped without a GPU, a failure under SKELBLEND_REQUIRE_GPU=1.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "base/check.h"
#include "kernels/gradient_penalty.h"
#include "kernels/skeleton_conv.h"

#include "support/cuda.h"
#include "support/kernel_test.h"

namespace kern = sb::kern;
using sb::test::DeviceBuffer;
using sb::test::DeviceSegments;
using sb::test::same_bits;

namespace {

template <class T>
double tol() {
  return std::is_same<T, float>::value ? 1e-5 : 1e-12;
}

constexpr double kSlope = 0.2;

// Random values in [lo, hi), none closer to 0 than 1e-3.
template <class T>
std::vector<T> nonzero(size_t n, unsigned seed, double lo = -1.0, double hi = 1.0) {
  std::vector<T> v = sb::test::random_vec<T>(n, seed, lo, hi);
  for (T& x : v)
    if (std::abs(static_cast<double>(x)) < 1e-3) x = T(0.5);
  return v;
}

// ---- geometry ------------------------------------------------------------------------------------------

// A conv geometry from one neighbour list per output entity, with the transposed lists built here.
struct Topology {
  std::string name;
  int64_t eo = 0, ei = 0, cpo = 0, cpi = 0, ksize = 0;
  std::vector<int32_t> ptr, idx, rptr, ridx;
  int64_t cout() const { return eo * cpo; }
  int64_t cin() const { return ei * cpi; }
  int64_t nw() const { return cout() * cin() * ksize; }
  // Host lists only, for the CPU kernel.
  kern::SkelConvGeom host() const {
    kern::SkelConvGeom g = sb::test::conv_geometry(eo, ei, cpo, cpi, ksize, ptr, idx);
    g.rev_ptr = rptr.data();
    g.rev_idx = ridx.data();
    return g;
  }
  // Whether weight (o, i, *) is inside the mask.
  bool in_mask(int64_t o, int64_t i) const {
    const int64_t e = o / cpo, j = i / cpi;
    return std::find(idx.begin() + ptr[e], idx.begin() + ptr[e + 1], static_cast<int32_t>(j)) !=
           idx.begin() + ptr[e + 1];
  }
};

Topology make_topology(std::string name, int64_t ei, int64_t cpo, int64_t cpi, int64_t ksize,
                       const std::vector<std::vector<int32_t>>& nbrs) {
  Topology t;
  t.name = std::move(name);
  t.eo = static_cast<int64_t>(nbrs.size());
  t.ei = ei;
  t.cpo = cpo;
  t.cpi = cpi;
  t.ksize = ksize;
  t.ptr = {0};
  for (const auto& row : nbrs) {
    t.idx.insert(t.idx.end(), row.begin(), row.end());
    t.ptr.push_back(static_cast<int32_t>(t.idx.size()));
  }
  kern::SkelConvGeom g = t.host();
  g.rev_ptr = g.rev_idx = nullptr;
  kern::skeleton_conv_reverse_lists(g, &t.rptr, &t.ridx);  // checked as the exact transpose by every call
  return t;
}

// The four lists on the device, and the geometry the CUDA kernels take (host and d_* lists).
struct DeviceGeom {
  DeviceBuffer<int32_t> ptr, idx, rptr, ridx;
  kern::SkelConvGeom g;
  explicit DeviceGeom(const Topology& t) : ptr(t.ptr), idx(t.idx), rptr(t.rptr), ridx(t.ridx), g(t.host()) {
    g.d_nbr_ptr = ptr.get();
    g.d_nbr_idx = idx.get();
    g.d_rev_ptr = rptr.get();
    g.d_rev_idx = ridx.get();
  }
};

// 7 output entities over 8 input entities: entity 1 reads only itself, entity 3 reads nothing, input
// entity 7 is read by nobody, list lengths 0..4.
const std::vector<std::vector<int32_t>> kSparse7 = {{0, 1, 3}, {1}, {0, 2, 5, 6}, {}, {2, 3, 4}, {1, 5, 6}, {0, 6}};

// A 29-joint Mixamo-like tree; a joint's neighbourhood is itself, its parent and grandparent, its
// children and grandchildren (3 to 7 entries).
std::vector<std::vector<int32_t>> mixamo29() {
  const std::vector<int> parent = {-1, 0,  1, 2,  3,  4,  5,  4, 7,  8,  9,  10, 4, 12, 13,
                                   14, 15, 0, 17, 18, 19, 20, 0, 22, 23, 24, 25, 5, 27};
  std::vector<std::vector<int32_t>> nbrs(parent.size());
  for (int e = 0; e < static_cast<int>(parent.size()); ++e) {
    std::vector<int32_t> row = {e};
    if (parent[e] >= 0) {
      row.push_back(parent[e]);
      if (parent[parent[e]] >= 0) row.push_back(parent[parent[e]]);
    }
    for (int c = 0; c < static_cast<int>(parent.size()); ++c) {
      if (parent[c] != e) continue;
      row.push_back(c);
      for (int d = 0; d < static_cast<int>(parent.size()); ++d)
        if (parent[d] == c) row.push_back(d);
    }
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
    nbrs[e] = row;
  }
  return nbrs;
}

std::vector<Topology> topologies() {
  return {
      make_topology("sparse7 k5", 8, 5, 7, 5, kSparse7),
      make_topology("sparse7 k3", 8, 5, 7, 3, kSparse7),
      make_topology("sparse7 k1", 8, 5, 7, 1, kSparse7),
      make_topology("dense 1x1 k5", 1, 6, 13, 5, {{0}}),
      make_topology("critic head 261 to 1", 1, 1, 261, 5, {{0}}),
      make_topology("mixamo29 9x9 k5", 29, 9, 9, 5, mixamo29()),
  };
}

std::vector<std::vector<int64_t>> lengths_for(const Topology& t) {
  std::vector<std::vector<int64_t>> l = {{3, 17, 64}, {700}};
  if (t.ksize == 1) l.push_back({1, 4, 9});
  return l;
}

std::string describe(const Topology& t, const std::vector<int64_t>& lens) {
  std::string s = t.name + ", lengths";
  for (int64_t l : lens) s += " " + std::to_string(l);
  return s;
}

int64_t total_of(const std::vector<int64_t>& lens) {
  int64_t n = 0;
  for (int64_t l : lens) n += l;
  return n;
}

// Every weight entry outside the mask is +0 exactly.
template <class T>
bool masked_entries_zero(const Topology& t, const std::vector<T>& gw) {
  for (int64_t o = 0; o < t.cout(); ++o)
    for (int64_t i = 0; i < t.cin(); ++i) {
      if (t.in_mask(o, i)) continue;
      for (int64_t m = 0; m < t.ksize; ++m) {
        const T v = gw[static_cast<size_t>((o * t.cin() + i) * t.ksize + m)];
        if (v != T(0) || std::signbit(v)) return false;
      }
    }
  return true;
}

// ---- per-kernel parity checks ----------------------------------------------------------------------------

template <class T>
void check_forward(const Topology& t, const std::vector<int64_t>& lens) {
  const int64_t total = total_of(lens);
  const size_t nx = static_cast<size_t>(t.cin() * total), ny = static_cast<size_t>(t.cout() * total);
  const auto x = nonzero<T>(nx, 1), w = nonzero<T>(static_cast<size_t>(t.nw()), 2),
             b = nonzero<T>(static_cast<size_t>(t.cout()), 3);
  DeviceGeom dg(t);
  DeviceSegments ds(lens);
  DeviceBuffer<T> dx(x), dw(w), db(b), dy(ny);
  for (int variant = 0; variant < 4; ++variant) {
    const bool bias = variant % 2 == 0, act = variant >= 2;
    INFO("bias " << bias << ", leaky epilogue " << act);
    std::vector<T> ref(ny, T(-7));
    kern::skeleton_conv_forward<T>(t.host(), ds.host_view(), x.data(), w.data(), bias ? b.data() : nullptr, ref.data(),
                                   act, T(kSlope));
    dy.poison();
    kern::gpu::skeleton_conv_forward<T>(dg.g, ds.view(), dx.get(), dw.get(), bias ? db.get() : nullptr, dy.get(), act,
                                        T(kSlope));
    SB_REQUIRE_PARITY(dy.download(), ref, tol<T>());
  }
}

template <class T>
void check_backward_data(const Topology& t, const std::vector<int64_t>& lens) {
  const int64_t total = total_of(lens);
  const size_t nx = static_cast<size_t>(t.cin() * total), ny = static_cast<size_t>(t.cout() * total);
  const auto gy = nonzero<T>(ny, 4), w = nonzero<T>(static_cast<size_t>(t.nw()), 5);
  DeviceGeom dg(t);
  DeviceSegments ds(lens);
  std::vector<T> ref(nx, T(123));  // overwritten, not accumulated
  kern::skeleton_conv_backward_data<T>(t.host(), ds.host_view(), gy.data(), w.data(), ref.data());
  DeviceBuffer<T> dgy(gy), dw(w), dgx(nx);
  dgx.poison();
  kern::gpu::skeleton_conv_backward_data<T>(dg.g, ds.view(), dgy.get(), dw.get(), dgx.get());
  SB_REQUIRE_PARITY(dgx.download(), ref, tol<T>());
}

template <class T>
void check_backward_weight(const Topology& t, const std::vector<int64_t>& lens) {
  const int64_t total = total_of(lens);
  const size_t nx = static_cast<size_t>(t.cin() * total), ny = static_cast<size_t>(t.cout() * total);
  const auto x = nonzero<T>(nx, 6), gy = nonzero<T>(ny, 7);
  DeviceGeom dg(t);
  DeviceSegments ds(lens);
  std::vector<T> ref_gw(static_cast<size_t>(t.nw()), T(-5)), ref_gb(static_cast<size_t>(t.cout()), T(9));
  kern::skeleton_conv_backward_weight<T>(t.host(), ds.host_view(), x.data(), gy.data(), ref_gw.data(), ref_gb.data());
  DeviceBuffer<T> dx(x), dgy(gy), dgw(ref_gw.size()), dgb(ref_gb.size());
  dgw.poison();
  dgb.poison();
  kern::gpu::skeleton_conv_backward_weight<T>(dg.g, ds.view(), dx.get(), dgy.get(), dgw.get(), dgb.get());
  const std::vector<T> gw = dgw.download();
  SB_REQUIRE_PARITY(gw, ref_gw, tol<T>());
  SB_REQUIRE_PARITY(dgb.download(), ref_gb, tol<T>());
  CHECK(masked_entries_zero(t, gw));
  // Without gb the weight part is the same bits.
  dgw.poison();
  kern::gpu::skeleton_conv_backward_weight<T>(dg.g, ds.view(), dx.get(), dgy.get(), dgw.get(),
                                              static_cast<T*>(nullptr));
  CHECK(same_bits(dgw.download(), gw));
}

template <class T>
void check_double_backward(const Topology& t, const std::vector<int64_t>& lens) {
  const int64_t total = total_of(lens);
  const size_t nx = static_cast<size_t>(t.cin() * total), ny = static_cast<size_t>(t.cout() * total);
  const auto eps = nonzero<T>(nx, 8), delta = nonzero<T>(ny, 9), w = nonzero<T>(static_cast<size_t>(t.nw()), 10);
  auto u = nonzero<T>(ny, 11);
  for (size_t n = 0; n < u.size(); n += 7) u[n] = T(0);          // phi'(0) is the slope (u > 0 is the active side)
  const auto gw0 = nonzero<T>(static_cast<size_t>(t.nw()), 12);  // accumulated into: the same start on both sides
  DeviceGeom dg(t);
  DeviceSegments ds(lens);
  std::vector<T> ref_gw = gw0, ref_eps(ny, T(77));
  kern::skeleton_conv_double_backward<T>(t.host(), ds.host_view(), eps.data(), delta.data(), w.data(), u.data(),
                                         T(kSlope), ref_gw.data(), ref_eps.data());
  DeviceBuffer<T> deps(eps), ddelta(delta), dw(w), du(u), dgw(gw0), deps_out(ny);
  deps_out.poison();
  kern::gpu::skeleton_conv_double_backward<T>(dg.g, ds.view(), deps.get(), ddelta.get(), dw.get(), du.get(), T(kSlope),
                                              dgw.get(), deps_out.get());
  const std::vector<T> gw = dgw.download();
  SB_REQUIRE_PARITY(gw, ref_gw, tol<T>());
  SB_REQUIRE_PARITY(deps_out.download(), ref_eps, tol<T>());
  // The last layer: no eps_out, no u; the weight part must be the same bits.
  dgw.upload(gw0);
  kern::gpu::skeleton_conv_double_backward<T>(dg.g, ds.view(), deps.get(), ddelta.get(), dw.get(), nullptr, T(kSlope),
                                              dgw.get(), nullptr);
  CHECK(same_bits(dgw.download(), gw));
}

template <class T>
void for_each_case(void (*check)(const Topology&, const std::vector<int64_t>&)) {
  for (const Topology& t : topologies())
    for (const auto& lens : lengths_for(t)) {
      INFO(describe(t, lens));
      check(t, lens);
    }
}

}  // namespace

TEMPLATE_TEST_CASE("cuda skeleton_conv_forward: matches the CPU kernel with and without bias and leaky epilogue",
                   "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  for_each_case<TestType>(check_forward<TestType>);
}

TEMPLATE_TEST_CASE("cuda skeleton_conv_backward_data: the reflect-adjoint gather matches the CPU kernel", "[cuda]",
                   float, double) {
  SB_REQUIRE_CUDA();
  for_each_case<TestType>(check_backward_data<TestType>);
}

TEMPLATE_TEST_CASE("cuda skeleton_conv_backward_weight: matches the CPU kernel, exact zeros outside the mask", "[cuda]",
                   float, double) {
  SB_REQUIRE_CUDA();
  for_each_case<TestType>(check_backward_weight<TestType>);
}

TEMPLATE_TEST_CASE("cuda skeleton_conv_double_backward: accumulates gw and returns phi prime times the conv", "[cuda]",
                   float, double) {
  SB_REQUIRE_CUDA();
  for_each_case<TestType>(check_double_backward<TestType>);
}

TEMPLATE_TEST_CASE("cuda skeleton_conv kernels: a repeated call gives identical bits", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  const Topology t = make_topology("mixamo29 6x5 k5", 29, 6, 5, 5, mixamo29());
  const std::vector<int64_t> lens = {3, 70, 131, 64, 700};
  const int64_t total = total_of(lens);
  const size_t nx = static_cast<size_t>(t.cin() * total), ny = static_cast<size_t>(t.cout() * total);
  DeviceGeom dg(t);
  DeviceSegments ds(lens);
  const auto gw0 = nonzero<T>(static_cast<size_t>(t.nw()), 26);
  DeviceBuffer<T> x(nonzero<T>(nx, 20)), w(nonzero<T>(static_cast<size_t>(t.nw()), 21)),
      b(nonzero<T>(static_cast<size_t>(t.cout()), 22)), gy(nonzero<T>(ny, 23)), u(nonzero<T>(ny, 24)),
      coef(nonzero<T>(lens.size(), 25, 0.5, 2.0));
  struct Out {
    std::vector<T> y, gx, gw, gb, gw2, eps, pen, seed;
  };
  auto run_all = [&]() {
    DeviceBuffer<T> y(ny), gx(nx), gw(static_cast<size_t>(t.nw())), gb(static_cast<size_t>(t.cout())), gw2(gw0),
        eps(ny), pen(lens.size()), seed(ny);
    for (auto* d : {&y, &gx, &gw, &gb, &eps, &pen, &seed}) d->poison();
    kern::gpu::skeleton_conv_forward<T>(dg.g, ds.view(), x.get(), w.get(), b.get(), y.get(), true, T(kSlope));
    kern::gpu::skeleton_conv_backward_data<T>(dg.g, ds.view(), gy.get(), w.get(), gx.get());
    kern::gpu::skeleton_conv_backward_weight<T>(dg.g, ds.view(), x.get(), gy.get(), gw.get(), gb.get());
    kern::gpu::skeleton_conv_double_backward<T>(dg.g, ds.view(), x.get(), gy.get(), w.get(), u.get(), T(kSlope),
                                                gw2.get(), eps.get());
    kern::gpu::gradient_penalty_seed<T>(t.cout(), ds.view(), gy.get(), coef.get(), pen.get(), seed.get());
    return Out{y.download(),   gx.download(),  gw.download(),  gb.download(),
               gw2.download(), eps.download(), pen.download(), seed.download()};
  };
  const Out first = run_all(), second = run_all();
  CHECK(same_bits(first.y, second.y));
  CHECK(same_bits(first.gx, second.gx));
  CHECK(same_bits(first.gw, second.gw));
  CHECK(same_bits(first.gb, second.gb));
  CHECK(same_bits(first.gw2, second.gw2));
  CHECK(same_bits(first.eps, second.eps));
  CHECK(same_bits(first.pen, second.pen));
  CHECK(same_bits(first.seed, second.seed));
  // Nothing was left unwritten (a NaN poison would survive into the output).
  for (const std::vector<T>* v :
       {&first.y, &first.gx, &first.gw, &first.gb, &first.gw2, &first.eps, &first.pen, &first.seed})
    CHECK(std::all_of(v->begin(), v->end(), [](T a) { return std::isfinite(static_cast<double>(a)); }));
}

TEST_CASE("cuda skeleton_conv: host-side checks reject missing device lists, a bad transpose and short segments",
          "[cuda]") {
  SB_REQUIRE_CUDA();
  const Topology t = make_topology("chain3", 3, 2, 3, 5, {{0, 1}, {0, 1, 2}, {1, 2}});
  DeviceGeom dg(t);
  DeviceSegments ds({3, 7});
  const int64_t total = 10;
  DeviceBuffer<double> x(static_cast<size_t>(t.cin() * total)), w(static_cast<size_t>(t.nw())),
      y(static_cast<size_t>(t.cout() * total));
  auto message_of = [&](const kern::SkelConvGeom& g, const kern::Segments& s, bool data) {
    try {
      if (data)
        kern::gpu::skeleton_conv_backward_data<double>(g, s, y.get(), w.get(), x.get());
      else
        kern::gpu::skeleton_conv_forward<double>(g, s, x.get(), w.get(), nullptr, y.get(), false, 0.2);
    } catch (const sb::Error& e) {
      return e.message();
    }
    return std::string("no error");
  };
  CHECK(message_of(dg.g, ds.view(), false) == "no error");
  CHECK(message_of(dg.g, ds.view(), true) == "no error");
  kern::SkelConvGeom no_dev = dg.g;
  no_dev.d_nbr_ptr = nullptr;
  CHECK(
      message_of(no_dev, ds.view(), false).rfind("[skeleton_conv] expected device copies of the neighbour lists", 0) ==
      0);
  kern::SkelConvGeom no_rev = dg.g;
  no_rev.d_rev_idx = nullptr;
  CHECK(
      message_of(no_rev, ds.view(), true).rfind("[skeleton_conv] expected device copies of the transposed lists", 0) ==
      0);
  std::vector<int32_t> bad_ridx = t.ridx;
  std::swap(bad_ridx[0], bad_ridx[1]);  // input entity 0's readers out of order
  kern::SkelConvGeom bad_rev = dg.g;
  bad_rev.rev_idx = bad_ridx.data();
  CHECK(message_of(bad_rev, ds.view(), true)
            .rfind("[skeleton_conv] expected rev_idx to be the transpose of nbr_idx", 0) == 0);
  CHECK(
      message_of(dg.g, ds.host_view(), false).rfind("[skeleton_conv] expected device copies of the segment table", 0) ==
      0);
  DeviceSegments short_segs({3, 2});
  const std::string short_msg = message_of(dg.g, short_segs.view(), false);
  CHECK(short_msg.rfind("[skeleton_conv] expected segments of at least 3 frames", 0) == 0);
  CHECK(short_msg.find("got 2 frames in segment 1") != std::string::npos);
}
