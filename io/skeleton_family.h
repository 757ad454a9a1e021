// Skeleton families of SPEC §2 (mixamo24, cmu31, cmu25, bandai21, elephant40, crab56), the selection rule
// over a file's joints, and the generic fallback. Checked by tests/io/test_families.cpp (the mixamo24
// parents list, per-file families of every shared file).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "io/bvh.h"

namespace sb::io {

enum class ContactOrder { ganimator, blend_code };

struct FamilyInfo {
  std::string name;
  std::vector<std::string> joints;    // template names in model order (empty: "all joints", elephant/crab)
  std::vector<std::string> contacts;  // template contact names (ganimator order); empty: rule by name
  double contact_threshold = 0.018;
  double scale = 1.0;           // metres per file unit
  bool keep_file_order = true;  // false only for mixamo24 (its listed order is the model order)
};
const std::vector<FamilyInfo>& families();
const FamilyInfo* find_family(const std::string& name);  // nullptr if unknown

// The joints a selection works on: the file's joints below any collapsed static root, in depth-first order.
struct JointView {
  std::vector<int> source;              // indices into the BvhSkeleton
  std::vector<std::string> names;       // stripped names
  std::vector<int> parents;             // within the view, -1 for the root
  std::vector<bool> constant_rotation;  // rotation channels constant within 1e-4 degrees over the clip
  std::vector<double> median_height;    // median world height over frames, file units (generic contacts)
};

struct Selection {
  std::string family;
  std::vector<int> kept;      // view indices, model order
  std::vector<int> parents;   // model indices
  std::vector<int> contacts;  // model indices
  double contact_threshold = 0.018;
  double family_scale = 0;  // 0 for generic/custom: the height rule decides
  int exact_matches = 0;
  std::vector<std::string> notes;  // why this family (for inspect)
};

struct SelectOptions {
  std::string family = "auto";              // auto | <family> | generic
  std::vector<std::string> joints;          // explicit kept joints (names), overrides the family
  std::vector<std::string> contacts;        // explicit contact joints
  std::optional<double> contact_threshold;  // overrides the family's
  ContactOrder contact_order = ContactOrder::ganimator;
};

// Applies SPEC §2 "Selection" (or the generic fallback); throws sb::Error naming what is missing when an
// explicit family cannot be matched or the kept set is not ancestor-closed.
Selection select_skeleton(const JointView& view, const SelectOptions& opt, const std::string& path);

// Resolves a template name against the view: exact, else the first joint containing it; -1 if none.
int resolve_name(const JointView& view, const std::string& name, bool* exact = nullptr);

}  // namespace sb::io
