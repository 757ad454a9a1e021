// The model-file / sidecar JSON form of Options (model/config/options.h): one flat object, preset first, typed
// values; reading is as strict as --set. Checked by tests/model/test_options.cpp.
#include <string>

#include "base/check.h"
#include "model/config/option_values.h"
#include "model/config/options.h"

namespace sb::model {

using namespace option_text;

io::json::Value Options::to_json_value() const {
  io::json::Value obj = io::json::Value::object();
  obj.set("preset", preset_);
  const auto& specs = option_specs();
  for (size_t i = 0; i < specs.size(); ++i) {
    const OptionSpec& s = specs[i];
    const std::string& v = values_[i];
    const bool choice_value = is_choice(s, v);
    switch (s.kind) {
      case OptionKind::Bool:
        obj.set(s.name, io::json::Value(v == "true"));
        break;
      case OptionKind::Int:
        obj.set(s.name, io::json::Value(i64(s.name)));
        break;
      case OptionKind::ChoiceOrInt:
        obj.set(s.name, choice_value ? io::json::Value(v) : io::json::Value(i64(s.name)));
        break;
      // Numbers are written as their canonical text ("0.0001", not the writer's "1e-04"): parsing that
      // text gives a number value that keeps it, so the file shows what `skelblend options` shows.
      case OptionKind::Real:
        obj.set(s.name, io::json::parse(v));
        break;
      case OptionKind::ChoiceOrReal:
        obj.set(s.name, choice_value ? io::json::Value(v) : io::json::parse(v));
        break;
      case OptionKind::List: {
        io::json::Value arr = io::json::Value::array();
        for (const auto& n : name_list(s.name)) arr.push(io::json::Value(n));
        obj.set(s.name, arr);
        break;
      }
      case OptionKind::ChoiceOrList: {
        if (choice_value) {
          obj.set(s.name, io::json::Value(v));
          break;
        }
        io::json::Value arr = io::json::Value::array();
        for (int64_t n : int_list(s.name)) arr.push(io::json::Value(n));
        obj.set(s.name, arr);
        break;
      }
      case OptionKind::Choice:
      case OptionKind::ChoiceOrName:
        obj.set(s.name, io::json::Value(v));
        break;
    }
  }
  return obj;
}

std::string Options::to_json(int indent) const { return io::json::dump(to_json_value(), indent); }

Options Options::from_json_value(const io::json::Value& v, bool missing_ok) {
  SB_CHECK(v.is_object(), "[options] {}: options must be a JSON object, got {}", v.where(),
           io::json::type_name(v.type()));
  std::string preset_name = "paper";
  if (const io::json::Value* p = v.find("preset")) {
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
    const size_t index = find_option(key);
    if (index == option_specs().size()) {
      std::string near = nearest_name(key, option_names());
      SB_FAIL("[options] {}: unknown option '{}'{}", val.where(), key,
              near.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", near));
    }
    const OptionSpec& s = option_specs()[index];
    // JSON value -> the text set() validates; the type must fit the option.
    std::string text;
    bool ok = true;
    switch (val.type()) {
      case io::json::Type::string:
        text = val.as_string();
        break;
      case io::json::Type::boolean:
        ok = s.kind == OptionKind::Bool;
        text = val.as_bool() ? "true" : "false";
        break;
      case io::json::Type::number:
        ok = s.kind == OptionKind::Int || s.kind == OptionKind::Real || s.kind == OptionKind::ChoiceOrInt ||
             s.kind == OptionKind::ChoiceOrReal;
        text = val.number_text();
        break;
      case io::json::Type::array: {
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
      default:
        ok = false;
    }
    SB_CHECK(ok, "[options] {}: {} is {} in the JSON; expected {}", val.where(), key, io::json::type_name(val.type()),
             allowed_text(s));
    try {
      o.set(key, text);
    } catch (const sb::Error& e) {
      SB_FAIL("[options] {}: {}", val.where(), e.message().substr(std::string("[options] ").size()));
    }
    given[index] = true;
  }
  if (!missing_ok)
    for (size_t i = 0; i < given.size(); ++i)
      SB_CHECK(given[i], "[options] {}: the options lack '{}'", v.where(), option_specs()[i].name);
  return o;
}

Options Options::from_json(const std::string& text, bool missing_ok) {
  return from_json_value(io::json::parse(text), missing_ok);
}

}  // namespace sb::model
