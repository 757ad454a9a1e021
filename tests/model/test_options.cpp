// The options registry (model/config/options.h): every SPEC option is present with a valid canonical default,
// the presets of SPEC §8 set their distinctive values, set()/assign() validate and canonicalise with precise
// messages (unknown names with a suggestion, bad choices, out-of-range numbers, malformed assignments),
// typed reads and the resolved views, and the JSON form round-trips exactly and rejects unknown keys.
// All in memory; well under a second.
#include <catch2/catch.hpp>

#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>

#include "base/check.h"
#include "model/config/options.h"
#include "model/config/settings.h"

using namespace sb::model;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const sb::Error& e) {
    return e.message();
  }
  return "no error";
}

}  // namespace

TEST_CASE("options: every SPEC option exists with a valid canonical default", "[model][options]") {
  // The names SPEC.md writes as `name = default | alt…` or states as a tunable default, by section.
  const std::vector<std::string> spec_names = {"bvh_strict",
                                               "up_axis",
                                               "skeleton_family",
                                               "joints",
                                               "contacts",
                                               "contact_threshold",
                                               "contact_order",
                                               "unit_scale",
                                               "fps_mode",
                                               "rot6d",
                                               "neighbour_dist",
                                               "enforce_contact",
                                               "stages",
                                               "pyramid",
                                               "noise",
                                               "zstar",
                                               "group_size",
                                               "idmap_resample",
                                               "id_encoding",
                                               "cond_type",
                                               "cond_stages",
                                               "cond_norm",
                                               "cond_position",
                                               "gp_alpha",
                                               "critic",
                                               "pool_size",
                                               "contact_loss",
                                               "lambda_adv",
                                               "lambda_rec",
                                               "lambda_con",
                                               "lambda_gp",
                                               "gp_path",
                                               "batching",
                                               "iterations",
                                               "critic_steps",
                                               "lr",
                                               "beta1",
                                               "beta2",
                                               "adam_eps",
                                               "seed",
                                               "infer_noise",
                                               "root_start",
                                               "export_rig",
                                               "dropped_pose",
                                               "skeleton_from",
                                               "export_units",
                                               "foot_fix",
                                               "transition_smooth",
                                               "transition_margin",
                                               "foot_fix_glide",
                                               "foot_fix_gate",
                                               "foot_fix_enter",
                                               "foot_fix_max_drift",
                                               "foot_fix_min_run",
                                               "foot_fix_max_window",
                                               "foot_fix_iters",
                                               "foot_fix_lr",
                                               "foot_fix_window",
                                               "eval_feats",
                                               "coverage",
                                               "l2_joints",
                                               "eval_samples",
                                               "eval_seed",
                                               "tf32"};
  std::set<std::string> names;
  for (const auto& s : option_specs()) {
    INFO(s.name);
    CHECK(names.insert(s.name).second);  // unique
    CHECK(!s.help.empty());
    CHECK(s.section.rfind("§", 0) == 0);
    Options o;
    o.set(s.name, s.default_value);
    CHECK(o.str(s.name) == s.default_value);  // the default is already canonical
    CHECK(!allowed_text(s).empty());
  }
  // Every SPEC name is there; the table may hold more (a new option needs no line here).
  for (const auto& n : spec_names) {
    INFO(n);
    CHECK(names.count(n) == 1);
  }

  // A few defaults the SPEC states in words.
  const Options o;
  CHECK(o.preset_name() == "paper");
  CHECK(o.i64("stages") == 7);
  CHECK(o.i64("group_size") == 2);
  CHECK(o.i64("iterations") == 15000);
  CHECK(o.i64("critic_steps") == 5);
  CHECK(o.f64("lr") == 1e-4);
  CHECK(o.f64("beta2") == 0.999);
  CHECK(o.f64("adam_eps") == 1e-8);
  CHECK(o.str("adam_eps") == "1e-8");
  CHECK(o.i64("seed") == 1337);
  CHECK(o.f64("lambda_rec") == 50);
  CHECK(o.str("cond_stages") == "group1");
  CHECK(o.str("cond_type") == "spade");
  CHECK(o.str("skeleton_family") == "auto");
  CHECK(o.str("batching") == "per_motion");
  CHECK(o.flag("bvh_strict"));
  CHECK(o.str("foot_fix") == "robust");
  CHECK(!o.flag("tf32"));
  CHECK(o.name_list("joints").empty());
  CHECK(o.is("gp_path", "fused"));
  CHECK(o.is("bvh_strict", "true"));
}

