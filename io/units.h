// Units to metres (SPEC §2): the family's scale when the resulting standing hip height is plausible
// (0.3-3 m), else the generic height rule; `unit_scale = ganimator` and explicit factors. Checked by
// tests/io/test_units_fps.cpp and the per-file scales of tests/io/test_bvh_files.cpp.
#pragma once
#include <string>
#include <vector>

namespace sb::io {

double median(std::vector<double> v);  // of a non-empty vector (mean of the two middle values if even)

// Generic height rule on h = median over frames of (root height - lowest joint height), file units:
// x0.01 if h > 20, x0.056444 (CMU unit) if 5 < h <= 20, else x1.
double height_rule_scale(double h_file_units);

struct UnitDecision {
  double scale = 1.0;
  std::string rule;     // for inspect: which rule gave the scale
  std::string warning;  // non-empty when the family's scale was rejected as implausible
};

// unit_scale: "auto" | "ganimator" | a positive factor. family_scale = 0 means no family scale
// (generic/custom skeletons). root_offset_y: the source root's OFFSET y (the ganimator rule).
UnitDecision decide_unit_scale(const std::string& unit_scale, const std::string& family, double family_scale,
                               double h_file_units, double root_offset_y);

}  // namespace sb::io
