// The defaults of the true/false, integer and number options of the table (model/config/option_list.h) as
// constants, `option_default::foot_fix_gate` and so on, for the structs below Settings that carry such an
// option with a default of their own (FootFixOptions in model/infer/foot_fix.h, TopologyOptions in
// model/net/topology.h): they name the table's value instead of repeating it. Checked by
// tests/model/test_settings.cpp (those structs, default-built, equal the views of default Settings).
#pragma once
#include <cstdint>

namespace sb::model::option_default {

#define SB_OPTION(name, kind, Type, def, choices, range, help) SB_OPTION_DEFAULT_##kind(name, Type, def)
#define SB_OPTION_DEFAULT_Bool(name, Type, def) inline constexpr Type name = def;
#define SB_OPTION_DEFAULT_Int(name, Type, def) inline constexpr Type name = def;
#define SB_OPTION_DEFAULT_Real(name, Type, def) inline constexpr Type name = def;
#define SB_OPTION_DEFAULT_Choice(name, Type, def)
#define SB_OPTION_DEFAULT_List(name, Type, def)
#define SB_OPTION_DEFAULT_ChoiceOrReal(name, Type, def)
#define SB_OPTION_DEFAULT_ChoiceOrInt(name, Type, def)
#define SB_OPTION_DEFAULT_ChoiceOrList(name, Type, def)
#define SB_OPTION_DEFAULT_ChoiceOrName(name, Type, def)
#include "model/config/option_list.h"
#undef SB_OPTION_DEFAULT_Bool
#undef SB_OPTION_DEFAULT_Int
#undef SB_OPTION_DEFAULT_Real
#undef SB_OPTION_DEFAULT_Choice
#undef SB_OPTION_DEFAULT_List
#undef SB_OPTION_DEFAULT_ChoiceOrReal
#undef SB_OPTION_DEFAULT_ChoiceOrInt
#undef SB_OPTION_DEFAULT_ChoiceOrList
#undef SB_OPTION_DEFAULT_ChoiceOrName

}  // namespace sb::model::option_default
