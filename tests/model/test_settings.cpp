// Typed settings (model/config/settings.h): every value the option table (model/config/option_list.h) allows for a
// choice option converts into Settings, each choice reaches its own enum value, numbers and lists arrive as
// numbers and lists, and the resolved views (conditioned stages, id encoding) follow the options. The
// defaults are written once: default-built Settings equal the converted default Options, each option
// reaches the field of its name, and the structs below Settings that carry options (FootFixOptions,
// TopologyOptions, the network configuration) default to the table's values.
#include <catch2/catch.hpp>

#include <set>

#include "io/skeleton_family.h"
#include "model/config/settings.h"
#include "model/net/network_config.h"

using namespace sb::model;

TEST_CASE("settings: every choice of every option parses", "[model][options]") {
  for (const OptionSpec& s : option_specs()) {
    std::vector<std::string> values = s.choices;
    values.insert(values.end(), s.names.begin(), s.names.end());
    if (s.kind == OptionKind::Bool) values = {"true", "false"};
    for (const std::string& v : values) {
      if (s.kind == OptionKind::List) continue;
      Options o;
      o.set(s.name, v);
      INFO(s.name << "=" << v);
      CHECK_NOTHROW(Settings(o));
      // Text the option table refuses never reaches the conversion.
      Options bad;
      CHECK_THROWS(bad.set(s.name, v + "x"));
    }
  }
}

TEST_CASE("settings: choices reach their enums, numbers their fields", "[model][options]") {
  Options o;
  const Settings d(o);
  CHECK(d.cond_type == Modulation::spade);
  CHECK(d.cond_norm == sb::kern::NormKind::None);
  CHECK(d.batching == Batching::per_motion);
  CHECK(d.pyramid == sb::io::PyramidRate::ganimator);
  CHECK(!d.skeleton_from);
  CHECK(!d.contact_threshold);
  CHECK(d.seed == 1337);
  CHECK(d.lr == 1e-4);

  o.set("cond_type", "film");
  o.set("cond_norm", "instance");
  o.set("cond_position", "before_block");
  o.set("batching", "loop_common");
  o.set("pyramid", "blend_code");
  o.set("noise", "broadcast");
  o.set("zstar", "uniform");
  o.set("critic", "ganimator");
  o.set("gp_alpha", "per_step");
  o.set("gp_path", "composite");
  o.set("contact_loss", "paper");
  o.set("rot6d", "columns");
  o.set("skeleton_from", "1");
  o.set("contact_threshold", "0.5");
  o.set("joints", "Hips,Spine");
  o.set("neighbour_dist", "3");
  o.set("enforce_contact", "false");
  o.set("foot_fix", "off");
  o.set("export_rig", "kept");
  o.set("lambda_rec", "7.5");
  const Settings t(o);
  CHECK(t.cond_type == Modulation::film);
  CHECK(t.cond_norm == sb::kern::NormKind::Instance);
  CHECK(t.cond_position == ModulationPosition::before_block);
  CHECK(t.batching == Batching::loop_common);
  CHECK(t.pyramid == sb::io::PyramidRate::blend_code);
  CHECK(t.noise == TrainingNoise::broadcast);
  CHECK(t.zstar == ZstarDraw::uniform);
  CHECK(t.critic == CriticLoss::ganimator);
  CHECK(t.gp_alpha == GpAlpha::per_step);
  CHECK(t.gp_path == GpPath::composite);
  CHECK(t.contact_loss == ContactLoss::paper);
  CHECK(t.rot6d == sb::io::Rot6d::columns);
  CHECK(t.skeleton_from == 1);
  CHECK(t.contact_threshold == 0.5);
  CHECK(t.joints == std::vector<std::string>{"Hips", "Spine"});
  CHECK(t.topology().neighbour_dist == 3);
  CHECK(!t.topology().enforce_contact);
  CHECK(!t.foot_fix);
  CHECK(t.foot_fix_options().method == FootFixMethod::robust);  // off: no method, the default one in the view
  CHECK(t.export_rig == sb::io::ExportRig::kept);
  CHECK(t.lambda_rec == 7.5);
}

TEST_CASE("settings: conditioned stages and id encoding are resolved", "[model][options]") {
  Options o;
  CHECK(Settings(o).conditioned_stages(7) == std::vector<int64_t>{1, 2});
  o.set("cond_stages", "none");
  CHECK(Settings(o).conditioned_stages(7).empty());
  o.set("cond_stages", "3,1");
  CHECK(Settings(o).cond_stages.kind == CondStages::list);
  CHECK(Settings(o).cond_stages.list == std::vector<int64_t>{1, 3});
  CHECK(Settings(o).conditioned_stages(3) == std::vector<int64_t>{1, 3});
  CHECK_THROWS_WITH(Settings(o).conditioned_stages(2),
                    Catch::Contains("[options] cond_stages=1,3: stage 3 does not exist (this model has 2 stages)"));
  CHECK(id_encoding_name(Settings(o).id_encoding_for(2)) == std::string("scalar"));
  CHECK(id_encoding_name(Settings(o).id_encoding_for(3)) == std::string("onehot"));
}

