// Value text of the options (model/config/options.h, helpers in model/config/option_values.h): parsing is strict and
// locale-independent (std::from_chars); every accepted value is rewritten to one canonical text so equal
// settings compare and store equal; what a spec allows, as text; "did you mean" suggestions.
// Checked by tests/model/test_options.cpp.
#include "model/config/option_values.h"
#include "base/text.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>

#include "base/check.h"

namespace sb::model {

namespace option_text {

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

std::string trim(const std::string& s) { return text::trim(s, " \t"); }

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

bool is_choice(const OptionSpec& s, const std::string& v) {
  return std::find(s.choices.begin(), s.choices.end(), v) != s.choices.end();
}

}  // namespace option_text

namespace {

using namespace option_text;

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
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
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

std::string option_text::canonical(const OptionSpec& s, const std::string& raw) {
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

std::string allowed_text(const OptionSpec& s) {
  switch (s.kind) {
    case OptionKind::Choice:
      return join(s.choices, " | ");
    case OptionKind::Bool:
      return "true | false";
    case OptionKind::Int:
      return bound_text("an integer", s);
    case OptionKind::Real:
      return bound_text("a number", s);
    case OptionKind::List:
      return "comma-separated names, or empty";
    case OptionKind::ChoiceOrReal:
      return join(s.choices, " | ") + " | " + bound_text("a number", s);
    case OptionKind::ChoiceOrInt:
      return join(s.choices, " | ") + " | " + bound_text("an integer", s);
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

}  // namespace sb::model
