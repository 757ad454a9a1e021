// Options (model/config/options.h): the validated, canonical option values of one run, looked up by name.
// The specs are model/config/options_table.cpp (built from the table, model/config/option_list.h), value text
// model/config/option_values.cpp, the JSON form model/config/options_json.cpp. Checked by tests/model/test_options.cpp.
#include "model/config/options.h"

#include <algorithm>
#include <map>

#include "base/check.h"
#include "model/config/option_values.h"

namespace sb::model {

using namespace option_text;

namespace {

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

}  // namespace

const OptionSpec& option_spec(const std::string& name) {
  auto it = spec_index().find(name);
  if (it == spec_index().end()) unknown_option(name);
  return option_specs()[it->second];
}

size_t option_text::find_option(const std::string& name) {
  auto it = spec_index().find(name);
  return it == spec_index().end() ? option_specs().size() : it->second;
}

std::vector<std::string> option_text::option_names() { return all_names(); }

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

}  // namespace sb::model
