// Typed settings (model/config/settings.h): every value the option table allows for a choice option parses into
// Settings (a choice added to the table without a meaning in model/config/settings.cpp fails here), each choice
// reaches its own enum value, numbers and lists arrive as numbers and lists, and the resolved views
// (conditioned stages, id encoding) follow the options.
#include <catch2/catch.hpp>

#include <set>

#include "model/config/settings.h"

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
  CHECK(t.topology.neighbour_dist == 3);
  CHECK(!t.topology.enforce_contact);
  CHECK(!t.foot_fix);
  CHECK(t.export_rig == sb::io::ExportRig::kept);
  CHECK(t.lambda_rec == 7.5);
}

TEST_CASE("settings: conditioned stages and id encoding are resolved", "[model][options]") {
  Options o;
  CHECK(Settings(o).conditioned_stages(7) == std::vector<int64_t>{1, 2});
  o.set("cond_stages", "none");
  CHECK(Settings(o).conditioned_stages(7).empty());
  o.set("cond_stages", "3,1");
  CHECK(Settings(o).cond_stages == CondStages::list);
  CHECK(Settings(o).conditioned_stages(3) == std::vector<int64_t>{1, 3});
  CHECK_THROWS_WITH(Settings(o).conditioned_stages(2),
                    Catch::Contains("[options] cond_stages=1,3: stage 3 does not exist (this model has 2 stages)"));
  CHECK(id_encoding_name(Settings(o).id_encoding_for(2)) == std::string("scalar"));
  CHECK(id_encoding_name(Settings(o).id_encoding_for(3)) == std::string("onehot"));
}
