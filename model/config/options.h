// The text layer of the options: OptionSpec, each option of the table (model/config/option_list.h, the one place
// an option's default and allowed values are written) as text, its section, default, allowed values and a
// one-line meaning; the presets of SPEC §8; and Options, the validated, canonical set of values a run uses
// and records in its model file. Values are kept as canonical strings so that what is printed, stored and
// compared is exactly what was validated; the model reads them converted once into enums and numbers
// (model/config/settings.h). The specs and presets are built in model/config/options_table.cpp, value text and
// suggestions model/config/option_values.cpp, the JSON form model/config/options_json.cpp, docs/options.md
// model/config/options_doc.cpp. Checked by tests/model/test_options.cpp; `skelblend options`
// (tools/cmd_options.cpp) prints the table.
#pragma once
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "io/json.h"

namespace sb::model {

enum class OptionKind {
  Choice,        // one of `choices`
  Int,           // integer in [min, max]
  Real,          // finite number in [min, max] (bounds open when min_open / max_open)
  Bool,          // true | false
  List,          // comma-separated names (joint names); empty = none given
  ChoiceOrReal,  // one of `choices` or a number (unit_scale = auto | ganimator | <factor>)
  ChoiceOrInt,   // one of `choices` or an integer (skeleton_from = dominant | <k>)
  ChoiceOrList,  // one of `choices` or a list of integers (cond_stages = group1 | all | none | 1,3,5)
  ChoiceOrName,  // one of `choices` or one of `names()` (skeleton_family = auto | generic | <family>)
};

// The sections of the table, in SPEC order (motion = §2, ..., inference = §9, ...).
enum class OptionSection {
#define SB_SECTION(id, title) id,
#include "model/config/option_list.h"
};

struct OptionSpec {
  std::string name;
  OptionSection section_id = OptionSection::motion;
  std::string section;        // its title: "§2 motion", ...
  std::string default_value;  // canonical form
  std::string help;           // one line
  OptionKind kind = OptionKind::Choice;
  std::vector<std::string> choices;  // Choice*: the choice texts, in the order they are listed
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;  // (0, 1] style bounds for reals
  // ChoiceOrName: the names besides `choices` (the skeleton families, taken from io so they cannot drift).
  std::vector<std::string> names;
};

// All options, in SPEC order (grouped by section).
const std::vector<OptionSpec>& option_specs();
// The spec of one option; unknown names throw "[options] unknown option 'x' (did you mean 'y'? ...)".
const OptionSpec& option_spec(const std::string& name);
// "spade | film", "an integer in [1, 20]", "auto | ganimator | a number > 0": what error messages and
// `skelblend options` show.
std::string allowed_text(const OptionSpec& spec);
// Preset names, in the order they are listed (paper first: the default).
const std::vector<std::string>& preset_names();
// The values a preset sets on top of the defaults (SPEC §8); unknown presets are an error listing them.
const std::vector<std::pair<std::string, std::string>>& preset_overrides(const std::string& preset);
// "the defaults", or what a preset sets: "iterations=300" (model/config/options_doc.cpp).
std::string preset_summary(const std::string& preset);
// The whole of docs/options.md: what `skelblend options --markdown` prints (model/config/options_doc.cpp).
std::string options_markdown();
// Closest candidate by edit distance (or containment), "" when nothing is close: for "did you mean".
std::string nearest_name(const std::string& word, const std::vector<std::string>& candidates);

class Options {
 public:
  Options();                                       // every default (= preset paper)
  static Options preset(const std::string& name);  // paper | quick | ganimator; unknown -> error listing them

  // Validates and canonicalises ("1e-4" -> "0.0001", "[1, 3]" -> "1,3"); errors name option and value.
  void set(const std::string& name, const std::string& value);
  // "name=value" as given to --set.
  void assign(const std::string& name_eq_value);

  // Canonical text of any option.
  const std::string& str(const std::string& name) const;
  // str(name) == value, where value must be one of the option's choices (a typo in code is an error).
  bool is(const std::string& name, const std::string& value) const;
  // Typed reads; asking for the wrong type (or a numeric read of a choice value) is an error.
  int64_t i64(const std::string& name) const;                         // Int, ChoiceOrInt holding a number
  double f64(const std::string& name) const;                          // Real, Int, ChoiceOrReal holding a number
  bool flag(const std::string& name) const;                           // Bool, or a Choice of on | off
  std::vector<int64_t> int_list(const std::string& name) const;       // ChoiceOrList holding a list
  std::vector<std::string> name_list(const std::string& name) const;  // List (empty when none)

  // All (name, value) pairs in spec order.
  std::vector<std::pair<std::string, std::string>> items() const;
  // Those that differ from the preset this set started from (what --set changed).
  std::vector<std::pair<std::string, std::string>> overrides() const;

  // The model-file / sidecar form: one flat object {"preset": "...", "<name>": value, ...} in spec order;
  // booleans, integers and numbers are JSON values of that type, lists are arrays, the rest strings.
  // from_json accepts exactly that (strings are also accepted for any option); unknown keys are errors
  // naming the key. Keys a file lacks take the recorded preset's value when missing_ok (files written
  // before an option existed), else they are errors. from_json(to_json()) == *this, bit for bit.
  io::json::Value to_json_value() const;
  std::string to_json(int indent = -1) const;
  static Options from_json_value(const io::json::Value& v, bool missing_ok = false);
  static Options from_json(const std::string& text, bool missing_ok = false);

  std::string preset_name() const { return preset_; }
  bool operator==(const Options& o) const { return preset_ == o.preset_ && values_ == o.values_; }
  bool operator!=(const Options& o) const { return !(*this == o); }

 private:
  size_t index(const std::string& name) const;
  std::string preset_ = "paper";
  std::vector<std::string> values_;  // canonical, indexed like option_specs()
};

}  // namespace sb::model