TEST_CASE("options: presets", "[model][options]") {
  const Options paper = Options::preset("paper");
  CHECK(paper == Options());
  CHECK(paper.overrides().empty());

  const Options quick = Options::preset("quick");
  CHECK(quick.preset_name() == "quick");
  CHECK(quick.i64("iterations") == 300);
  // Otherwise the defaults.
  for (const auto& [k, v] : quick.items())
    if (k != "iterations") CHECK(v == paper.str(k));

  const Options g = Options::preset("ganimator");
  CHECK(g.i64("iterations") == 15000);
  CHECK(g.str("noise") == "broadcast");
  CHECK(g.str("critic") == "ganimator");
  CHECK(g.str("gp_alpha") == "per_step");
  CHECK(g.str("cond_stages") == "none");
  CHECK(g.str("batching") == "sequential_steps");
  CHECK(Settings(g).conditioned_stages(7).empty());

  CHECK(error_of([] { Options::preset("quik"); }) ==
        "[options] unknown preset 'quik': expected paper | quick | ganimator (did you mean 'quick'?)");

  // overrides() is relative to the preset a set started from.
  Options q = Options::preset("quick");
  q.set("stages", "5");
  REQUIRE(q.overrides().size() == 1);
  CHECK(q.overrides()[0] == std::make_pair(std::string("stages"), std::string("5")));
}

TEST_CASE("options: set validates and canonicalises", "[model][options]") {
  Options o;
  o.set("lr", "1e-4");
  CHECK(o.str("lr") == "0.0001");
  o.set("lr", "+2.5E-3");
  CHECK(o.str("lr") == "0.0025");
  o.set("stages", "007");
  CHECK(o.str("stages") == "7");
  o.set("cond_stages", "[3, 1]");
  CHECK(o.str("cond_stages") == "1,3");
  CHECK(o.int_list("cond_stages") == std::vector<int64_t>{1, 3});
  o.assign("cond_stages=2,4,6");
  CHECK(Settings(o).conditioned_stages(7) == std::vector<int64_t>{2, 4, 6});
  CHECK(error_of([&] { Settings(o).conditioned_stages(5); }) ==
        "[options] cond_stages=2,4,6: stage 6 does not exist (this model has 5 stages)");
  o.set("cond_stages", "all");
  CHECK(Settings(o).conditioned_stages(3) == std::vector<int64_t>{1, 2, 3});
  o.set("cond_stages", "group1");
  o.set("group_size", "3");
  CHECK(Settings(o).conditioned_stages(7) == std::vector<int64_t>{1, 2, 3});
  CHECK(Settings(o).conditioned_stages(2) == std::vector<int64_t>{1, 2});

  o.set("unit_scale", "0.01");
  CHECK(o.f64("unit_scale") == 0.01);
  o.set("unit_scale", "ganimator");
  CHECK(o.str("unit_scale") == "ganimator");
  CHECK(error_of([&] { o.f64("unit_scale"); }) == "[options] unit_scale is 'ganimator', not a number");
  o.set("skeleton_from", "1");
  CHECK(o.i64("skeleton_from") == 1);
  o.set("skeleton_family", "cmu31");
  o.set("skeleton_family", "generic");
  o.set("joints", " Hips, Spine ,Head");
  CHECK(o.str("joints") == "Hips,Spine,Head");
  CHECK(o.name_list("joints") == std::vector<std::string>{"Hips", "Spine", "Head"});
  o.assign("joints=");
  CHECK(o.name_list("joints").empty());
  o.assign("seed=42");
  CHECK(o.i64("seed") == 42);

  CHECK(Settings(o).id_encoding_for(2) == IdEncoding::scalar);
  CHECK(Settings(o).id_encoding_for(3) == IdEncoding::onehot);
  o.set("id_encoding", "onehot");
  CHECK(Settings(o).id_encoding_for(2) == IdEncoding::onehot);
}