namespace {

// A value of `s` other than its default, whose typed value differs from the default's.
std::string other_value(const OptionSpec& s) {
  switch (s.kind) {
    case OptionKind::Bool:
      return s.default_value == "true" ? "false" : "true";
    case OptionKind::Int:
    case OptionKind::ChoiceOrInt:
      return std::to_string(static_cast<int64_t>(s.min) + (s.default_value == std::to_string(int64_t(s.min)) ? 1 : 0));
    case OptionKind::Real:
    case OptionKind::ChoiceOrReal:
      return s.default_value == "0.5" ? "0.25" : "0.5";  // within every numeric option's range
    case OptionKind::List:
      return "Hips,Spine";
    case OptionKind::ChoiceOrList:
      return "1";
    case OptionKind::ChoiceOrName:
      return sb::io::families().front().name;
    case OptionKind::Choice:
      // The last choice: foot_fix's "on" means its default, so it takes the one before.
      return s.name == "foot_fix" ? s.choices[s.choices.size() - 2] : s.choices.back();
  }
  return "";
}

}  // namespace

TEST_CASE("settings: the defaults are the table's, and each option reaches its own field", "[model][options]") {
  // Default-built Settings (the fields' initialisers) against the table's default text converted.
  const Settings typed;
  CHECK(typed == Settings(Options()));
  CHECK(typed != Settings(Options::preset("ganimator")));
  // Field by field: one option set to another value changes the field of that name, and the whole differs.
  size_t fields = 0;
#define SB_OPTION(name, kind, Type, def, choices, range, help) \
  {                                                            \
    INFO(#name);                                               \
    const OptionSpec& s = option_spec(#name);                  \
    Options o;                                                 \
    o.set(#name, other_value(s));                              \
    const Settings changed(o);                                 \
    CHECK(changed.name != typed.name);                         \
    CHECK(changed != typed);                                   \
    CHECK(Settings(Options()).name == typed.name);             \
    ++fields;                                                  \
  }
#include "model/config/option_list.h"
  CHECK(fields == option_specs().size());
}

TEST_CASE("settings: the structs that carry options default to the table", "[model][options]") {
  const Settings d;
  const FootFixOptions fixed = d.foot_fix_options(), plain;
  CHECK(plain.method == fixed.method);
  CHECK(plain.root_glide == fixed.root_glide);
  CHECK(plain.gate == fixed.gate);
  CHECK(plain.enter == fixed.enter);
  CHECK(plain.max_drift == fixed.max_drift);
  CHECK(plain.min_run == fixed.min_run);
  CHECK(plain.max_window == fixed.max_window);
  CHECK(plain.iterations == fixed.iterations);
  CHECK(plain.lr == fixed.lr);
  CHECK(plain.window == fixed.window);
  // ... and every foot_fix_* option reaches the view.
  Options o;
  o.set("foot_fix", "ganimator");
  o.set("foot_fix_glide", "false");
  o.set("foot_fix_gate", "3");
  o.set("foot_fix_enter", "1.5");
  o.set("foot_fix_max_drift", "9");
  o.set("foot_fix_min_run", "4");
  o.set("foot_fix_max_window", "31");
  o.set("foot_fix_iters", "7");
  o.set("foot_fix_lr", "0.002");
  o.set("foot_fix_window", "6");
  const FootFixOptions f = Settings(o).foot_fix_options();
  CHECK(f.method == FootFixMethod::ganimator);
  CHECK(!f.root_glide);
  CHECK(f.gate == 3);
  CHECK(f.enter == 1.5);
  CHECK(f.max_drift == 9);
  CHECK(f.min_run == 4);
  CHECK(f.max_window == 31);
  CHECK(f.iterations == 7);
  CHECK(f.lr == 0.002);
  CHECK(f.window == 6);

  const TopologyOptions t;
  CHECK(t.neighbour_dist == d.topology().neighbour_dist);
  CHECK(t.enforce_contact == d.topology().enforce_contact);

  // The network configuration carries the settings it was derived from, not copies with defaults.
  sb::io::Skeleton sk;
  sk.names = {"Hips", "Leg", "Foot"};
  sk.parents = {-1, 0, 1};
  sk.offsets.assign(3, Eigen::Vector3d(0, -1, 0));
  sk.contacts = {2};
  o.set("cond_type", "film");
  o.set("cond_norm", "batch");
  const Settings st(o);
  const GanConfig cfg = network_config(sk, st, 2, 3);
  CHECK(cfg.settings == st);
  CHECK(cfg.settings.cond_type == Modulation::film);
  CHECK(GanConfig().settings == d);
}
