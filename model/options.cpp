// The option table of SPEC.md (model/options.h): one entry per `name = default | alt…` the SPEC names,
// plus the settings it fixes as numbers that a user may reasonably want to change (Adam's constants, the
// foot-fix IK, evaluation sample counts). Parsing is strict and locale-independent (std::from_chars);
// every accepted value is rewritten to one canonical text so equal settings compare and store equal.
// Checked by tests/model/test_options.cpp.
#include "model/options.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>

#include "io/skeleton_family.h"
#include "kernels/check.h"

namespace sb::model {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- canonical number text ----------------------------------------------------------------------

// The shortest %g text that reads back to d, with a tidy exponent ("1e-8", not "1e-08"). Used both for
// canonical values and for printing bounds, so a default written in the table is what a user types.
std::string format_real(double d) {
  if (d == 0) return "0";  // also folds -0
  char buf[64];
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof(buf), "%.*g", p, d);
    double back = 0;
    auto r = std::from_chars(buf, buf + std::char_traits<char>::length(buf), back);
    if (r.ec == std::errc() && back == d) break;
  }
  std::string s(buf);
  auto e = s.find('e');
  if (e != std::string::npos && s[e + 1] == '+') {
    // %g writes 20 at precision 1 as "2e+01"; an integer part below 1e16 reads better written out.
    const int ex = std::atoi(s.c_str() + e + 2);
    if (ex < 16) {
      std::snprintf(buf, sizeof(buf), "%.*g", ex + 1, d);
      s = buf;
      e = s.find('e');
    }
  }
  if (e == std::string::npos) return s;
  std::string mant = s.substr(0, e), ex = s.substr(e + 1);
  bool neg = !ex.empty() && ex[0] == '-';
  if (!ex.empty() && (ex[0] == '-' || ex[0] == '+')) ex = ex.substr(1);
  while (ex.size() > 1 && ex[0] == '0') ex = ex.substr(1);
  return mant + "e" + (neg ? "-" : "") + ex;
}

bool parse_int(const std::string& s, int64_t* out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  int64_t v = 0;
  auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) return false;
  *out = v;
  return true;
}