TEST_CASE("options: precise errors", "[model][options]") {
  Options o;
  CHECK(error_of([&] { o.set("cond_typ", "spade"); }) ==
        "[options] unknown option 'cond_typ' (did you mean 'cond_type'? see skelblend options)");
  CHECK(error_of([&] { o.assign("iters=3"); }) ==
        "[options] unknown option 'iters' (did you mean 'iterations'? see skelblend options)");
  CHECK(error_of([&] { o.assign("cond-type=film"); }) ==
        "[options] unknown option 'cond-type' (did you mean 'cond_type'? see skelblend options)");
  CHECK(error_of([&] { o.set("qqqqqq", "1"); }) == "[options] unknown option 'qqqqqq' (see skelblend options)");
  CHECK(error_of([&] { o.set("cond_type", "foo"); }) == "[options] cond_type=foo: expected spade | film");
  CHECK(error_of([&] { o.set("cond_type", "flim"); }) ==
        "[options] cond_type=flim: expected spade | film (did you mean 'film'?)");
  CHECK(error_of([&] { o.set("stages", "0"); }) == "[options] stages=0: expected an integer in [1, 20]");
  CHECK(error_of([&] { o.set("stages", "3.5"); }) == "[options] stages=3.5: expected an integer in [1, 20]");
  CHECK(error_of([&] { o.set("stages", "99999999999999999999"); }) ==
        "[options] stages=99999999999999999999: expected an integer in [1, 20]");
  CHECK(error_of([&] { o.set("lr", "0"); }) == "[options] lr=0: expected a number in (0, 1]");
  CHECK(error_of([&] { o.set("lr", "nan"); }) == "[options] lr=nan: expected a number in (0, 1]");
  CHECK(error_of([&] { o.set("beta2", "1"); }) == "[options] beta2=1: expected a number in [0, 1)");
  CHECK(error_of([&] { o.set("seed", "-1"); }) == "[options] seed=-1: expected an integer >= 0");
  CHECK(error_of([&] { o.set("bvh_strict", "yes"); }) == "[options] bvh_strict=yes: expected true | false");
  CHECK(error_of([&] { o.set("unit_scale", "-2"); }) ==
        "[options] unit_scale=-2: expected auto | ganimator | a number in (0, 1000000000]");
  CHECK(error_of([&] { o.set("skeleton_family", "mixamo"); }) ==
        "[options] skeleton_family=mixamo: expected auto | generic | mixamo24 | cmu31 | cmu25 | bandai21 | "
        "elephant40 | crab56 (did you mean 'mixamo24'?)");
  CHECK(error_of([&] { o.set("cond_stages", "1,1"); }) ==
        "[options] cond_stages=1,1: expected group1 | all | none | comma-separated stage numbers in [1, 20] "
        "(stage 1 twice)");
  CHECK(error_of([&] { o.set("cond_stages", "0"); }).find("cond_stages=0: expected") != std::string::npos);
  CHECK(error_of([&] { o.set("joints", "Hips,,Head"); }).find("(an empty name)") != std::string::npos);
  CHECK(error_of([&] { o.set("joints", "Hips,Hips"); }).find("('Hips' twice)") != std::string::npos);
  CHECK(error_of([&] { o.assign("stages"); }) == "[options] --set expects name=value, got 'stages'");
  CHECK(error_of([&] { o.assign("=3"); }) == "[options] --set expects name=value, got '=3'");
  // Typed reads guard the calling code.
  CHECK(error_of([&] { o.i64("lr"); }) == "[options] lr is not an integer option");
  CHECK(error_of([&] { o.flag("cond_type"); }) == "[options] cond_type is not a true/false or on/off option");
  CHECK(error_of([&] { o.is("cond_type", "spaed"); }).find("is not one of spade | film") != std::string::npos);
  CHECK(error_of([&] { o.int_list("cond_stages"); }) == "[options] cond_stages is 'group1', not a list");
  // A failed set leaves the old value.
  CHECK(o.i64("stages") == 7);
}

TEST_CASE("options: items cover every spec in order", "[model][options]") {
  const auto items = Options::preset("ganimator").items();
  const auto& specs = option_specs();
  REQUIRE(items.size() == specs.size());
  for (size_t i = 0; i < specs.size(); ++i) CHECK(items[i].first == specs[i].name);
}

TEST_CASE("options: JSON round trip is exact", "[model][options]") {
  Options o = Options::preset("quick");
  o.set("lr", "3.3e-5");
  o.set("cond_stages", "1,3,5");
  o.set("unit_scale", "0.056444");
  o.set("contact_threshold", "0.006");
  o.set("skeleton_from", "1");
  o.set("joints", "Hips,Spine");
  o.set("bvh_strict", "false");
  o.set("seed", "9223372036854775807");  // beyond double precision: integers travel as their text
  o.set("lambda_gp", "0.1");
  for (int indent : {-1, 2}) {
    const std::string text = o.to_json(indent);
    const Options back = Options::from_json(text);
    CHECK(back == o);
    CHECK(back.to_json(indent) == text);
    CHECK(back.items() == o.items());
    CHECK(back.preset_name() == "quick");
  }
  // Typed JSON values where the option has a type.
  const sb::io::json::Value v = o.to_json_value();
  CHECK(v.at("preset").as_string() == "quick");
  CHECK(v.at("bvh_strict").is_bool());
  CHECK(v.at("iterations").as_int() == 300);
  CHECK(v.at("lr").as_number() == 3.3e-5);
  CHECK(v.at("cond_stages").is_array());
  CHECK(v.at("unit_scale").is_number());
  CHECK(v.at("cond_type").as_string() == "spade");
  CHECK(v.at("joints").size() == 2);
  // Numbers are stored as their canonical text, the form `skelblend options` prints.
  CHECK(Options().to_json().find("\"lr\":0.0001,") != std::string::npos);
  CHECK(Options().to_json().find("\"adam_eps\":1e-8,") != std::string::npos);
  // Every preset round-trips.
  for (const auto& p : preset_names()) CHECK(Options::from_json(Options::preset(p).to_json()) == Options::preset(p));
}

