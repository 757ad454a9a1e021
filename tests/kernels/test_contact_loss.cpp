// Kernel-level tests of the fused contact loss (kernels/contact_loss.h), called on raw arrays: a 17-joint
// humanoid tree with four foot contacts and motions of their own offsets, ragged lengths 1, 2, odd and
// longer than the forward's lanes; per-segment losses and local positions against the composite of
// model/net/kinematics.h in float64 (both forms, both 6D layouts), the backward against the composite's
// autograd gradient, identical bits for 1, 2 and 3 threads, and the host checks.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "kernels/contact_loss.h"
#include "model/net/kinematics.h"
#include "support/kernel_test.h"

using namespace sb;
using namespace sb::kern;
using sb::test::Seg;

namespace {

// Root 0; legs 1-4 and 5-8 (hip, knee, ankle, toe); spine 9-12; arms 13-14 and 15-16.
const std::vector<int> kParents = {-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 10, 13, 10, 15};
const std::vector<int> kContacts = {3, 4, 7, 8};
constexpr int kJ = 17, kNc = 4;
constexpr int64_t kC = 6 * (kJ + kNc + 1);

ContactChains chains(bool paper, bool rows) {
  ContactChains g;
  g.joints = kJ;
  g.contacts = kNc;
  g.paper_form = paper;
  g.rows_layout = rows;
  for (int c = 0; c < kNc; ++c) {
    std::vector<int> up;
    for (int j = kContacts[c]; j >= 0; j = kParents[j]) up.push_back(j);
    g.path_len[c] = static_cast<int>(up.size());
    for (size_t i = 0; i < up.size(); ++i) g.path[c][i] = up[up.size() - 1 - i];
  }
  return g;
}

// Offsets of motion k (metres, each motion scaled differently), (J, 3) row-major.
std::vector<double> offsets_of(int k) {
  std::mt19937 gen(40 + k);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  std::vector<double> o(kJ * 3, 0.0);
  for (int j = 1; j < kJ; ++j)
    for (int d = 0; d < 3; ++d) o[j * 3 + d] = (d == 1 ? -0.3 : 0.0) + u(gen);
  for (auto& v : o) v *= 1.0 + 0.1 * k;
  return o;
}

// Random non-zero features: 6D entries and labels in +-[0.2, 1], root steps around a walk.
std::vector<double> features(const Seg& s, uint32_t seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> mag(0.2, 1.0);
  std::bernoulli_distribution sgn(0.5);
  std::vector<double> f(static_cast<size_t>(kC * s.total()));
  for (auto& v : f) v = mag(gen) * (sgn(gen) ? 1 : -1);
  return f;
}

double rel_err(const std::vector<double>& a, const std::vector<double>& b) {
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i) num += (a[i] - b[i]) * (a[i] - b[i]), den += b[i] * b[i];
  return std::sqrt(num / std::max(den, 1e-300));
}

model::KinematicSkeleton skeleton(int k) {
  model::KinematicSkeleton sk;
  sk.parents = kParents;
  sk.contacts = kContacts;
  sk.offsets = from_vector(offsets_of(k), {kJ, 3}, DType::F64);
  return sk;
}

// Motion k's (C, L) block of f as a float64 tensor.
Tensor block(const std::vector<double>& f, const Seg& s, int64_t k, bool grad) {
  const auto b = f.begin() + kC * s.start[k];
  Tensor t = from_vector(std::vector<double>(b, b + kC * s.len[k]), {kC, s.len[k]}, DType::F64);
  t.set_requires_grad(grad);
  return t;
}

struct Run {
  std::vector<double> local, seg, out, gf;
};
template <class T>
Run run(const ContactChains& g, const Seg& s, const std::vector<double>& f64, T scale, T gout) {
  std::vector<T> f(f64.begin(), f64.end()), off;
  for (int64_t k = 0; k < s.count(); ++k) {
    auto o = offsets_of(static_cast<int>(k));
    off.insert(off.end(), o.begin(), o.end());
  }
  std::vector<T> local(static_cast<size_t>(s.total() * kNc * 3), T(-7)), seg(static_cast<size_t>(s.count()), T(-7)),
      out(1, T(-7)), gf(f.size(), T(-7));
  contact_loss_forward<T>(g, s.view(), f.data(), off.data(), scale, local.data(), seg.data(), out.data());
  contact_loss_backward<T>(g, s.view(), f.data(), off.data(), local.data(), &gout, scale, gf.data());
  Run r;
  r.local.assign(local.begin(), local.end());
  r.seg.assign(seg.begin(), seg.end());
  r.out.assign(out.begin(), out.end());
  r.gf.assign(gf.begin(), gf.end());
  return r;
}

}  // namespace