bool parse_real(const std::string& s, double* out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+') ++b;  // "+1.5" is harmless; from_chars alone refuses it
  double v = 0;
  auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

std::string trim(const std::string& s) {
  size_t b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    size_t c = s.find(',', start);
    out.push_back(trim(s.substr(start, c == std::string::npos ? std::string::npos : c - start)));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return out;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

// ---- the table ----------------------------------------------------------------------------------

OptionSpec choice(const char* name, const char* section, std::vector<std::string> choices, const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Choice;
  s.default_value = choices.front();
  s.choices = std::move(choices);
  s.help = help;
  return s;
}
OptionSpec boolean(const char* name, const char* section, bool def, const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Bool;
  s.default_value = def ? "true" : "false";
  s.help = help;
  return s;
}
OptionSpec integer(const char* name, const char* section, int64_t def, double lo, double hi, const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Int;
  s.default_value = std::to_string(def);
  s.min = lo;
  s.max = hi;
  s.help = help;
  return s;
}
OptionSpec real(const char* name, const char* section, double def, double lo, double hi, bool lo_open, bool hi_open,
                const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Real;
  s.default_value = format_real(def);
  s.min = lo;
  s.max = hi;
  s.min_open = lo_open;
  s.max_open = hi_open;
  s.help = help;
  return s;
}

std::vector<OptionSpec> build_specs() {
  const char* s2 = "§2 motion";
  const char* s3 = "§3 topology";
  const char* s5 = "§5 pyramid and noise";
  const char* s6 = "§6 conditioning";
  const char* s7 = "§7 losses";
  const char* s8 = "§8 training";
  const char* s9 = "§9 inference and export";
  const char* s10 = "§10 evaluation";
  const char* s11 = "§11 compute";
  std::vector<OptionSpec> v;

  // §2
  v.push_back(boolean("bvh_strict", s2, true,
                      "a data-line count that differs from Frames: is an error (false: use the smaller, warn)"));
  v.push_back(choice("up_axis", s2, {"y", "z"}, "the files' up axis (z-up files are turned to +Y up)"));
  {
    OptionSpec s = choice("skeleton_family", s2, {"auto", "generic"},
                          "kept joints and contacts: best complete template (auto), a named one, or the generic rule");
    s.kind = OptionKind::ChoiceOrName;
    for (const auto& f : io::families()) s.names.push_back(f.name);
    v.push_back(s);
  }
  {
    OptionSpec s = choice("joints", s2, {""}, "explicit kept joints, comma-separated (empty: the family's)");
    s.kind = OptionKind::List;
    s.choices.clear();
    v.push_back(s);
    s.name = "contacts";
    s.help = "explicit contact joints, comma-separated, in channel order (empty: the family's)";
    v.push_back(s);
  }
  {
    OptionSpec s = choice("contact_threshold", s2, {"auto"},
                          "contact when a joint moves less than this (m/frame at 30 fps); auto: the family's");
    s.kind = OptionKind::ChoiceOrReal;
    s.min = 0;
    s.min_open = true;
    s.max = 10;
    v.push_back(s);
  }
  v.push_back(choice("contact_order", s2, {"ganimator", "blend_code"},
                     "order of the contact channels (blend_code: LeftToeBase, LeftToe_End, RightToeBase, ...)"));
  {
    OptionSpec s = choice("unit_scale", s2, {"auto", "ganimator"},
                          "metres per file unit: the family's if the hip height is plausible (auto), GANimator's "
                          "(x0.01 if root offset y > 10, x0.14 for cmu31), or a factor");
    s.kind = OptionKind::ChoiceOrReal;
    s.min = 0;
    s.min_open = true;
    v.push_back(s);
  }
  v.push_back(choice("fps_mode", s2, {"auto", "ganimator", "native"},
                     "to 30 fps: every n-th frame or resampled (auto), halved while faster than ~60 fps (ganimator), kept (native)"));
  v.push_back(choice("rot6d", s2, {"rows", "columns"},
                     "6D rotation layout: first two rows (GANimator) or first two columns (the blending code)"));

  // §3
  v.push_back(integer("neighbour_dist", s3, 2, 1, 16, "a joint's neighbourhood: joints within this tree distance"));
  v.push_back(boolean("enforce_contact", s3, true,
                      "each contact entity joins its joint's neighbourhood and copies it (SPEC §3 step 2)"));

  // §5
  v.push_back(integer("stages", s5, 7, 1, 20, "pyramid stages S (fewer when a clip's pyramid is shorter)"));
  v.push_back(choice("pyramid", s5, {"ganimator", "blend_code"},
                     "level lengths: rate 4/3 with GANimator's rounding, or the blending code's rate 1.333"));
  v.push_back(choice("noise", s5, {"per_channel", "broadcast"},
                     "training noise: one draw per channel and frame, or one row shared by all channels"));
  v.push_back(choice("zstar", s5, {"normal", "uniform"}, "reconstruction noise z*: N(0,1), or U[0,1) as the blending code"));
  v.push_back(integer("group_size", s5, 2, 1, 20, "stages trained together per group (7 stages: [1,2] [3,4] [5,6] [7])"));

  // §6
  v.push_back(choice("idmap_resample", s6, {"direct", "cascade"},
                     "stage id maps resampled from full rate, or cascaded within group 1 (the blending code)"));
  v.push_back(choice("id_encoding", s6, {"auto", "scalar", "onehot"},
                     "id map encoding: scalar v = sum k*w_k, or one-hot per entity; auto: scalar for K <= 2"));
  v.push_back(choice("cond_type", s6, {"spade", "film"},
                     "modulation: SPADE-like conv stacks h*(1+gamma)+beta, or per-frame FiLM h*gamma+beta"));
  {
    OptionSpec s = choice("cond_stages", s6, {"group1", "all", "none"},
                          "conditioned stages: the first group, all, none (batched GANimator), or a list like 1,3");
    s.kind = OptionKind::ChoiceOrList;
    s.min = 1;
    s.max = 20;
    v.push_back(s);
  }
  v.push_back(choice("cond_norm", s6, {"none", "instance", "batch"},
                     "parameter-free normalisation of h before the modulation"));
  v.push_back(choice("cond_position", s6, {"after_residual", "before_block"},
                     "modulate the stage output after the residual add, or the block input x+z"));

  // §7
  v.push_back(choice("gp_alpha", s7, {"per_element", "per_step"},
                     "gradient-penalty mixing alpha: one per motion, or one per step"));
  v.push_back(choice("critic", s7, {"blend_code", "ganimator"},
                     "critic loss: full Wasserstein terms, or halved with a pool of past fakes (GANimator)"));
  v.push_back(integer("pool_size", s7, 50, 0, 100000, "fakes kept per stage by the ganimator critic's pool"));
  v.push_back(choice("contact_loss", s7, {"every_stage", "paper"},
                     "foot-contact loss: unsquared on every stage, or the paper's Eq. 3 on the last stage"));
  v.push_back(real("lambda_adv", s7, 1, 0, 1e6, false, false, "weight of the generator's adversarial loss"));
  v.push_back(real("lambda_rec", s7, 50, 0, 1e6, false, false, "weight of the L1 reconstruction loss"));
  v.push_back(real("lambda_con", s7, 5, 0, 1e6, false, false, "weight of the foot-contact loss"));
  v.push_back(real("lambda_gp", s7, 1, 0, 1e6, false, false, "weight of the gradient penalty"));
  v.push_back(choice("gp_path", s7, {"fused", "composite"},
                     "gradient penalty through the fused double backward, or the autograd composite (checking)"));

  // §8
  v.push_back(choice("batching", s8, {"per_motion", "crop_common", "loop_common", "sequential_steps"},
                     "K motions: own lengths in one step, cropped to the shortest, looped to the longest, "
                     "or one step each"));
  v.push_back(integer("iterations", s8, 15000, 0, 1e9, "iterations per stage group (--iters)"));
  v.push_back(integer("critic_steps", s8, 5, 1, 1000, "critic steps per iteration (then 1 generator, 1 reconstruction)"));
  v.push_back(real("lr", s8, 1e-4, 0, 1, true, false, "Adam learning rate (G and D)"));
  v.push_back(real("beta1", s8, 0.9, 0, 1, false, true, "Adam beta1"));
  v.push_back(real("beta2", s8, 0.999, 0, 1, false, true, "Adam beta2"));
  v.push_back(real("adam_eps", s8, 1e-8, 0, 1, true, false, "Adam epsilon"));
  v.push_back(integer("seed", s8, 1337, 0, kInf, "seed of every random draw (weights, noise, z*, alpha) (--seed)"));

  // §9
  v.push_back(choice("infer_noise", s9, {"stage1", "all_stages"},
                     "inference noise a_1(t)*n on stage 1 only, or a_s(t)*n on every stage"));
  v.push_back(choice("root_start", s9, {"dominant", "origin"},
                     "integrate the root from the begin position of the motion dominant at frame 0, or from 0"));
  v.push_back(choice("export_rig", s9, {"full", "kept"},
                     "write the full source hierarchy (dropped joints at rest), or only the model's joints"));
  v.push_back(choice("dropped_pose", s9, {"mean", "first", "zero"},
                     "rest pose of joints the model does not carry: source mean, first frame, or identity"));
  {
    OptionSpec s = choice("skeleton_from", s9, {"dominant"},
                          "whose offsets the export uses: the motion dominant at frame 0, or motion k");
    s.kind = OptionKind::ChoiceOrInt;
    s.min = 0;
    s.max = 1000000;
    v.push_back(s);
  }
  v.push_back(choice("export_units", s9, {"source", "metres"}, "BVH units: the source file's, or metres"));
  v.push_back(choice("foot_fix", s9, {"on", "off"}, "GANimator's foot-contact fix (IK) on the exported BVH"));
  v.push_back(integer("foot_fix_iters", s9, 500, 0, 1000000, "foot-fix IK Adam steps"));
  v.push_back(real("foot_fix_lr", s9, 1e-3, 0, 1, true, false, "foot-fix IK Adam learning rate"));
  v.push_back(integer("foot_fix_window", s9, 5, 0, 1000, "frames blended towards a pinned contact on each side (L)"));

  // §10
  v.push_back(choice("eval_feats", s10, {"raw", "orthonormalised"},
                     "features for the patch metrics: raw 6D + contacts, or re-orthonormalised 6D"));
  v.push_back(choice("coverage", s10, {"gt2gen", "gen2gt"},
                     "headline coverage direction: GT windows found in the output (GANimator), or the reverse"));
  v.push_back(choice("l2_joints", s10, {"blend_code", "anatomical"},
                     "L2 velocity/acceleration joints: the blending code's (forearms, toe ends) or hands, toe bases"));
  v.push_back(integer("eval_samples", s10, 200, 1, 1000000, "generated samples per metric"));
  v.push_back(integer("eval_seed", s10, 0, 0, kInf, "seed of the evaluation samples"));

  // §11
  v.push_back(choice("tf32", s11, {"off", "on"}, "allow TF32 tensor-core math on the GPU (FP32 otherwise)"));
  return v;
}

const std::map<std::string, size_t>& spec_index() {
  static const std::map<std::string, size_t> m = [] {
    std::map<std::string, size_t> r;
    const auto& specs = option_specs();
    for (size_t i = 0; i < specs.size(); ++i) r[specs[i].name] = i;
    return r;
  }();
  return m;
}

std::vector<std::string> all_names() {
  std::vector<std::string> n;
  for (const auto& s : option_specs()) n.push_back(s.name);
  return n;
}

[[noreturn]] void unknown_option(const std::string& name) {
  std::string near = nearest_name(name, all_names());
  if (!near.empty()) SB_FAIL("[options] unknown option '{}' (did you mean '{}'? see skelblend options)", name, near);
  SB_FAIL("[options] unknown option '{}' (see skelblend options)", name);
}

std::string bound_text(const char* what, const OptionSpec& s) {
  const bool lo = std::isfinite(s.min), hi = std::isfinite(s.max);
  const std::string a = what;
  if (lo && hi)
    return fmt::format("{} in {}{}, {}{}", a, s.min_open ? "(" : "[", format_real(s.min), format_real(s.max),
                       s.max_open ? ")" : "]");
  if (lo) return fmt::format("{} {} {}", a, s.min_open ? ">" : ">=", format_real(s.min));
  if (hi) return fmt::format("{} {} {}", a, s.max_open ? "<" : "<=", format_real(s.max));
  return a;
}

bool in_range(const OptionSpec& s, double v) {
  if (s.min_open ? !(v > s.min) : !(v >= s.min)) return false;
  if (s.max_open ? !(v < s.max) : !(v <= s.max)) return false;
  return true;
}

bool is_choice(const OptionSpec& s, const std::string& v) {
  return std::find(s.choices.begin(), s.choices.end(), v) != s.choices.end();
}

// The canonical text of `value` for `s`, or an error "[options] name=value: expected <allowed>".
std::string canonical(const OptionSpec& s, const std::string& raw) {
  const std::string value = trim(raw);
  auto fail = [&](const std::string& extra = std::string()) -> std::string {
    std::vector<std::string> candidates = s.choices;
    candidates.insert(candidates.end(), s.names.begin(), s.names.end());
    std::string near = value.empty() ? std::string() : nearest_name(value, candidates);
    SB_FAIL("[options] {}={}: expected {}{}{}", s.name, raw, allowed_text(s), extra,
            near.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", near));
  };
  switch (s.kind) {
    case OptionKind::Choice:
      if (is_choice(s, value)) return value;
      return fail();
    case OptionKind::ChoiceOrName:
      if (is_choice(s, value) || std::find(s.names.begin(), s.names.end(), value) != s.names.end()) return value;
      return fail();
    case OptionKind::Bool:
      if (value == "true" || value == "false") return value;
      return fail();
    case OptionKind::Int:
    case OptionKind::ChoiceOrInt: {
      if (s.kind == OptionKind::ChoiceOrInt && is_choice(s, value)) return value;
      int64_t i = 0;
      if (!parse_int(value, &i) || !in_range(s, static_cast<double>(i))) return fail();
      return std::to_string(i);
    }
    case OptionKind::Real:
    case OptionKind::ChoiceOrReal: {
      if (s.kind == OptionKind::ChoiceOrReal && is_choice(s, value)) return value;
      double d = 0;
      if (!parse_real(value, &d) || !in_range(s, d)) return fail();
      return format_real(d);
    }
    case OptionKind::List: {
      if (value.empty()) return value;
      std::vector<std::string> items = split_commas(value);
      std::set<std::string> seen;
      for (const auto& it : items) {
        if (it.empty()) return fail(" (an empty name)");
        if (it.find_first_of(" \t") != std::string::npos) return fail(fmt::format(" ('{}' has a space)", it));
        if (!seen.insert(it).second) return fail(fmt::format(" ('{}' twice)", it));
      }
      return join(items, ",");
    }
    case OptionKind::ChoiceOrList: {
      if (is_choice(s, value)) return value;
      std::string body = value;
      if (body.size() >= 2 && body.front() == '[' && body.back() == ']') body = trim(body.substr(1, body.size() - 2));
      if (body.empty()) return fail();
      std::vector<int64_t> nums;
      for (const auto& it : split_commas(body)) {
        int64_t i = 0;
        if (!parse_int(it, &i) || !in_range(s, static_cast<double>(i))) return fail();
        nums.push_back(i);
      }
      std::sort(nums.begin(), nums.end());
      for (size_t i = 1; i < nums.size(); ++i)
        if (nums[i] == nums[i - 1]) return fail(fmt::format(" (stage {} twice)", nums[i]));
      std::vector<std::string> parts;
      for (int64_t n : nums) parts.push_back(std::to_string(n));
      return join(parts, ",");
    }
  }
  return fail();
}

size_t edit_distance(const std::string& a, const std::string& b) {
  // Optimal-string-alignment distance: a swapped pair of letters ("cnod") counts as one edit.
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<size_t>> d(n + 1, std::vector<size_t>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j) {
      size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

std::string fold(const std::string& s) {
  std::string r = s;
  for (char& c : r) {
    if (c == '-') c = '_';
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return r;
}

}  // namespace

// ---- public helpers -------------------------------------------------------------------------------

const std::vector<OptionSpec>& option_specs() {
  static const std::vector<OptionSpec> specs = build_specs();
  return specs;
}

const OptionSpec& option_spec(const std::string& name) {
  auto it = spec_index().find(name);
  if (it == spec_index().end()) unknown_option(name);
  return option_specs()[it->second];
}

std::string allowed_text(const OptionSpec& s) {
  switch (s.kind) {
    case OptionKind::Choice: return join(s.choices, " | ");
    case OptionKind::Bool: return "true | false";
    case OptionKind::Int: return bound_text("an integer", s);
    case OptionKind::Real: return bound_text("a number", s);
    case OptionKind::List: return "comma-separated names, or empty";
    case OptionKind::ChoiceOrReal: return join(s.choices, " | ") + " | " + bound_text("a number", s);
    case OptionKind::ChoiceOrInt: return join(s.choices, " | ") + " | " + bound_text("an integer", s);
    case OptionKind::ChoiceOrList:
      return join(s.choices, " | ") + " | " + bound_text("comma-separated stage numbers", s);
    case OptionKind::ChoiceOrName: {
      std::vector<std::string> all = s.choices;
      all.insert(all.end(), s.names.begin(), s.names.end());
      return join(all, " | ");
    }
  }
  return "";
}

const std::vector<std::string>& preset_names() {
  static const std::vector<std::string> names = {"paper", "quick", "ganimator"};
  return names;
}

const std::vector<std::pair<std::string, std::string>>& preset_overrides(const std::string& preset) {
  // SPEC §8: paper is the defaults (15000 iterations per group is the default of `iterations`).
  static const std::map<std::string, std::vector<std::pair<std::string, std::string>>> table = {
      {"paper", {}},
      {"quick", {{"iterations", "300"}}},
      {"ganimator",
       {{"iterations", "15000"},
        {"noise", "broadcast"},
        {"critic", "ganimator"},
        {"gp_alpha", "per_step"},
        {"cond_stages", "none"},
        {"batching", "sequential_steps"}}},
  };
  auto it = table.find(preset);
  if (it == table.end()) {
    std::string near = nearest_name(preset, preset_names());
    SB_FAIL("[options] unknown preset '{}': expected {}{}", preset, join(preset_names(), " | "),
            near.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", near));
  }
  return it->second;
}

std::string nearest_name(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string w = fold(word);
  if (w.empty()) return "";
  std::string best;
  size_t best_d = std::numeric_limits<size_t>::max();
  for (const auto& c : candidates) {
    size_t d = edit_distance(w, fold(c));
    if (d < best_d) best_d = d, best = c;
  }
  const size_t limit = std::max<size_t>(1, std::min<size_t>(3, w.size() / 3));
  if (best_d <= limit) return best;
  // An abbreviation or fragment of a long name ("iters" for iterations, "threshold" for contact_threshold):
  // the word's letters appear in order in the name; the closest such name by edit distance wins.
  if (w.size() < 3) return "";
  best.clear();
  best_d = std::numeric_limits<size_t>::max();
  for (const auto& c : candidates) {
    const std::string f = fold(c);
    size_t k = 0;
    for (size_t i = 0; i < f.size() && k < w.size(); ++i) k += f[i] == w[k];
    if (k < w.size()) continue;
    const size_t d = edit_distance(w, f);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

// ---- Options --------------------------------------------------------------------------------------

Options::Options() {
  for (const auto& s : option_specs()) values_.push_back(s.default_value);
}

Options Options::preset(const std::string& name) {
  const auto& over = preset_overrides(name);  // checks the name
  Options o;
  o.preset_ = name;
  for (const auto& [k, v] : over) o.set(k, v);
  return o;
}

size_t Options::index(const std::string& name) const {
  auto it = spec_index().find(name);
  if (it == spec_index().end()) unknown_option(name);
  return it->second;
}

void Options::set(const std::string& name, const std::string& value) {
  const size_t i = index(name);
  values_[i] = canonical(option_specs()[i], value);
}

void Options::assign(const std::string& a) {
  const auto eq = a.find('=');
  SB_CHECK(eq != std::string::npos && !trim(a.substr(0, eq)).empty(), "[options] --set expects name=value, got '{}'",
           a);
  set(trim(a.substr(0, eq)), a.substr(eq + 1));
}

const std::string& Options::str(const std::string& name) const { return values_[index(name)]; }

bool Options::is(const std::string& name, const std::string& value) const {
  const size_t i = index(name);
  const OptionSpec& s = option_specs()[i];
  SB_CHECK(is_choice(s, value) || std::find(s.names.begin(), s.names.end(), value) != s.names.end() ||
               (s.kind == OptionKind::Bool && (value == "true" || value == "false")),
           "[options] is({}, '{}'): '{}' is not one of {}", name, value, value, allowed_text(s));
  return values_[i] == value;
}

int64_t Options::i64(const std::string& name) const {
  const size_t i = index(name);
  const OptionSpec& s = option_specs()[i];
  SB_CHECK(s.kind == OptionKind::Int || s.kind == OptionKind::ChoiceOrInt, "[options] {} is not an integer option",
           name);
  int64_t v = 0;
  SB_CHECK(parse_int(values_[i], &v), "[options] {} is '{}', not an integer", name, values_[i]);
  return v;
}

double Options::f64(const std::string& name) const {
  const size_t i = index(name);
  const OptionSpec& s = option_specs()[i];
  SB_CHECK(s.kind == OptionKind::Real || s.kind == OptionKind::ChoiceOrReal || s.kind == OptionKind::Int,
           "[options] {} is not a numeric option", name);
  double v = 0;
  SB_CHECK(parse_real(values_[i], &v), "[options] {} is '{}', not a number", name, values_[i]);
  return v;
}

bool Options::flag(const std::string& name) const {
  const size_t i = index(name);
  const OptionSpec& s = option_specs()[i];
  if (s.kind == OptionKind::Bool) return values_[i] == "true";
  SB_CHECK(s.kind == OptionKind::Choice && s.choices.size() == 2 && is_choice(s, "on") && is_choice(s, "off"),
           "[options] {} is not a true/false or on/off option", name);
  return values_[i] == "on";
}

std::vector<int64_t> Options::int_list(const std::string& name) const {
  const size_t i = index(name);
  SB_CHECK(option_specs()[i].kind == OptionKind::ChoiceOrList, "[options] {} is not a list option", name);
  SB_CHECK(!is_choice(option_specs()[i], values_[i]), "[options] {} is '{}', not a list", name, values_[i]);
  std::vector<int64_t> out;
  for (const auto& p : split_commas(values_[i])) {
    int64_t v = 0;
    parse_int(p, &v);  // canonical text: always parses
    out.push_back(v);
  }
  return out;
}

std::vector<std::string> Options::name_list(const std::string& name) const {
  const size_t i = index(name);
  SB_CHECK(option_specs()[i].kind == OptionKind::List, "[options] {} is not a name-list option", name);
  if (values_[i].empty()) return {};
  return split_commas(values_[i]);
}

std::vector<int64_t> Options::conditioned_stages(int64_t S) const {
  SB_CHECK(S >= 1, "[options] conditioned_stages needs S >= 1, got {}", S);
  const std::string& v = str("cond_stages");
  std::vector<int64_t> out;
  if (v == "none") return out;
  if (v == "all" || v == "group1") {
    const int64_t last = v == "all" ? S : std::min<int64_t>(S, i64("group_size"));
    for (int64_t s = 1; s <= last; ++s) out.push_back(s);
    return out;
  }
  out = int_list("cond_stages");
  for (int64_t s : out)
    SB_CHECK(s <= S, "[options] cond_stages={}: stage {} does not exist (this model has {} stages)", v, s, S);
  return out;
}

std::string Options::id_encoding_for(int64_t K) const {
  const std::string& v = str("id_encoding");
  if (v != "auto") return v;
  return K <= 2 ? "scalar" : "onehot";
}

std::vector<std::pair<std::string, std::string>> Options::items() const {
  std::vector<std::pair<std::string, std::string>> out;
  const auto& specs = option_specs();
  for (size_t i = 0; i < specs.size(); ++i) out.emplace_back(specs[i].name, values_[i]);
  return out;
}

std::vector<std::pair<std::string, std::string>> Options::overrides() const {
  const Options base = preset(preset_);
  std::vector<std::pair<std::string, std::string>> out;
  const auto& specs = option_specs();
  for (size_t i = 0; i < specs.size(); ++i)
    if (values_[i] != base.values_[i]) out.emplace_back(specs[i].name, values_[i]);
  return out;
}

json::Value Options::to_json_value() const {
  json::Value obj = json::Value::object();
  obj.set("preset", preset_);
  const auto& specs = option_specs();
  for (size_t i = 0; i < specs.size(); ++i) {
    const OptionSpec& s = specs[i];
    const std::string& v = values_[i];
    const bool choice_value = is_choice(s, v);
    switch (s.kind) {
      case OptionKind::Bool: obj.set(s.name, json::Value(v == "true")); break;
      case OptionKind::Int: obj.set(s.name, json::Value(i64(s.name))); break;
      case OptionKind::ChoiceOrInt:
        obj.set(s.name, choice_value ? json::Value(v) : json::Value(i64(s.name)));
        break;
      // Numbers are written as their canonical text ("0.0001", not the writer's "1e-04"): parsing that
      // text gives a number value that keeps it, so the file shows what `skelblend options` shows.
      case OptionKind::Real: obj.set(s.name, json::parse(v)); break;
      case OptionKind::ChoiceOrReal: obj.set(s.name, choice_value ? json::Value(v) : json::parse(v)); break;
      case OptionKind::List: {
        json::Value arr = json::Value::array();
        for (const auto& n : name_list(s.name)) arr.push(json::Value(n));
        obj.set(s.name, arr);
        break;
      }
      case OptionKind::ChoiceOrList: {
        if (choice_value) {
          obj.set(s.name, json::Value(v));
          break;
        }
        json::Value arr = json::Value::array();
        for (int64_t n : int_list(s.name)) arr.push(json::Value(n));
        obj.set(s.name, arr);
        break;
      }
      case OptionKind::Choice:
      case OptionKind::ChoiceOrName: obj.set(s.name, json::Value(v)); break;
    }
  }
  return obj;
}

std::string Options::to_json(int indent) const { return json::dump(to_json_value(), indent); }

Options Options::from_json_value(const json::Value& v, bool missing_ok) {
  SB_CHECK(v.is_object(), "[options] {}: options must be a JSON object, got {}", v.where(), json::type_name(v.type()));
  std::string preset_name = "paper";
  if (const json::Value* p = v.find("preset")) {
    SB_CHECK(p->is_string(), "[options] {}: 'preset' must be a string", p->where());
    try {
      preset_overrides(p->as_string());
    } catch (const sb::Error& e) {
      SB_FAIL("[options] {}: {}", p->where(), e.message().substr(std::string("[options] ").size()));
    }
    preset_name = p->as_string();
  } else {
    SB_CHECK(missing_ok, "[options] {}: the options lack 'preset'", v.where());
  }
  Options o = preset(preset_name);
  std::vector<bool> given(option_specs().size(), false);
  for (const auto& [key, val] : v.as_object()) {
    if (key == "preset") continue;
    auto it = spec_index().find(key);
    if (it == spec_index().end()) {
      std::string near = nearest_name(key, all_names());
      SB_FAIL("[options] {}: unknown option '{}'{}", val.where(), key,
              near.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", near));
    }
    const OptionSpec& s = option_specs()[it->second];
    // JSON value -> the text set() validates; the type must fit the option.
    std::string text;
    bool ok = true;
    switch (val.type()) {
      case json::Type::string: text = val.as_string(); break;
      case json::Type::boolean:
        ok = s.kind == OptionKind::Bool;
        text = val.as_bool() ? "true" : "false";
        break;
      case json::Type::number:
        ok = s.kind == OptionKind::Int || s.kind == OptionKind::Real || s.kind == OptionKind::ChoiceOrInt ||
             s.kind == OptionKind::ChoiceOrReal;
        text = val.number_text();
        break;
      case json::Type::array: {
        ok = s.kind == OptionKind::List || s.kind == OptionKind::ChoiceOrList;
        std::vector<std::string> parts;
        for (const auto& e : val.as_array()) {
          if (s.kind == OptionKind::List && e.is_string() && e.as_string().find(',') == std::string::npos &&
              !e.as_string().empty())
            parts.push_back(e.as_string());
          else if (s.kind == OptionKind::ChoiceOrList && e.is_integer())
            parts.push_back(e.number_text());
          else
            ok = false;
        }
        ok = ok && (s.kind == OptionKind::List || !parts.empty());
        text = join(parts, ",");
        break;
      }
      default: ok = false;
    }
    SB_CHECK(ok, "[options] {}: {} is {} in the JSON; expected {}", val.where(), key, json::type_name(val.type()),
             allowed_text(s));
    try {
      o.set(key, text);
    } catch (const sb::Error& e) {
      SB_FAIL("[options] {}: {}", val.where(), e.message().substr(std::string("[options] ").size()));
    }
    given[it->second] = true;
  }
  if (!missing_ok)
    for (size_t i = 0; i < given.size(); ++i)
      SB_CHECK(given[i], "[options] {}: the options lack '{}'", v.where(), option_specs()[i].name);
  return o;
}

Options Options::from_json(const std::string& text, bool missing_ok) {
  return from_json_value(json::parse(text), missing_ok);
}

}  // namespace sb::model
