// Skeleton families, the selection rule and the generic fallback, transcribed from SPEC §2 (tables and
// rules (1)-(4)). Checked by tests/io/test_families.cpp: mixamo24's parents list, the family, kept-joint
// count and contacts of every shared file, explicit-family errors.
#include "io/skeleton_family.h"
#include "base/text.h"

#include <algorithm>
#include <cctype>
#include <numeric>

#include "base/check.h"

namespace sb::io {

namespace {

std::vector<std::string> lr(const std::vector<std::string>& parts, const char* left, const char* right) {
  std::vector<std::string> out;
  for (const auto& p : parts) out.push_back(left + p);
  for (const auto& p : parts) out.push_back(right + p);
  return out;
}

std::vector<std::string> cat(std::initializer_list<std::vector<std::string>> lists) {
  std::vector<std::string> out;
  for (const auto& l : lists) out.insert(out.end(), l.begin(), l.end());
  return out;
}

using text::lower;

bool ends_with(const std::string& s, const std::string& suf) {
  return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}

}  // namespace

const std::vector<FamilyInfo>& families() {
  static const std::vector<FamilyInfo> f = [] {
    std::vector<FamilyInfo> v;
    FamilyInfo m;
    m.name = "mixamo24";
    m.joints = cat({{"Hips"},
                    lr({"UpLeg", "Leg", "Foot", "ToeBase", "Toe_End"}, "Left", "Right"),
                    {"Spine", "Spine1", "Spine2", "Neck", "Head"},
                    lr({"Shoulder", "Arm", "ForeArm", "Hand"}, "Left", "Right")});
    m.contacts = {"LeftToe_End", "RightToe_End", "LeftToeBase", "RightToeBase"};
    m.scale = 0.01;
    m.keep_file_order = false;
    v.push_back(m);

    FamilyInfo c31;
    c31.name = "cmu31";
    c31.joints = cat({{"Hips", "LHipJoint", "RHipJoint"},
                      lr({"UpLeg", "Leg", "Foot", "ToeBase"}, "Left", "Right"),
                      {"LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"},
                      lr({"Shoulder", "Arm", "ForeArm", "Hand", "FingerBase", "HandIndex1"}, "Left", "Right"),
                      {"LThumb", "RThumb"}});
    c31.contacts = {"LeftToeBase", "RightToeBase"};
    c31.scale = 0.056444;
    v.push_back(c31);

    // cmu25: cmu31 without the six joints below the hands (finger bases, index tips, thumbs).
    FamilyInfo c25 = c31;
    c25.name = "cmu25";
    const std::vector<std::string> hand_leaves = {"LeftFingerBase",  "LeftHandIndex1",  "LThumb",
                                                  "RightFingerBase", "RightHandIndex1", "RThumb"};
    c25.joints.erase(std::remove_if(c25.joints.begin(), c25.joints.end(),
                                    [&](const std::string& n) {
                                      return std::find(hand_leaves.begin(), hand_leaves.end(), n) != hand_leaves.end();
                                    }),
                     c25.joints.end());
    v.push_back(c25);

    FamilyInfo b;
    b.name = "bandai21";
    b.joints = cat({{"Hips", "Spine", "Chest", "Neck", "Head"},
                    {"Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L"},
                    {"Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R"},
                    {"UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L"},
                    {"UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R"}});
    b.contacts = {"Foot_L", "Toes_L", "Foot_R", "Toes_R"};
    b.scale = 0.01;
    v.push_back(b);

    FamilyInfo e;  // all 40 joints; contacts by name rule
    e.name = "elephant40";
    e.scale = 1.0;
    v.push_back(e);

    FamilyInfo cr;  // all 56 joints; the six leg tips
    cr.name = "crab56";
    cr.contact_threshold = 0.006;
    cr.scale = 1.0;
    v.push_back(cr);
    return v;
  }();
  return f;
}

const FamilyInfo* find_family(const std::string& name) {
  for (const auto& f : families())
    if (f.name == name) return &f;
  return nullptr;
}

int resolve_name(const JointView& view, const std::string& name, bool* exact) {
  for (size_t i = 0; i < view.names.size(); ++i)
    if (view.names[i] == name) {
      if (exact) *exact = true;
      return static_cast<int>(i);
    }
  for (size_t i = 0; i < view.names.size(); ++i)
    if (view.names[i].find(name) != std::string::npos) {
      if (exact) *exact = false;
      return static_cast<int>(i);
    }
  return -1;
}

namespace {

// A candidate kept set under a template; `missing` lists what did not resolve.
struct Attempt {
  std::vector<int> kept;      // view indices, model order
  std::vector<int> contacts;  // view indices
  int exact = 0;
  std::vector<std::string> missing;
  std::string why_not;  // non-empty when incomplete or not ancestor-closed
};

// Rule (4): every kept joint but the root has its view parent kept; the view root is kept.
std::string ancestor_problem(const JointView& v, const std::vector<int>& kept) {
  std::vector<char> in(v.names.size(), 0);
  for (int k : kept) in[k] = 1;
  if (kept.empty()) return "no joints kept";
  if (!in[0]) return fmt::format("the root '{}' is not kept", v.names[0]);
  for (int k : kept)
    if (v.parents[k] >= 0 && !in[v.parents[k]])
      return fmt::format("'{}' is kept but its parent '{}' is not (the kept set must be ancestor-closed)", v.names[k],
                         v.names[v.parents[k]]);
  return {};
}

// Contacts of elephant40: names containing Foot, Toe or Hand, in file order.
std::vector<int> name_contacts(const JointView& v, const std::vector<std::string>& words, bool case_insensitive,
                               const std::vector<int>& among) {
  std::vector<int> out;
  for (int k : among) {
    const std::string n = case_insensitive ? lower(v.names[k]) : v.names[k];
    for (const auto& w : words)
      if (n.find(case_insensitive ? lower(w) : w) != std::string::npos) {
        out.push_back(k);
        break;
      }
  }
  return out;
}

std::vector<int> all_joints(const JointView& v) {
  std::vector<int> a(v.names.size());
  std::iota(a.begin(), a.end(), 0);
  return a;
}

Attempt try_family(const JointView& v, const FamilyInfo& f, ContactOrder order) {
  Attempt a;
  const int n = static_cast<int>(v.names.size());
  if (f.name == "elephant40" || f.name == "crab56") {
    const int want = f.name == "elephant40" ? 40 : 56;
    a.kept = all_joints(v);
    if (f.name == "elephant40") {
      a.contacts = name_contacts(v, {"Foot", "Toe", "Hand"}, false, a.kept);
    } else {
      for (int k = 0; k < n; ++k)
        if (ends_with(v.names[k], "_05_end") || ends_with(v.names[k], "_10_end") || ends_with(v.names[k], "_15_end"))
          a.contacts.push_back(k);
    }
    a.exact = n;
    if (n != want)
      a.why_not = fmt::format("{} joints, not {}", n, want);
    else if (a.contacts.size() != 6)
      a.why_not = fmt::format("{} contact joints found, not 6", a.contacts.size());
    return a;
  }
  std::vector<char> used(n, 0);
  std::vector<int> resolved;  // parallel to f.joints
  for (const auto& name : f.joints) {
    bool exact = false;
    int k = -1;
    // exact first; else the first containing joint not already claimed by another template name
    for (int i = 0; i < n && k < 0; ++i)
      if (v.names[i] == name && !used[i]) k = i, exact = true;
    for (int i = 0; i < n && k < 0; ++i)
      if (!used[i] && v.names[i].find(name) != std::string::npos) k = i;
    if (k < 0) {
      a.missing.push_back(name);
      resolved.push_back(-1);
      continue;
    }
    used[k] = 1;
    a.exact += exact;
    a.kept.push_back(k);
    resolved.push_back(k);
  }
  if (!a.missing.empty()) {
    a.why_not = fmt::format("{} of {} joints missing (first: {})", a.missing.size(), f.joints.size(), a.missing[0]);
    return a;
  }
  if (f.keep_file_order) std::sort(a.kept.begin(), a.kept.end());
  std::vector<std::string> cnames = f.contacts;
  if (f.name == "mixamo24" && order == ContactOrder::blend_code)
    cnames = {"LeftToeBase", "LeftToe_End", "RightToeBase", "RightToe_End"};
  for (const auto& c : cnames) {
    const size_t pos = std::find(f.joints.begin(), f.joints.end(), c) - f.joints.begin();
    a.contacts.push_back(resolved[pos]);  // the joint its template name resolved to
  }
  a.why_not = ancestor_problem(v, a.kept);
  return a;
}

// Parents in model order: nearest kept ancestor (the view parent, the set being ancestor-closed).
std::vector<int> model_parents(const JointView& v, const std::vector<int>& kept) {
  std::vector<int> model_of(v.names.size(), -1);
  for (size_t m = 0; m < kept.size(); ++m) model_of[kept[m]] = static_cast<int>(m);
  std::vector<int> p(kept.size(), -1);
  for (size_t m = 0; m < kept.size(); ++m) {
    int a = v.parents[kept[m]];
    while (a >= 0 && model_of[a] < 0) a = v.parents[a];
    p[m] = a < 0 ? -1 : model_of[a];
  }
  return p;
}

std::vector<int> to_model(const std::vector<int>& kept, const std::vector<int>& view_idx) {
  std::vector<int> out;
  for (int k : view_idx) out.push_back(static_cast<int>(std::find(kept.begin(), kept.end(), k) - kept.begin()));
  return out;
}

// Generic fallback: all joints, minus leaves (repeatedly) whose rotation never changes. Children come
// after their parents, so one pass from the last joint backwards drops whole constant chains (linear time,
// even for a pathological 100000-deep chain).
std::vector<int> generic_kept(const JointView& v) {
  const int n = static_cast<int>(v.names.size());
  std::vector<char> in(n, 1);
  std::vector<int> kids(n, 0);
  for (int k = 1; k < n; ++k) ++kids[v.parents[k]];
  for (int k = n - 1; k >= 1; --k)
    if (kids[k] == 0 && v.constant_rotation[k]) {
      in[k] = 0;
      --kids[v.parents[k]];
    }
  std::vector<int> kept;
  for (int k = 0; k < n; ++k)
    if (in[k]) kept.push_back(k);
  return kept;
}

std::vector<int> generic_contacts(const JointView& v, const std::vector<int>& kept) {
  std::vector<int> c = name_contacts(v, {"toe", "foot", "ankle", "heel"}, true, kept);
  if (!c.empty()) return c;
  std::vector<char> has_kid(v.names.size(), 0);
  for (int k : kept)
    if (v.parents[k] >= 0) has_kid[v.parents[k]] = 1;
  std::vector<int> leaves;
  for (int k : kept)
    if (!has_kid[k] && k != 0) leaves.push_back(k);
  std::stable_sort(leaves.begin(), leaves.end(), [&](int a, int b) { return v.median_height[a] < v.median_height[b]; });
  if (leaves.size() > 2) leaves.resize(2);
  std::sort(leaves.begin(), leaves.end());
  return leaves;
}

}  // namespace

Selection select_skeleton(const JointView& v, const SelectOptions& opt, const std::string& path) {
  Selection s;
  std::vector<int> kept, contacts;
  if (!opt.joints.empty()) {
    for (const auto& n : opt.joints) {
      const int k = resolve_name(v, n);
      SB_CHECK(k >= 0, "[skeleton] {}: joint '{}' (from --joints) is not in the file", path, n);
      if (std::find(kept.begin(), kept.end(), k) == kept.end()) kept.push_back(k);
    }
    std::sort(kept.begin(), kept.end());
    const std::string prob = ancestor_problem(v, kept);
    SB_CHECK(prob.empty(), "[skeleton] {}: --joints: {}", path, prob);
    s.family = "custom";
    contacts = generic_contacts(v, kept);
    s.notes.push_back("joints given explicitly");
  } else if (opt.family == "generic") {
    s.family = "generic";
    kept = generic_kept(v);
    contacts = generic_contacts(v, kept);
    s.notes.push_back("generic family requested");
  } else if (opt.family != "auto") {
    const FamilyInfo* f = find_family(opt.family);
    SB_CHECK(f,
             "[skeleton] unknown family '{}' (expected auto, generic, mixamo24, cmu31, cmu25, bandai21, elephant40 or "
             "crab56)",
             opt.family);
    Attempt a = try_family(v, *f, opt.contact_order);
    SB_CHECK(a.why_not.empty(), "[skeleton] {}: family {} does not fit this skeleton: {}{}", path, f->name, a.why_not,
             a.missing.size() > 1 ? fmt::format(" (missing: {})", fmt::join(a.missing, ", ")) : std::string());
    s.family = f->name;
    kept = a.kept;
    contacts = a.contacts;
    s.exact_matches = a.exact;
    s.contact_threshold = f->contact_threshold;
    s.family_scale = f->scale;
    s.notes.push_back(fmt::format("family {} requested", f->name));
  } else {
    const FamilyInfo* best = nullptr;
    Attempt best_a;
    for (const auto& f : families()) {
      Attempt a = try_family(v, f, opt.contact_order);
      if (!a.why_not.empty()) {
        s.notes.push_back(fmt::format("{}: {}", f.name, a.why_not));
        continue;
      }
      s.notes.push_back(fmt::format("{}: complete, {} exact matches of {}", f.name, a.exact, a.kept.size()));
      if (!best || a.exact > best_a.exact || (a.exact == best_a.exact && a.kept.size() > best_a.kept.size())) {
        best = &f;
        best_a = a;
      }
    }
    if (best) {
      s.family = best->name;
      kept = best_a.kept;
      contacts = best_a.contacts;
      s.exact_matches = best_a.exact;
      s.contact_threshold = best->contact_threshold;
      s.family_scale = best->scale;
    } else {
      s.family = "generic";
      kept = generic_kept(v);
      contacts = generic_contacts(v, kept);
      s.notes.push_back("no family template is complete: generic fallback");
    }
  }
  if (!opt.contacts.empty()) {
    contacts.clear();
    for (const auto& n : opt.contacts) {
      const int k = resolve_name(v, n);
      SB_CHECK(k >= 0, "[skeleton] {}: contact joint '{}' (from --contacts) is not in the file", path, n);
      SB_CHECK(std::find(kept.begin(), kept.end(), k) != kept.end(),
               "[skeleton] {}: contact joint '{}' is not among the kept joints", path, v.names[k]);
      contacts.push_back(k);
    }
  }
  if (opt.contact_threshold) {
    SB_CHECK(*opt.contact_threshold > 0, "[skeleton] --contact-threshold must be positive, got {}",
             *opt.contact_threshold);
    s.contact_threshold = *opt.contact_threshold;
  }
  s.kept = kept;
  s.parents = model_parents(v, kept);
  s.contacts = to_model(kept, contacts);
  for (size_t m = 1; m < kept.size(); ++m)
    SB_CHECK(s.parents[m] >= 0 && s.parents[m] < static_cast<int>(m),
             "[skeleton] {}: joint '{}' comes before its parent", path, v.names[kept[m]]);
  return s;
}

}  // namespace sb::io
