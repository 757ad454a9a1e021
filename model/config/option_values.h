// Helpers shared by the option files (model/config/options.h): number and list text, the canonical form of a
// value, the "did you mean" distance. Internal to model/config/options*.cpp and model/config/option_values.cpp.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "model/config/options.h"

namespace sb::model::option_text {

// The shortest %g text that reads back to d, with a tidy exponent ("1e-8", not "1e-08").
std::string format_real(double d);
// Strict, locale-independent (std::from_chars); the whole text must be the number.
bool parse_int(const std::string& s, int64_t* out);
bool parse_real(const std::string& s, double* out);  // finite only; a leading '+' is accepted
std::string trim(const std::string& s);
std::vector<std::string> split_commas(const std::string& s);  // items trimmed
std::string join(const std::vector<std::string>& v, const char* sep);
bool is_choice(const OptionSpec& s, const std::string& v);
// The canonical text of `value` for `s`, or an error "[options] name=value: expected <allowed>".
std::string canonical(const OptionSpec& s, const std::string& value);
// Index of an option in option_specs(), option_specs().size() when there is none (model/config/options.cpp).
size_t find_option(const std::string& name);
std::vector<std::string> option_names();  // every option's name, in spec order

}  // namespace sb::model::option_text
