// Argument parsing and verb registry for the skelblend CLI (see cli.h).
#include "tools/cli.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "io/limits.h"
#include "model/config/options.h"

namespace sb::cli {

static std::map<std::string, Verb>& registry() {
  static std::map<std::string, Verb> r;
  return r;
}
VerbRegistrar::VerbRegistrar(Verb v) { registry()[v.name] = std::move(v); }
const std::map<std::string, Verb>& verbs() { return registry(); }

Args& Args::flag(const std::string& n, bool* o) {
  specs_[n] = {Spec::Flag, o, {}};
  return *this;
}
Args& Args::option(const std::string& n, std::string* o) {
  specs_[n] = {Spec::Str, o, {}};
  return *this;
}
Args& Args::option(const std::string& n, std::optional<std::string>* o) {
  specs_[n] = {Spec::OptStr, o, {}};
  return *this;
}
Args& Args::option(const std::string& n, double* o) {
  specs_[n] = {Spec::Real, o, {}};
  return *this;
}
Args& Args::option(const std::string& n, int64_t* o) {
  specs_[n] = {Spec::Int, o, {}};
  return *this;
}
Args& Args::option(const std::string& n, uint64_t* o) {
  specs_[n] = {Spec::UInt, o, {}};
  return *this;
}
Args& Args::repeated(const std::string& n, std::vector<std::string>* o) {
  specs_[n] = {Spec::Rep, o, {}};
  return *this;
}
Args& Args::short_alias(char c, const std::string& n) {
  aliases_[c] = n;
  return *this;
}
Args& Args::check(const std::string& n, Check c) {
  auto it = specs_.find(n);
  SB_CHECK(it != specs_.end() && it->second.kind != Spec::Flag, "[{}] check() on the undeclared option --{}", verb_, n);
  it->second.checks.push_back(std::move(c));
  return *this;
}

Check integer_in(int64_t lo, int64_t hi) {
  return [lo, hi](const std::string& v) -> std::string {
    char* end = nullptr;
    errno = 0;
    const long long i = std::strtoll(v.c_str(), &end, 10);
    const bool digits = !v.empty() && v.find_first_not_of("-0123456789") == std::string::npos;
    if (!digits || *end != '\0' || errno == ERANGE || i < lo || i > hi)
      return fmt::format("must be an integer {}..{}", lo, hi);
    return "";
  };
}

Check number_in(double lo, double hi) {
  return [lo, hi](const std::string& v) -> std::string {
    char* end = nullptr;
    errno = 0;
    const double d = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(d) || d < lo || d > hi)
      return fmt::format("must be a number in [{}, {}]", lo, hi);
    return "";
  };
}

Check one_of(std::vector<std::string> choices) {
  return [choices = std::move(choices)](const std::string& v) -> std::string {
    for (const auto& c : choices)
      if (v == c) return "";
    return fmt::format("must be {}", fmt::join(choices, " | "));
  };
}

namespace {
// The option table's message without its "[options] " tag (the flag is the context now).
std::string untagged(const std::string& m) {
  const auto close = m.find("] ");
  return !m.empty() && m[0] == '[' && close != std::string::npos ? m.substr(close + 2) : m;
}
}  // namespace

Check option_value(const std::string& option) {
  return [option](const std::string& v) -> std::string {
    try {
      model::Options o;
      o.set(option, v);
      return "";
    } catch (const sb::Error& e) {
      return untagged(e.message());
    }
  };
}

Check option_assignment() {
  return [](const std::string& v) -> std::string {
    try {
      model::Options o;
      o.assign(v);
      return "";
    } catch (const sb::Error& e) {
      return untagged(e.message());
    }
  };
}

