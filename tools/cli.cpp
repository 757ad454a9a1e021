// Argument parsing and verb registry for the skelblend CLI (see cli.h).
#include "tools/cli.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace sb::cli {

static std::map<std::string, Verb>& registry() {
  static std::map<std::string, Verb> r;
  return r;
}
VerbRegistrar::VerbRegistrar(Verb v) { registry()[v.name] = std::move(v); }
const std::map<std::string, Verb>& verbs() { return registry(); }

Args& Args::flag(const std::string& n, bool* o) {
  specs_[n] = {Spec::Flag, o};
  return *this;
}
Args& Args::option(const std::string& n, std::string* o) {
  specs_[n] = {Spec::Str, o};
  return *this;
}
Args& Args::option(const std::string& n, std::optional<std::string>* o) {
  specs_[n] = {Spec::OptStr, o};
  return *this;
}
Args& Args::option(const std::string& n, double* o) {
  specs_[n] = {Spec::Real, o};
  return *this;
}
Args& Args::option(const std::string& n, int64_t* o) {
  specs_[n] = {Spec::Int, o};
  return *this;
}
Args& Args::option(const std::string& n, uint64_t* o) {
  specs_[n] = {Spec::UInt, o};
  return *this;
}
Args& Args::repeated(const std::string& n, std::vector<std::string>* o) {
  specs_[n] = {Spec::Rep, o};
  return *this;
}
Args& Args::short_alias(char c, const std::string& n) {
  aliases_[c] = n;
  return *this;
}

void Args::set(const std::string& name, const Spec& spec, const std::string& v) {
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
