// Options text -> typed Settings (model/config/settings.h), generated from the table (model/config/option_list.h): each
// field takes the value its choice text maps to there, or, for the numeric and list parts, its canonical
// text parsed. Options hold their values in the table's order, so the conversion walks them by position:
// no lookup by name. Checked by tests/model/test_settings.cpp.
#include "model/config/settings.h"

#include <algorithm>
#include <initializer_list>
#include <type_traits>
#include <utility>

#include "base/check.h"
#include "model/config/option_values.h"

namespace sb::model {

namespace {

using option_text::parse_int;
using option_text::parse_real;
using option_text::split_commas;

template <class T>
using Choices = std::initializer_list<std::pair<const char*, T>>;

// The parts of a value that are not one of its choices, from canonical text (validated: always parses).
void parse_other(const std::string& t, bool* out) { *out = t == "true"; }
template <class T>
std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool> && !std::is_same_v<T, char>> parse_other(
    const std::string& t, T* out) {
  int64_t v = 0;
  parse_int(t, &v);
  *out = static_cast<T>(v);
}
void parse_other(const std::string& t, double* out) { parse_real(t, out); }
void parse_other(const std::string& t, std::string* out) { *out = t; }
void parse_other(const std::string& t, std::vector<std::string>* out) {
  *out = t.empty() ? std::vector<std::string>() : split_commas(t);
}
void parse_other(const std::string& t, std::optional<double>* out) { parse_real(t, &out->emplace()); }
void parse_other(const std::string& t, std::optional<int>* out) {
  int64_t v = 0;
  parse_int(t, &v);
  *out = static_cast<int>(v);
}
void parse_other(const std::string& t, StageSelection* out) {
  std::vector<int64_t> list;
  for (const auto& p : split_commas(t)) parse_int(p, &list.emplace_back());
  *out = StageSelection(CondStages::list, std::move(list));
}
// A pure choice has no other part: text that matches none of its choices has no meaning.
template <class T>
std::enable_if_t<std::is_enum_v<T> || std::is_same_v<T, char> || std::is_same_v<T, std::optional<FootFixMethod>>>
parse_other(const std::string& t, T*) {
  SB_FAIL("[options] '{}': no meaning for this value in model/config/option_list.h", t);
}

template <class T>
void convert(const std::string& text, Choices<T> choices, T* out) {
  for (const auto& [choice, value] : choices)
    if (text == choice) {
      *out = value;
      return;
    }
  parse_other(text, out);
}

constexpr size_t kOptionCount = 0
#define SB_OPTION(name, kind, Type, def, choices, range, help) +1
#include "model/config/option_list.h"
    ;

}  // namespace

Settings::Settings(const Options& o) {
  const std::vector<std::pair<std::string, std::string>> values = o.items();  // in the table's order
  SB_CHECK(values.size() == kOptionCount, "[options] {} option values for {} options", values.size(), kOptionCount);
  size_t i = 0;
#define SB_OPTION(name, kind, Type, def, choices, range, help) \
  convert<Type>(values[i++].second, {SB_UNPAREN choices}, &name);
#define SB_UNPAREN(...) __VA_ARGS__
#include "model/config/option_list.h"
#undef SB_UNPAREN
}

bool Settings::operator==(const Settings& o) const {
  bool same = true;
#define SB_OPTION(name, kind, Type, def, choices, range, help) same = same && name == o.name;
#include "model/config/option_list.h"
  return same;
}

std::vector<int64_t> Settings::conditioned_stages(int64_t S) const {
  SB_CHECK(S >= 1, "[options] conditioned_stages needs S >= 1, got {}", S);
  std::vector<int64_t> out;
  switch (cond_stages.kind) {
    case CondStages::none:
      return out;
    case CondStages::all:
    case CondStages::group1: {
      const int64_t last = cond_stages.kind == CondStages::all ? S : std::min<int64_t>(S, group_size);
      for (int64_t s = 1; s <= last; ++s) out.push_back(s);
      return out;
    }
    case CondStages::list:
      break;
  }
  for (int64_t s : cond_stages.list)
    SB_CHECK(s <= S, "[options] cond_stages={}: stage {} does not exist (this model has {} stages)",
             fmt::join(cond_stages.list, ","), s, S);
  return cond_stages.list;
}

IdEncoding Settings::id_encoding_for(int64_t K) const {
  if (id_encoding != IdEncoding::automatic) return id_encoding;
  return K <= 2 ? IdEncoding::scalar : IdEncoding::onehot;
}

TopologyOptions Settings::topology() const {
  TopologyOptions t;
  t.neighbour_dist = neighbour_dist;
  t.enforce_contact = enforce_contact;
  return t;
}

FootFixOptions Settings::foot_fix_options() const {
  FootFixOptions f;
  if (foot_fix) f.method = *foot_fix;
  f.root_glide = foot_fix_glide;
  f.gate = foot_fix_gate;
  f.enter = foot_fix_enter;
  f.max_drift = foot_fix_max_drift;
  f.min_run = foot_fix_min_run;
  f.max_window = foot_fix_max_window;
  f.iterations = foot_fix_iters;
  f.lr = foot_fix_lr;
  f.window = foot_fix_window;
  return f;
}

}  // namespace sb::model
