// One rule for every verb (issue 18 item 11): a bad flag value is a usage error, exit 2, with a message
// that starts with the verb's or module's tag and names the flag, found before any file is read (the
// inputs here do not exist, so a check that ran after reading one would exit 1). The table holds every
// flag of every verb: each verb's --help is read back and a flag it lists without a row here fails the
// test. Single-valued flags given twice are usage errors too; `options --markdown` prints docs/options.md.
#include <catch2/catch.hpp>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "model/config/options.h"
#include "support/cli.h"

using sb::test::run_cli;

namespace {

struct VerbCase {
  std::string positionals;                                 // nonexistent inputs
  std::vector<std::pair<std::string, std::string>> valid;  // required flags with good values
  std::map<std::string, std::string> bad;                  // flag -> a bad value ("=x" for a flag without value)
};

// The motion-loading flags of inspect, convert, crossfade and eval (tools/motion_flags.h).
const std::map<std::string, std::string> kMotionFlags = {
    {"lenient", "=yes"}, {"family", "nosuch"},          {"joints", ""},   {"contacts", ""},
    {"scale", "-1"},     {"contact-threshold", "-1"},   {"fps", "25"},    {"from", "-1"},
    {"to", "x"},         {"contact-order", "backward"}, {"up-axis", "x"}, {"skeleton", ""},
    {"take", ""}};
// The flags of generate, blend and reconstruct (tools/output_writer.h).
const std::map<std::string, std::string> kInferenceFlags = {{"output", ""},     {"force", "=1"},  {"no-foot-fix", "=1"},
                                                            {"keep-raw", "=1"}, {"view", "=1"},   {"set", "bogus=1"},
                                                            {"device", "gpu"},  {"format", "obj"}};

std::map<std::string, std::string> with(std::map<std::string, std::string> a,
                                        const std::map<std::string, std::string>& b) {
  a.insert(b.begin(), b.end());
  return a;
}

std::map<std::string, VerbCase> table(const std::string& d) {
  const std::string m = d + "/m.skb", a = d + "/a.bvh", b = d + "/b.bvh", o = d + "/o.bvh";
  std::map<std::string, VerbCase> t;
  t["train"] = {a,
                {{"output", d + "/t.skb"}},
                with({{"output", ""},
                      {"preset", "nosuch"},
                      {"iters", "abc"},
                      {"seed", "-1"},
                      {"set", "cond_typ=film"},
                      {"device", "gpu"},
                      {"resume", "=1"},
                      {"force", "=1"},
                      {"quiet", "=1"},
                      {"checkpoint-minutes", "-1"}},
                     kMotionFlags)};
  t["train"].bad["from"] = "1";  // train cuts clips with CLIP@FROM:TO
  t["train"].bad["to"] = "2";
  t["generate"] = {
      m,
      {{"motion", "0"}, {"output", o}},
      with({{"motion", ""}, {"frames", "0"}, {"seconds", "-1"}, {"count", "0"}, {"seed", "-1"}}, kInferenceFlags)};
  t["blend"] = {m, {{"map", "0:30"}, {"output", o}}, with({{"map", ""}, {"seed", "+-1"}}, kInferenceFlags)};
  t["reconstruct"] = {m, {{"motion", "0"}, {"output", o}}, with({{"motion", ""}}, kInferenceFlags)};
  t["eval"] = {m,
               {{"json", d + "/e.json"}},
               with({{"map", ""},
                     {"samples", "-1"},
                     {"seed", "-1"},
                     {"json", ""},
                     {"plot", ""},
                     {"motion", ""},
                     {"against", ""},
                     {"l2-joints", "bogus"},
                     {"eval-feats", "bogus"},
                     {"foot-fix", "bogus"},
                     {"set", "nosuch=1"},
                     {"force", "=1"}},
                    kMotionFlags)};
  t["crossfade"] = {a + " " + b,
                    {{"at", "1"}, {"output", o}},
                    with({{"at", "-1"},
                          {"over", "-1"},
                          {"map", ""},
                          {"ramp", "cubic"},
                          {"b-start", "-1"},
                          {"length", "x"},
                          {"output", ""},
                          {"format", "obj"},
                          {"force", "=1"}},
                         kMotionFlags)};
  t["convert"] = {
      a,
      {{"output", o}},
      with({{"output", ""}, {"rig", "some"}, {"dropped-pose", "random"}, {"units", "feet"}, {"force", "=1"}},
           kMotionFlags)};
  t["inspect"] = {a, {}, with({{"json", "=1"}}, kMotionFlags)};
  t["view"] = {o,
               {},
               {{"output", ""},
                {"png", ""},
                {"columns", "0"},
                {"rows", "17"},
                {"cell-width", "1"},
                {"cell-height", "x"},
                {"png-size", "12x"},
                {"force", "=1"}}};
  t["options"] = {"", {}, {{"preset", "nosuch"}, {"set", "bogus=1"}, {"json", "=1"}, {"markdown", "=1"}}};
  t["selfcheck"] = {"", {}, {}};
  return t;
}

// The flags a verb's --help names (words that are no flag of the verb: npm's --prefix in view's text).
std::set<std::string> help_flags(const std::string& verb) {
  const sb::test::CliRun r = run_cli(verb + " --help");
  REQUIRE(r.rc == 0);
  std::set<std::string> out;
  const std::regex re("--([a-z][a-z0-9-]*)");
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), re); it != std::sregex_iterator(); ++it)
    out.insert((*it)[1]);
  out.erase("help");
  out.erase("prefix");
  return out;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

}  // namespace