TEST_CASE("contact_loss kernels: losses, local positions and gradient equal the composite in float64", "[kernels]") {
  const Seg s({1, 2, 7, 600, 33});  // 600 frames: lanes hold two frames each
  const std::vector<double> f = features(s, 3);
  for (bool paper : {false, true})
    for (bool rows : {true, false}) {
      INFO((paper ? "paper" : "every_stage") << (rows ? ", rows" : ", columns"));
      const Run r = run<double>(chains(paper, rows), s, f, 0.25, 1.5);
      std::vector<double> ref_seg, ref_local, ref_gf;
      double ref_out = 0;
      for (int64_t k = 0; k < s.count(); ++k) {
        model::KinematicSkeleton sk = skeleton(static_cast<int>(k));
        Tensor fk = block(f, s, k, true);
        Tensor loss = model::contact_loss(fk, sk, 0.7, -1.3, paper, rows);
        ref_seg.push_back(loss.item());
        ref_out += 0.25 * loss.item();
        Tensor g = grad({loss}, {fk})[0];
        for (double v : g.to_vector()) ref_gf.push_back(1.5 * 0.25 * v);
        // The composite's world positions less the root's are the kernel's local positions.
        std::vector<double> p = model::joint_positions(fk.detach(), sk, 0.7, -1.3, rows).to_vector();
        for (int64_t t = 0; t < s.len[k]; ++t)
          for (int c = 0; c < kNc; ++c)
            for (int d = 0; d < 3; ++d) ref_local.push_back(p[(t * kJ + kContacts[c]) * 3 + d] - p[t * kJ * 3 + d]);
      }
      CHECK(r.seg[0] == 0.0);  // one frame: no velocity
      CHECK(rel_err(r.seg, ref_seg) < 1e-12);
      CHECK(std::abs(r.out[0] - ref_out) <= 1e-12 * std::abs(ref_out));
      CHECK(rel_err(r.local, ref_local) < 1e-12);
      CHECK(rel_err(r.gf, ref_gf) < 1e-11);
      // Channels nothing depends on are written as exact zeros: the root's last three, the labels' other five.
      const int64_t L = s.len[2], st = s.start[2];
      for (int64_t t = 0; t < L; ++t) {
        CHECK(r.gf[static_cast<size_t>(kC * st + (6 * (kJ + kNc) + 4) * L + t)] == 0.0);
        CHECK(r.gf[static_cast<size_t>(kC * st + (6 * kJ + 1) * L + t)] == 0.0);
      }
      // Joints on no contact's chain (the head, 12) get no gradient; those on one (the hip, 1) do.
      double head = 0, hip = 0;
      for (int64_t t = 0; t < L; ++t)
        for (int e = 0; e < 6; ++e) {
          head += std::abs(r.gf[static_cast<size_t>(kC * st + (6 * 12 + e) * L + t)]);
          hip += std::abs(r.gf[static_cast<size_t>(kC * st + (6 * 1 + e) * L + t)]);
        }
      CHECK(head == 0.0);
      CHECK(hip > 0.0);
    }
}

TEST_CASE("contact_loss kernels: float32 is close to float64, and 1, 2 or 3 threads give identical bits", "[kernels]") {
  const Seg s({1, 2, 7, 600, 33});
  const std::vector<double> f = features(s, 5);
  for (bool paper : {false, true}) {
    const ContactChains g = chains(paper, true);
    const Run r64 = run<double>(g, s, f, 0.5, 1.0);
    Run r1, r2, r3;
    test::with_threads(1, [&] { r1 = run<float>(g, s, f, 0.5f, 1.0f); });
    test::with_threads(2, [&] { r2 = run<float>(g, s, f, 0.5f, 1.0f); });
    test::with_threads(3, [&] { r3 = run<float>(g, s, f, 0.5f, 1.0f); });
    CHECK(rel_err(r1.seg, r64.seg) < 1e-5);
    CHECK(rel_err(r1.gf, r64.gf) < 1e-4);
    for (const Run* o : {&r2, &r3}) {
      CHECK(test::same_bits(o->local, r1.local));
      CHECK(test::same_bits(o->seg, r1.seg));
      CHECK(test::same_bits(o->out, r1.out));
      CHECK(test::same_bits(o->gf, r1.gf));
    }
  }
}

TEST_CASE("contact_loss kernels: the host checks refuse bad chains and empty segments", "[kernels]") {
  const Seg s({3, 2});
  ContactChains g = chains(false, true);
  CHECK_NOTHROW(check_contact_loss_args(g, s.view()));
  ContactChains bad = g;
  bad.path[1][0] = 2;
  CHECK_THROWS_WITH(check_contact_loss_args(bad, s.view()), Catch::Contains("start at the root"));
  bad = g;
  bad.path_len[0] = kContactMaxPath + 1;
  CHECK_THROWS_WITH(check_contact_loss_args(bad, s.view()), Catch::Contains("chain of 1.."));
  bad = g;
  bad.contacts = 0;
  CHECK_THROWS_WITH(check_contact_loss_args(bad, s.view()), Catch::Contains("contacts"));
  const Seg e({3, 0});
  CHECK_THROWS_WITH(check_contact_loss_args(g, e.view()), Catch::Contains("non-empty segments"));
}
