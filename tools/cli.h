// The skelblend CLI's shared pieces: verb registration, a small argument parser, exit codes.
// Conventions: `skelblend --help`, `skelblend VERB --help`, `--version`; exit 0 on success, 1 on an error,
// 2 on a usage error (one rule for every verb: a bad flag, a flag value that is not of its type or not
// allowed, a missing argument), 130 after Ctrl-C; errors go to stderr, the first line naming the input.
// Output that cannot be written to stdout (a full disk, a closed pipe) is an error (exit 1), checked
// once by main() after the verb ran.
#pragma once
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "base/check.h"

namespace sb::cli {

constexpr int kExitOk = 0, kExitError = 1, kExitUsage = 2;

// Thrown for a usage error (unknown flag, missing value, wrong argument count): exit code 2.
class UsageError : public sb::Error {
 public:
  using sb::Error::Error;
};

struct Verb {
  std::string name;
  std::string summary;  // one line for `skelblend --help`
  std::string help;     // full text for `skelblend VERB --help` (usage line first)
  std::function<int(const std::vector<std::string>& args)> run;  // args exclude the verb itself
};

// Each tools/cmd_*.cpp registers its verb with a file-scope `static VerbRegistrar reg{{...}};`.
struct VerbRegistrar {
  explicit VerbRegistrar(Verb v);
};
const std::map<std::string, Verb>& verbs();

// A check of one flag's value (its text): "" if good, else what is wrong ("must be 1..100000"). A value
// that fails is a usage error naming the flag: "[generate] --count 0: must be 1..100000".
using Check = std::function<std::string(const std::string& value)>;
Check integer_in(int64_t lo, int64_t hi);        // an integer (plain digits, optional '-') in lo..hi
Check number_in(double lo, double hi);           // a finite number in [lo, hi]
Check one_of(std::vector<std::string> choices);  // exactly one of these words
Check option_value(const std::string& option);   // a value the option table takes for `option`
Check option_assignment();                       // NAME=VALUE with a known option and a value it takes

// Declarative flag parser: flags are declared, then parse() fills them; leftovers are positionals.
// `--name value` and `--name=value` both work; `--` ends flags. One rule for every verb, all usage errors
// (exit 2), found before any file is read: an unknown flag, a missing or empty value, a value not of the
// flag's type or refused by its check(), a value given to a flag that takes none, and a single-valued
// flag given twice (`--map a --map b`, `-o x -o y`; only repeated() flags repeat).
class Args {
 public:
  explicit Args(std::string verb) : verb_(std::move(verb)) {}
  Args& flag(const std::string& name, bool* out);           // --name (no value)
  Args& option(const std::string& name, std::string* out);  // --name VALUE
  Args& option(const std::string& name, std::optional<std::string>* out);
  Args& option(const std::string& name, double* out);
  Args& option(const std::string& name, int64_t* out);
  Args& option(const std::string& name, uint64_t* out);                    // digits only, 0..2^64-1
  Args& repeated(const std::string& name, std::vector<std::string>* out);  // --name V, repeatable
  Args& short_alias(char c, const std::string& name);                      // -o for --output
  Args& check(const std::string& name, Check c);                           // a declared flag's value check
  // Parses; returns the positionals. Throws UsageError on a problem. Sets help_requested on --help/-h.
  std::vector<std::string> parse(const std::vector<std::string>& argv);
  bool help_requested = false;

 private:
  struct Spec {
    enum Kind { Flag, Str, OptStr, Real, Int, UInt, Rep } kind;
    void* out;
    std::vector<Check> checks;
    bool seen = false;
  };
  void set(const std::string& name, Spec& spec, const std::string& value);
  std::string verb_;
  std::map<std::string, Spec> specs_;
  std::map<char, std::string> aliases_;
};

// A uint64 flag value: plain digits, 0..2^64-1 ("-1", "+-1", " 5" and 2^64 are usage errors).
uint64_t parse_uint64(const std::string& verb, const std::string& flag, const std::string& v);

// Runs `fn`, turning an sb::Error it throws into a UsageError with the same message: for flag values
// checked by the option table (train's --iters, --seed, --set, --preset).
void as_usage_error(const std::function<void()>& fn);

}  // namespace sb::cli
