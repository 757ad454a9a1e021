// `skelblend options [NAME...] [--preset NAME] [--set name=value]... [--json | --markdown]`: every option of
// SPEC.md (model/config/options.h) grouped by SPEC section with its value, default, allowed values and meaning,
// plus the presets. --set here only validates and shows the result, so a user can check a --set before a
// long training run. --markdown prints docs/options.md (model/config/options_doc.cpp; regenerate it with this verb).
// Checked by tests/model/test_options.cpp (the registry) and by running the verb.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "model/config/options.h"
#include "tools/cli.h"

namespace {

using sb::model::OptionKind;
using sb::model::Options;
using sb::model::OptionSpec;
namespace json = sb::io::json;

const char* kHelp =
    "usage: skelblend options [NAME...] [--preset paper|quick|ganimator] [--set name=value]... [--json | --markdown]\n"
    "\n"
    "Prints every training/inference option (SPEC.md names), grouped by SPEC section: its value, its default,\n"
    "the allowed values and what it means; then the presets. Any of them can be given to train as\n"
    "--set name=value (repeatable); the values used are recorded in the model file.\n"
    "\n"
    "  NAME...          show only these options\n"
    "  --preset NAME    show the values of that preset (default: paper)\n"
    "  --set name=value apply an assignment first (validated exactly as train does)\n"
    "  --json           machine-readable output\n"
    "  --markdown       the whole of docs/options.md (generated from the option table)\n";

std::string shown(const std::string& v) { return v.empty() ? "(none)" : v; }

const char* kind_name(OptionKind k) {
  switch (k) {
    case OptionKind::Choice:
      return "choice";
    case OptionKind::Int:
      return "int";
    case OptionKind::Real:
      return "real";
    case OptionKind::Bool:
      return "bool";
    case OptionKind::List:
      return "list";
    case OptionKind::ChoiceOrReal:
      return "choice_or_real";
    case OptionKind::ChoiceOrInt:
      return "choice_or_int";
    case OptionKind::ChoiceOrList:
      return "choice_or_list";
    case OptionKind::ChoiceOrName:
      return "choice_or_name";
  }
  return "?";
}

void print_text(const Options& o, const std::vector<const OptionSpec*>& specs, bool all) {
  std::printf("skelblend options (preset %s; set any with --set name=value)\n", o.preset_name().c_str());
  const Options base = Options::preset(o.preset_name());
  std::string section;
  for (const OptionSpec* s : specs) {
    if (s->section != section) {
      section = s->section;
      std::printf("\n%s\n", section.c_str());
    }
    const std::string& v = o.str(s->name);
    // Where a value comes from when it is not the default: said after the meaning, so columns stay aligned.
    std::string note;
    if (v != base.str(s->name))
      note = fmt::format("  [--set; preset {}: {}]", o.preset_name(), shown(base.str(s->name)));
    else if (v != s->default_value)
      note = fmt::format("  [preset {}; default {}]", o.preset_name(), shown(s->default_value));
    std::string lhs = fmt::format("  {} = {}", s->name, shown(v));
    std::printf("%-40s %s\n", lhs.c_str(), sb::model::allowed_text(*s).c_str());
    std::printf("      %s%s\n", s->help.c_str(), note.c_str());
  }
  if (!all) return;
  std::printf("\npresets (--preset NAME, SPEC §8)\n");
  for (const auto& p : sb::model::preset_names())
    std::printf("  %-10s %s\n", p.c_str(), sb::model::preset_summary(p).c_str());
}

void print_json(const Options& o, const std::vector<const OptionSpec*>& specs) {
  json::Value doc = json::Value::object();
  doc.set("preset", o.preset_name());
  json::Value arr = json::Value::array();
  for (const OptionSpec* s : specs) {
    json::Value e = json::Value::object();
    e.set("name", s->name);
    e.set("section", s->section);
    e.set("kind", kind_name(s->kind));
    e.set("value", o.str(s->name));
    e.set("default", s->default_value);
    e.set("allowed", sb::model::allowed_text(*s));
    if (!s->choices.empty() || !s->names.empty()) {
      json::Value c = json::Value::array();
      for (const auto& x : s->choices) c.push(x);
      for (const auto& x : s->names) c.push(x);
      e.set("choices", c);
    }
    if (std::isfinite(s->min)) e.set("min", s->min);
    if (s->min_open) e.set("min_open", true);
    if (std::isfinite(s->max)) e.set("max", s->max);
    if (s->max_open) e.set("max_open", true);
    e.set("help", s->help);
    arr.push(e);
  }
  doc.set("options", arr);
  json::Value presets = json::Value::object();
  for (const auto& p : sb::model::preset_names()) {
    json::Value over = json::Value::object();
    for (const auto& [k, v] : sb::model::preset_overrides(p)) over.set(k, v);
    presets.set(p, over);
  }
  doc.set("presets", presets);
  std::printf("%s\n", json::dump(doc, 2).c_str());
}

int run(const std::vector<std::string>& argv) {
  sb::cli::Args args("options");
  std::string preset = "paper";
  std::vector<std::string> sets;
  bool as_json = false, as_md = false;
  args.option("preset", &preset).repeated("set", &sets).flag("json", &as_json).flag("markdown", &as_md);
  args.check("preset", sb::cli::one_of(sb::model::preset_names())).check("set", sb::cli::option_assignment());
  const std::vector<std::string> names = args.parse(argv);
  if (args.help_requested) {
    std::printf("%s", kHelp);
    return 0;
  }
  if (as_json && as_md) throw sb::cli::UsageError("[options] --json and --markdown exclude each other");
  if (as_md && !names.empty())
    throw sb::cli::UsageError("[options] --markdown prints the whole of docs/options.md; drop the option names");
  // A bad preset, name or assignment is the user's typing: a usage error (exit 2) with the registry's text.
  Options o;
  std::vector<const OptionSpec*> specs;
  try {
    o = Options::preset(preset);
    for (const auto& a : sets) o.assign(a);
    for (const auto& n : names) specs.push_back(&sb::model::option_spec(n));
    // Named options are shown in SPEC order, so each section heading appears once.
    std::sort(specs.begin(), specs.end());
    specs.erase(std::unique(specs.begin(), specs.end()), specs.end());
  } catch (const sb::cli::UsageError&) {
    throw;
  } catch (const sb::Error& e) {
    throw sb::cli::UsageError(e.message());
  }
  const bool all = specs.empty();
  if (all)
    for (const auto& s : sb::model::option_specs()) specs.push_back(&s);
  if (as_json)
    print_json(o, specs);
  else if (as_md)
    std::printf("%s", sb::model::options_markdown().c_str());
  else
    print_text(o, specs, all);
  return 0;
}

sb::cli::VerbRegistrar reg{
    {"options", "list every option (SPEC names) with defaults, allowed values, presets", kHelp, run}};

}  // namespace
