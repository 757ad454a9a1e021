// Model file formats (docs/checkpoint-format.md "Model versions"): format 2 derives the network
// configuration instead of storing it; a format-1 file, written through the writer path kept for this
// (save_model(..., 1)), still loads, to the same network and weights, and every entry the two formats
// share holds the same bytes.
#include <catch2/catch.hpp>

#include "model/net/network_config.h"
#include "support/model_edit.h"

using namespace sb;
using namespace sb::test;

namespace {

bool same_entry(const io::Checkpoint& a, const io::Checkpoint& b, const std::string& n) {
  if (a.type(n) != b.type(n)) return false;
  switch (a.type(n)) {
    case io::EntryType::Tensor: {
      const Tensor x = a.tensor(n), y = b.tensor(n);
      return x.dtype() == y.dtype() && x.shape() == y.shape() && x.to_vector() == y.to_vector();
    }
    case io::EntryType::Text:
      return a.text(n) == b.text(n);
    case io::EntryType::I64:
      return a.i64(n) == b.i64(n);
    case io::EntryType::F64:
      return a.f64(n) == b.f64(n);
  }
  return false;
}

}  // namespace

TEST_CASE("model format: format 2 drops only the network entry, and format 1 still loads to the same model",
          "[model][format]") {
  const auto& f = tiny_model_file();
  const io::Checkpoint v2 = io::Checkpoint::load(f.path), v1 = io::Checkpoint::load(f.path_v1);
  CHECK(v2.i64("model.version") == 2);
  CHECK(v1.i64("model.version") == 1);
  CHECK(!v2.has("network"));
  REQUIRE(v1.has("network"));
  std::vector<std::string> n1 = v1.names(), n2 = v2.names();
  n1.erase(std::find(n1.begin(), n1.end(), "network"));
  REQUIRE(n1 == n2);
  for (const auto& n : n2)
    if (n != "model.version") {
      INFO(n);
      CHECK(same_entry(v1, v2, n));
    }

  model::Model a = model::load_model(f.path), b = model::load_model(f.path_v1);
  CHECK(a.options == b.options);
  const model::GanConfig& ca = a.gan.config();
  const model::GanConfig& cb = b.gan.config();
  CHECK(ca.neighbours == cb.neighbours);
  CHECK(ca.conditioned == cb.conditioned);
  CHECK(ca.map_channels == cb.map_channels);
  CHECK(ca.settings == cb.settings);
  const auto ta = a.gan.named_tensors(), tb = b.gan.named_tensors();
  REQUIRE(ta.size() == tb.size());
  for (size_t i = 0; i < ta.size(); ++i) {
    INFO(ta[i].name);
    CHECK(ta[i].name == tb[i].name);
    CHECK(ta[i].tensor.to_vector() == tb[i].tensor.to_vector());
  }
  // The derived configuration is the one training built.
  const model::Options o = model::model_options(f.path);
  model::Trainer tr(tiny_motions(f, o), o);
  const model::GanConfig d = model::network_config(tr.motions()[0].clip.skeleton, tr.settings(), 2, tr.pyramid().S);
  CHECK(d.neighbours == tr.gan().config().neighbours);
  CHECK(d.conditioned == tr.gan().config().conditioned);
  CHECK(d.map_channels == tr.gan().config().map_channels);
  // And the same sample comes out of both.
  model::IdMap map = model::constant_map(1, 40, 2);
  CHECK(model::sample(a, map, 7).features == model::sample(b, map, 7).features);
}

TEST_CASE("model format: a format-2 file whose options no longer fit its weights is refused", "[model][format]") {
  const std::string p = tiny_model_file().dir + "/nd1.skb";
  write_model(
      p, with_json(io::Checkpoint::load(tiny_model_file().path), "options", {"neighbour_dist"}, io::json::Value(1)));
  CHECK_THROWS_WITH(model::load_model(p), Catch::Contains("[model] " + p + ": entry 'net."));
}

TEST_CASE("model format: writing an unknown format is refused", "[model][format]") {
  const auto& f = tiny_model_file();
  const model::Options o = model::model_options(f.path);
  model::Trainer tr(tiny_motions(f, o), o);
  CHECK_THROWS_WITH(model::save_model(f.dir + "/v3.skb", tr, 3), Catch::Contains("cannot write model format 3"));
}
