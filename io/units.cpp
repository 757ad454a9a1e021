// Unit-scale decision of SPEC §2. Why the plausibility check: a Mixamo rig exported in metres would
// otherwise shrink 100x to a 1 cm character; the hip height tells the two apart. Checked by
// tests/io/test_units_fps.cpp.
#include "io/units.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "base/check.h"

namespace sb::io {

double median(std::vector<double> v) {
  SB_CHECK(!v.empty(), "[units] median of nothing");
  const size_t n = v.size(), h = n / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  const double hi = v[h];
  if (n % 2) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + h);
  return 0.5 * (lo + hi);
}

double height_rule_scale(double h) {
  if (h > 20) return 0.01;
  if (h > 5) return 0.056444;
  return 1.0;
}

UnitDecision decide_unit_scale(const std::string& unit_scale, const std::string& family, double family_scale, double h,
                               double root_offset_y) {
  UnitDecision d;
  if (unit_scale == "ganimator") {
    d.scale = 1.0;
    if (root_offset_y > 10) d.scale *= 0.01;
    if (family == "cmu31") d.scale *= 0.14;
    d.rule = "ganimator rule (x0.01 if the root OFFSET y > 10, x0.14 for cmu31)";
    return d;
  }
  if (unit_scale != "auto") {
    char* end = nullptr;
    errno = 0;
    const double f = std::strtod(unit_scale.c_str(), &end);
    SB_CHECK(!unit_scale.empty() && *end == '\0' && errno == 0 && std::isfinite(f) && f > 0,
             "[units] unit scale must be auto, ganimator or a positive factor, got '{}'", unit_scale);
    d.scale = f;
    d.rule = "given (--scale)";
    return d;
  }
  const double generic = height_rule_scale(h);
  if (family_scale > 0) {
    const double hip = h * family_scale;
    if (hip >= 0.3 && hip <= 3.0) {
      d.scale = family_scale;
      d.rule = fmt::format("family {} (hip height {:.3f} m is plausible)", family, hip);
      return d;
    }
    d.scale = generic;
    d.rule = fmt::format("generic height rule (h = {:.4g} file units)", h);
    d.warning = fmt::format(
        "[units] family {} scale x{} gives a hip height of {:.3g} m, outside 0.3-3 m; using the height rule: x{}",
        family, family_scale, hip, generic);
    return d;
  }
  d.scale = generic;
  d.rule = fmt::format("generic height rule (h = {:.4g} file units)", h);
  return d;
}

}  // namespace sb::io