TEST_CASE("options: JSON from a file is strict", "[model][options]") {
  const std::string good = Options().to_json();
  // An unknown key names itself (and where it is).
  std::string bad = good;
  bad.insert(bad.size() - 1, ",\"cond_typo\":\"film\"");
  std::string msg = error_of([&] { Options::from_json(bad); });
  CHECK(msg.find("unknown option 'cond_typo'") != std::string::npos);
  CHECK(msg.find("did you mean 'cond_type'") != std::string::npos);
  CHECK(msg.find("line 1, column") != std::string::npos);
  // A missing key is an error unless missing_ok (then the recorded preset's value).
  const std::string partial = R"({"preset": "quick", "stages": 5, "lr": "1e-3"})";
  CHECK(error_of([&] { Options::from_json(partial); }).find("lack") != std::string::npos);
  const Options p = Options::from_json(partial, true);
  CHECK(p.i64("iterations") == 300);
  CHECK(p.i64("stages") == 5);
  CHECK(p.str("lr") == "0.001");
  // Bad values and types point at the value.
  CHECK(error_of([] { Options::from_json(R"({"preset": "paper", "stages": 0})", true); }) ==
        "[options] line 1, column 31: stages=0: expected an integer in [1, 20]");
  CHECK(error_of([] {
          Options::from_json(R"({"preset": "paper", "cond_type": true})", true);
        }).find("cond_type is a boolean in the JSON; expected spade | film") != std::string::npos);
  CHECK(error_of([] {
          Options::from_json(R"({"preset": "paper", "stages": 2.5})", true);
        }).find("stages=2.5: expected an integer") != std::string::npos);
  CHECK(error_of([] { Options::from_json(R"({"preset": "fast"})", true); }).find("unknown preset 'fast'") !=
        std::string::npos);
  CHECK(error_of([] { Options::from_json("[1, 2]"); }).find("must be a JSON object") != std::string::npos);
  CHECK(error_of([] {
          Options::from_json(R"({"preset": "paper", "cond_stages": []})", true);
        }).find("cond_stages is an array in the JSON") != std::string::npos);
}

TEST_CASE("options: nearest_name", "[model][options]") {
  CHECK(nearest_name("stagse", {"stages", "seed"}) == "stages");
  CHECK(nearest_name("threshold", {"contact_threshold", "lr"}) == "contact_threshold");
  CHECK(nearest_name("l", {"lr"}) == "lr");  // one edit away
  CHECK(nearest_name("x", {"lr"}).empty());  // two edits on a one-letter word is no suggestion
  CHECK(nearest_name("zzzzzz", {"lr", "seed"}).empty());
}

TEST_CASE("options: docs/options.md is the generator's output, whole", "[model][options]") {
  // The doc is generated by `skelblend options --markdown` (model/config/options_doc.cpp): a change to the table
  // or to the text around it without a rerun fails here, with the first differing line.
  std::ifstream f(std::string(SKELBLEND_SOURCE_DIR) + "/docs/options.md", std::ios::binary);
  REQUIRE(f.good());
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string doc = ss.str(), generated = options_markdown();
  if (doc != generated) {
    std::istringstream a(doc), b(generated);
    std::string la, lb;
    int line = 0;
    while (true) {
      const bool more_a = static_cast<bool>(std::getline(a, la)), more_b = static_cast<bool>(std::getline(b, lb));
      ++line;
      if (!more_a && !more_b) break;
      if (la != lb || more_a != more_b) {
        FAIL_CHECK("docs/options.md line " << line << " differs; regenerate it with skelblend options --markdown\n"
                                           << "file:      " << (more_a ? la : "(end)") << "\n"
                                           << "generated: " << (more_b ? lb : "(end)"));
        break;
      }
    }
  }
  CHECK(doc == generated);
  // The generator covers every option and preset.
  for (const auto& s : option_specs()) {
    INFO(s.name);
    const std::string def = s.default_value.empty() ? "*(none)*" : "`" + s.default_value + "`";
    CHECK(generated.find("| `" + s.name + "` | " + def + " |") != std::string::npos);
  }
  for (const auto& p : preset_names())
    CHECK(generated.find("| `" + p + "` | " + preset_summary(p) + " |") != std::string::npos);
}