TEST_CASE("cli usage: a bad value of any flag of any verb is a usage error naming the flag", "[tools][usage]") {
  const std::string d = sb::test::temp_dir();
  const auto t = table(d);
  for (const auto& [verb, vc] : t) {
    for (const auto& f : help_flags(verb)) {
      INFO(verb << " --help lists --" << f);
      CHECK(vc.bad.count(f) == 1);
    }
    for (const auto& [flag, bad] : vc.bad) {
      std::string cmd = verb + " " + vc.positionals;
      for (const auto& [k, v] : vc.valid)
        if (k != flag) cmd += " --" + k + " " + quoted(v);
      cmd += " --" + flag + (bad.rfind('=', 0) == 0 ? bad : " " + quoted(bad));
      const sb::test::CliRun r = run_cli(cmd);
      CHECK(r.rc == 2);
      CHECK_THAT(r.err, Catch::StartsWith("[") && Catch::Contains("--" + flag));
    }
  }
  // Nothing was created by any of them.
  CHECK(sb::test::run_cli("inspect " + d + "/o.bvh").rc == 1);
}

TEST_CASE("cli usage: a single-valued flag given twice is a usage error", "[tools][usage]") {
  const std::string d = sb::test::temp_dir(), m = d + "/m.skb", o = d + "/o.bvh";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"blend " + m + " --map 0:30 --map 1:30 -o " + o, "--map"},
      {"blend " + m + " --map 0:30 -o " + o + " -o " + d + "/p.bvh", "--output"},
      {"blend " + m + " --map 0:30 -o " + o + " --seed 1 --seed 2", "--seed"},
      {"generate " + m + " --motion 0 --motion 1 -o " + o, "--motion"},
      {"train " + d + "/a.bvh -o " + d + "/t.skb --output " + d + "/u.skb", "--output"},
      {"train " + d + "/a.bvh -o " + d + "/t.skb --iters 3 --iters=4", "--iters"},
      {"inspect " + d + "/a.bvh --family generic --family mixamo24", "--family"},
      {"eval " + m + " --json " + d + "/e.json --samples 2 --samples 3", "--samples"},
      {"crossfade a.bvh b.bvh --at 1 --at 2 -o " + o, "--at"},
      {"view " + o + " --columns 2 --columns 3", "--columns"},
  };
  for (const auto& [cmd, flag] : cases) {
    const sb::test::CliRun r = run_cli(cmd);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("[") && Catch::Contains(flag + " is given twice"));
  }
  // Repeatable flags stay repeatable.
  const sb::test::CliRun r = run_cli("options --set iterations=5 --set seed=3 iterations seed");
  CHECK(r.rc == 0);
}

TEST_CASE("cli: options --markdown prints the generated docs/options.md", "[cli][options]") {
  const sb::test::CliRun r = run_cli("options --markdown");
  CHECK(r.rc == 0);
  CHECK(r.out == sb::model::options_markdown());
  const sb::test::CliRun named = run_cli("options --markdown lr");
  CHECK(named.rc == 2);
  CHECK_THAT(named.err, Catch::Contains("--markdown prints the whole of docs/options.md"));
}
