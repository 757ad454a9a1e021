// The whole of docs/options.md (model/config/options.h: options_markdown): the text around the tables, then one
// table per section of the option table and the presets, all from option_specs() and the presets. What
// `skelblend options --markdown` prints; tests/model/test_options.cpp fails when the checked-in file
// differs, and tests/tools/test_cli_usage.cpp checks the verb prints this.
#include <string>

#include "model/config/options.h"

namespace sb::model {

namespace {

const char* kIntro = R"md(# Options

Every setting of the method that SPEC.md names (`name = default | alt…`), plus the numbers it fixes
that a user may want to change (Adam's constants, the foot-fix IK, evaluation sample counts), is declared
once, in the option table `model/config/option_list.h`: name, section, type, default, allowed values, meaning and
the presets. This file is generated from it: `skelblend options --markdown > docs/options.md` (the text
is model/config/options_doc.cpp; tests/model/test_options.cpp fails when this file differs from that output).

## Setting options

- `skelblend train … --preset quick --set cond_type=film --set cond_stages=1,3` : a preset first, then each
  `--set name=value` in order. Names are the SPEC's; an unknown name, a value outside the allowed set or
  range, or an argument without `=` is an error that says what was expected, with the nearest name when
  there is one:

  ```
  [options] unknown option 'cond_typ' (did you mean 'cond_type'? see skelblend options)
  [options] cond_type=foo: expected spade | film
  [options] stages=0: expected an integer in [1, 20]
  [options] --set expects name=value, got 'stages'
  ```
- `train`'s `--iters N` and `--seed N` (issue 4) stand for `--set iterations=N` and `--set seed=N`.
- `skelblend options` lists every option with its value, allowed values and meaning;
  `skelblend options --preset ganimator --set stages=5` shows what a combination resolves to (and where
  each non-default value came from); `skelblend options lr stages` shows only those; `--json` for machines.

**Canonical values.** Every accepted value is rewritten to one form, which is what is printed, stored and
compared: numbers in their shortest round-trip form (`1e-4` → `0.0001`, `1e-08` → `1e-8`), integers
without leading zeros, stage lists sorted (`[3, 1]` → `1,3`; brackets optional), name lists without
spaces (`Hips, Spine` → `Hips,Spine`). Stage lists may not repeat a stage; a listed stage beyond the
model's S is an error when the model is built.

**Resolved at build time.** `cond_stages = group1` means the first `group_size` stages; `id_encoding =
auto` means scalar for K ≤ 2 motions, one-hot otherwise; `contact_threshold = auto` and `unit_scale = auto`
are decided per clip by the motion layer (SPEC §2) and reported by `skelblend inspect`.

**Typed in the model.** The text layer keeps values as canonical text; the model reads them converted once
into enums and numbers, one `Settings` field per option (`model/config/settings.h`), generated from the same
table, so nothing in `model/` compares option text and a choice cannot be added without its meaning
(`tests/model/test_settings.cpp` converts every choice of every option).

## In the model file and the sidecars

The options are recorded as one flat JSON object, preset first, then every option in the order below:
booleans, integers and numbers as JSON values of that type, lists as arrays, everything else as strings.

```json
{"preset":"quick","bvh_strict":true,"up_axis":"y","skeleton_family":"auto","joints":[],"contacts":[],
 "contact_threshold":"auto", …, "cond_stages":"group1", …, "iterations":300, …, "lr":0.0001, …,
 "adam_eps":1e-8, …, "tf32":"off"}
```

Reading it back is strict: an unknown key is an error naming the key (and its line and column), a value is
validated exactly as `--set` validates it, and a key that is missing is an error (readers of files written
before an option existed may accept missing keys, which then take the recorded preset's value). Writing and
reading give back the same options and the same text. Integers travel as their exact text, so any 64-bit
seed survives.
)md";

std::string md_escape(const std::string& s) {
  std::string r;
  for (char c : s) {
    if (c == '|')
      r += "\\|";
    else
      r += c;
  }
  return r;
}

}  // namespace

std::string preset_summary(const std::string& p) {
  const auto& over = preset_overrides(p);
  if (over.empty()) return "the defaults";
  std::string s;
  for (const auto& [k, v] : over) s += (s.empty() ? "" : ", ") + k + "=" + v;
  return s;
}

std::string options_markdown() {
  std::string out = kIntro;
  std::string section;
  for (const OptionSpec& s : option_specs()) {
    if (s.section != section) {
      section = s.section;
      out += "\n## " + section + "\n\n| name | default | allowed | meaning |\n|---|---|---|---|\n";
    }
    const std::string def = s.default_value.empty() ? "*(none)*" : "`" + s.default_value + "`";
    out += "| `" + s.name + "` | " + def + " | " + md_escape(allowed_text(s)) + " | " + md_escape(s.help) + " |\n";
  }
  out += "\n## Presets (SPEC §8)\n\n| preset | sets |\n|---|---|\n";
  for (const auto& p : preset_names()) out += "| `" + p + "` | " + preset_summary(p) + " |\n";
  return out;
}

}  // namespace sb::model
