// The runner of the kernel parity table (tests/parity/parity_table.h): per family, every case on the CPU
// kernels against the CUDA twins (tag [cuda]: skipped without a GPU, a failure under
// SKELBLEND_REQUIRE_GPU=1), run twice on the card for identical bits; the host/device formulas' host twins
// against the CPU kernels, bit for bit (untagged: every CPU build); and the table's own coverage (every
// kernel of every family list has a case, names are unique). A failure names the family, case, shape and
// output, the error against the stated tolerance and the worst element.
#include <catch2/catch.hpp>

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "parity/parity_table.h"

using namespace sb::test::parity;

namespace {

bool same_double_bits(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}

// Within `ulps` float ulps (float32 values held as doubles).
bool within_ulps(double got, double want, int ulps) {
  float g = static_cast<float>(got), w = static_cast<float>(want);
  for (int k = 0; k <= ulps; ++k) {
    if (g == w) return true;
    w = std::nextafter(w, g);
  }
  return false;
}

// What is wrong with `got` (from `impl`) against the CPU's `ref` under tolerance tol, or "".
std::string mismatch(const Output& got, const Output& ref, const char* impl, double tol, int ulps, double elem_tol) {
  const auto& a = got.values;
  const auto& r = ref.values;
  if (a.size() != r.size()) return fmt::format("{} gave {} elements, the cpu {}", impl, a.size(), r.size());
  double num = 0, den = 0, worst = -1;
  size_t worst_at = 0, bad = 0, first_bad = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool nan_a = std::isnan(a[i]), nan_r = std::isnan(r[i]);
    bool elem_bad = false;
    if (nan_a || nan_r) {
      elem_bad = !(nan_a && nan_r);
    } else if (tol == 0) {
      elem_bad = !same_double_bits(a[i], r[i]);
    } else {
      const double d = a[i] - r[i];
      if (!std::isfinite(d))
        elem_bad = a[i] != r[i];
      else {
        num += d * d;
        if (std::abs(d) > worst) worst = std::abs(d), worst_at = i;
      }
      den += std::isfinite(r[i]) ? r[i] * r[i] : 0;
      if (elem_tol >= 0 && !(std::abs(d) <= elem_tol * std::abs(r[i]))) elem_bad = true;
      if (ulps >= 0 && !within_ulps(a[i], r[i], ulps)) elem_bad = true;
    }
    if (elem_bad && bad++ == 0) first_bad = i;
  }
  if (bad)
    return fmt::format("{} of {} elements differ beyond {} (first at element {}: {} {:.17g} vs cpu {:.17g})", bad,
                       a.size(),
                       tol == 0    ? std::string("bit identity")
                       : ulps >= 0 ? fmt::format("{} ulp", ulps)
                                   : fmt::format("{:g} relative per element", elem_tol),
                       first_bad, impl, a[first_bad], r[first_bad]);
  if (tol > 0) {
    const double rel = std::sqrt(num) / std::max(std::sqrt(den), 1e-300);
    if (!(rel <= tol))
      return fmt::format(
          "relative error {:.3g} > tolerance {:.3g} (max abs error {:.3g} at element {}: {} {:.17g} vs "
          "cpu {:.17g}; {} elements)",
          rel, tol, worst, worst_at, impl, a[worst_at], r[worst_at], a.size());
  }
  return "";
}

bool all_poison(const Output& o) {
  for (double v : o.values)
    if (!(std::isnan(v) || v == -7777777.0)) return false;
  return true;
}

// The problems of one backend's outputs on their own: same_as pairs and untouched buffers.
void self_checks(const Outputs& outs, const char* impl, std::vector<std::string>* problems) {
  for (const Output& o : outs) {
    if (o.untouched && !all_poison(o))
      problems->push_back(fmt::format("output '{}': {} wrote into a buffer it was told to skip", o.name, impl));
    if (o.same_as.empty()) continue;
    const Output* other = nullptr;
    for (const Output& p : outs)
      if (p.name == o.same_as) other = &p;
    if (!other) {
      problems->push_back(fmt::format("output '{}': no output '{}' to compare with", o.name, o.same_as));
      continue;
    }
    const std::string m = mismatch(o, *other, impl, 0.0, -1, -1);
    if (!m.empty()) problems->push_back(fmt::format("output '{}' vs '{}' on {}: {}", o.name, o.same_as, impl, m));
  }
}

