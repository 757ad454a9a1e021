// The text layer of the option table (model/config/options.h), generated from model/config/option_list.h: each option's
// spec (name, section, kind, default as canonical text, choice texts, bounds, help) and the presets. The
// default text is derived from the typed default the table gives the Settings field, so the two cannot
// differ. Checked by tests/model/test_options.cpp and tests/model/test_settings.cpp.
#include <initializer_list>
#include <limits>
#include <optional>
#include <type_traits>
#include <utility>

#include "base/check.h"
#include "io/limits.h"
#include "io/skeleton_family.h"
#include "model/config/option_values.h"
#include "model/config/options.h"
#include "model/config/settings.h"

namespace sb::model {

namespace {

using namespace option_text;

template <class T>
using Choices = std::initializer_list<std::pair<const char*, T>>;

// The numeric part's bounds: (min, max, min_open, max_open), any tail left off.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;
};

// The canonical text of a default that is none of the option's choices.
std::string text_of(bool v) { return v ? "true" : "false"; }
template <class T>
std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool> && !std::is_same_v<T, char>, std::string> text_of(
    T v) {
  return std::to_string(v);
}
std::string text_of(double v) { return format_real(v); }
std::string text_of(const std::vector<std::string>& v) { return join(v, ","); }
std::string text_of(const std::string& v) { return v; }
std::string text_of(const std::optional<double>& v) {
  SB_CHECK(v.has_value(),
           "[options] model/config/option_list.h: an empty default that is none of its option's choices");
  return format_real(*v);
}
std::string text_of(const std::optional<int>& v) {
  SB_CHECK(v.has_value(),
           "[options] model/config/option_list.h: an empty default that is none of its option's choices");
  return std::to_string(*v);
}
// Anything else must be a choice (a typed default that no choice maps to has no text).
template <class T>
std::enable_if_t<!std::is_arithmetic_v<T> || std::is_same_v<T, char>, std::string> text_of(const T&) {
  SB_FAIL("[options] model/config/option_list.h: a default that is none of its option's choices");
}

template <class T>
OptionSpec make_spec(const char* name, OptionSection section_id, const char* section, OptionKind kind, const T& def,
                     Choices<T> choices, Range range, const char* help) {
  OptionSpec s;
  s.name = name;
  s.section_id = section_id;
  s.section = section;
  s.kind = kind;
  s.help = help;
  std::optional<std::string> def_text;
  for (const auto& [text, value] : choices) {
    s.choices.push_back(text);
    if (!def_text && value == def) def_text = text;
  }
  s.default_value = def_text ? *def_text : text_of(def);
  s.min = range.min;
  s.max = range.max;
  s.min_open = range.min_open;
  s.max_open = range.max_open;
  if (kind == OptionKind::ChoiceOrName)
    for (const auto& f : io::families()) s.names.push_back(f.name);
  return s;
}

std::vector<OptionSpec> build_specs() {
  std::vector<OptionSpec> v;
  OptionSection section_id = OptionSection::motion;
  const char* section = "";
#define SB_UNPAREN(...) __VA_ARGS__
#define SB_SECTION(id, title)     \
  section_id = OptionSection::id; \
  section = title;
#define SB_OPTION(name, kind, Type, def, choices, range, help)                                         \
  v.push_back(make_spec<Type>(#name, section_id, section, OptionKind::kind, def, {SB_UNPAREN choices}, \
                              Range{SB_UNPAREN range}, help));
#include "model/config/option_list.h"
#undef SB_UNPAREN
  return v;
}

using PresetTable = std::vector<std::pair<std::string, std::vector<std::pair<std::string, std::string>>>>;

PresetTable build_presets() {
  PresetTable t;
#define SB_PRESET(name) t.emplace_back(#name, std::vector<std::pair<std::string, std::string>>());
#define SB_PRESET_SETS(option, value) t.back().second.emplace_back(#option, value);
#include "model/config/option_list.h"
  return t;
}

const PresetTable& presets() {
  static const PresetTable t = build_presets();
  return t;
}

}  // namespace

const std::vector<OptionSpec>& option_specs() {
  static const std::vector<OptionSpec> specs = build_specs();
  return specs;
}

const std::vector<std::string>& preset_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& p : presets()) n.push_back(p.first);
    return n;
  }();
  return names;
}

const std::vector<std::pair<std::string, std::string>>& preset_overrides(const std::string& preset) {
  for (const auto& p : presets())
    if (p.first == preset) return p.second;
  std::string near = nearest_name(preset, preset_names());
  SB_FAIL("[options] unknown preset '{}': expected {}{}", preset, join(preset_names(), " | "),
          near.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", near));
}

}  // namespace sb::model