void Args::set(const std::string& name, Spec& spec, const std::string& v) {
  if (spec.kind != Spec::Flag) {
    if (spec.kind != Spec::Rep && spec.seen)
      throw UsageError(fmt::format("[{}] --{} is given twice (it takes one value)", verb_, name));
    spec.seen = true;
    if (v.empty()) throw UsageError(fmt::format("[{}] --{} needs a value, got an empty one", verb_, name));
    for (const Check& c : spec.checks) {
      const std::string why = c(v);
      if (!why.empty())
        throw UsageError(fmt::format("[{}] --{} {}: {}", verb_, name, io::limits::printable(v, 64), why));
    }
  }
  switch (spec.kind) {
    case Spec::Flag:
      *static_cast<bool*>(spec.out) = true;
      break;
    case Spec::Str:
      *static_cast<std::string*>(spec.out) = v;
      break;
    case Spec::OptStr:
      *static_cast<std::optional<std::string>*>(spec.out) = v;
      break;
    case Spec::Rep:
      static_cast<std::vector<std::string>*>(spec.out)->push_back(v);
      break;
    case Spec::Real: {
      char* end = nullptr;
      errno = 0;
      double d = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(d))
        throw UsageError(fmt::format("[{}] --{} expects a number, got '{}'", verb_, name, v));
      *static_cast<double*>(spec.out) = d;
      break;
    }
    case Spec::Int: {
      char* end = nullptr;
      errno = 0;
      long long i = std::strtoll(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || errno == ERANGE)
        throw UsageError(fmt::format("[{}] --{} expects an integer, got '{}'", verb_, name, v));
      *static_cast<int64_t*>(spec.out) = i;
      break;
    }
    case Spec::UInt:
      *static_cast<uint64_t*>(spec.out) = parse_uint64(verb_, name, v);
      break;
  }
}

std::vector<std::string> Args::parse(const std::vector<std::string>& argv) {
  std::vector<std::string> pos;
  for (size_t i = 0; i < argv.size(); ++i) {
    std::string a = argv[i];
    if (a == "--") {
      pos.insert(pos.end(), argv.begin() + i + 1, argv.end());
      break;
    }
    if (a == "--help" || a == "-h") {
      help_requested = true;
      continue;
    }
    std::string name, value;
    bool has_value = false;
    if (a.size() > 2 && a[0] == '-' && a[1] == '-') {
      name = a.substr(2);
      auto eq = name.find('=');
      if (eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
    } else if (a.size() == 2 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1]))) {
      auto it = aliases_.find(a[1]);
      if (it == aliases_.end()) throw UsageError(fmt::format("[{}] unknown option '{}'", verb_, a));
      name = it->second;
    } else {
      pos.push_back(a);
      continue;
    }
    auto it = specs_.find(name);
    if (it == specs_.end())
      throw UsageError(fmt::format("[{}] unknown option '--{}' (see skelblend {} --help)", verb_, name, verb_));
    if (it->second.kind == Spec::Flag) {
      if (has_value) throw UsageError(fmt::format("[{}] --{} takes no value", verb_, name));
      set(name, it->second, "");
      continue;
    }
    if (!has_value) {
      if (i + 1 >= argv.size()) throw UsageError(fmt::format("[{}] --{} needs a value", verb_, name));
      value = argv[++i];
    }
    set(name, it->second, value);
  }
  return pos;
}

uint64_t parse_uint64(const std::string& verb, const std::string& flag, const std::string& v) {
  // strtoull would take "-1" as 2^64-1 and skip white space: only plain digits are a uint64.
  const bool digits = !v.empty() && v.size() <= 20 && v.find_first_not_of("0123456789") == std::string::npos;
  errno = 0;
  const unsigned long long u = digits ? std::strtoull(v.c_str(), nullptr, 10) : 0;
  if (!digits || errno == ERANGE)
    throw UsageError(fmt::format("[{}] --{} expects an integer 0..18446744073709551615, got '{}'", verb, flag, v));
  return u;
}

void as_usage_error(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const UsageError&) {
    throw;
  } catch (const sb::Error& e) {
    throw UsageError(e.message());
  }
}

}  // namespace sb::cli