// Runs c on the CPU and twice on `other`; returns every problem found.
std::vector<std::string> check_case(const Case& c, Impl other) {
  std::vector<std::string> problems;
  Backend cpu(Impl::Cpu), b1(other), b2(other);
  const Outputs ref = c.run(cpu), got = c.run(b1), again = c.run(b2);
  const char* impl = impl_name(other);
  self_checks(ref, "cpu", &problems);
  self_checks(got, impl, &problems);
  if (got.size() != ref.size() || again.size() != ref.size()) {
    problems.push_back(fmt::format("{} gave {} outputs, the cpu {}", impl, got.size(), ref.size()));
    return problems;
  }
  for (size_t k = 0; k < ref.size(); ++k) {
    const Output &r = ref[k], &g = got[k];
    if (r.untouched) continue;
    // The host twins compute what the CPU kernels compute, with the same functions: bit for bit.
    const bool host = other == Impl::Host;
    const std::string m = mismatch(g, r, impl, host ? 0.0 : r.tol, host ? -1 : r.ulps, host ? -1.0 : r.elem_tol);
    if (!m.empty()) problems.push_back(fmt::format("output '{}': {}", r.name, m));
    const std::string rep = mismatch(again[k], g, impl, 0.0, -1, -1);
    if (!rep.empty()) problems.push_back(fmt::format("output '{}': a repeated {} run differs: {}", r.name, impl, rep));
  }
  return problems;
}

// Runs every case of `family` (that has a host twin, for Impl::Host) and fails once per failing case.
void run_family(const std::string& family, Impl other) {
  int ran = 0;
  for (const Case& c : parity_table()) {
    if (c.family != family || (other == Impl::Host && !c.host)) continue;
    ++ran;
    const std::vector<std::string> problems = check_case(c, other);
    if (problems.empty()) continue;
    std::string text = fmt::format("[parity] family {}, case '{}', shape {}: {} against cpu", c.family, c.name, c.shape,
                                   impl_name(other));
    for (const std::string& p : problems) text += "\n  " + p;
    FAIL_CHECK(text);
  }
  INFO("family " << family);
  CHECK(ran > 0);
  WARN("parity " << family << ": " << ran << " cases against " << impl_name(other));
}

}  // namespace

#define SB_PARITY_CUDA(fam)                                                                                      \
  TEST_CASE("parity " fam ": every case of the table, CPU kernels against their CUDA twins", "[cuda][parity]") { \
    SB_REQUIRE_CUDA();                                                                                           \
    run_family(fam, Impl::Cuda);                                                                                 \
  }

SB_PARITY_CUDA("adam")
SB_PARITY_CUDA("contact_loss")
SB_PARITY_CUDA("elementwise")
SB_PARITY_CUDA("gradient_penalty")
SB_PARITY_CUDA("index_linalg")
SB_PARITY_CUDA("modulate")
SB_PARITY_CUDA("pad")
SB_PARITY_CUDA("random")
SB_PARITY_CUDA("reduce")
SB_PARITY_CUDA("resample")
SB_PARITY_CUDA("segment_reduce")
SB_PARITY_CUDA("skeleton_conv")

TEST_CASE("parity adam: host twins of the per-tensor and multi-tensor updates equal the CPU kernels bit for bit",
          "[parity]") {
  run_family("adam", Impl::Host);
}

TEST_CASE("parity elementwise: host twins of the host/device formulas equal the CPU kernels bit for bit", "[parity]") {
  run_family("elementwise", Impl::Host);
}

TEST_CASE("parity random: host twins of the Philox draws equal the CPU kernels bit for bit", "[parity]") {
  run_family("random", Impl::Host);
}

TEST_CASE("parity table: every kernel of every family list has a case, and cases are named uniquely", "[parity]") {
  const std::vector<Case> table = parity_table();
  std::set<std::string> covered, names, families;
  for (const Case& c : table) {
    for (const std::string& k : c.kernels) covered.insert(c.family + "/" + k);
    families.insert(c.family);
    INFO("case " << c.family << " / " << c.name << " / " << c.shape);
    CHECK(names.insert(c.family + " / " + c.name + " / " + c.shape).second);
    CHECK(c.run != nullptr);
  }
  const std::vector<std::string> listed = listed_kernels();
  CHECK(listed.size() == 39);
  for (const std::string& k : listed) {
    INFO("kernel " << k << " (kernels/kernel_list.h) has no case in tests/parity/parity_table.cpp");
    CHECK(covered.count(k) == 1);
  }
  for (const std::string& k : covered) {
    INFO("case names kernel " << k << ", which no family list has");
    CHECK(std::find(listed.begin(), listed.end(), k) != listed.end());
  }
  CHECK(families.size() == 12);
  // The per-family counts the runner reports.
  for (const std::string& f : families) {
    int64_t n = 0, host = 0;
    for (const Case& c : table)
      if (c.family == f) n += 1, host += c.host;
    WARN("parity table: " << f << " " << n << " cases (" << host << " with a host twin)");
  }
}
