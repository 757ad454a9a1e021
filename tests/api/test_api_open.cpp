// What an inference open loads (docs/api.md "What open loads"): load_model builds the generator side only
// (Gan::for_inference), with exactly the weights a training load of the same file holds and no random
// initialisation before them, and no critics; sampling through it gives the features of the full network
// bit for bit. The critics' entries are still checked for presence, dtype and shape (their values only
// through the whole-file CRC-64), while a resume checks their values too. On the synthetic tiny model of
// the trust tests (no shared data needed).
#include <algorithm>
#include <catch2/catch.hpp>
#include <map>

#include "support/model_edit.h"

using namespace sb;
using namespace sb::test;
using Catch::Matchers::Contains;

namespace {

io::Checkpoint good() { return io::Checkpoint::load(tiny_model_file().path); }

std::string edited(const io::Checkpoint& ck, const std::string& name) {
  const std::string p = tiny_model_file().dir + "/open-" + name + ".skb";
  write_model(p, ck);
  return p;
}

// A copy of tensor entry `name` with its first value replaced by v.
io::Checkpoint with_first(const io::Checkpoint& ck, const std::string& name, double v) {
  const Tensor t = ck.tensor(name);
  std::vector<double> x = t.to_vector();
  x[0] = v;
  return with_tensor(ck, name, from_vector(x, t.shape(), t.dtype()));
}

}  // namespace

TEST_CASE("api open: an inference load holds the stored generator weights and no critic", "[api][model]") {
  const TinyModelFile& f = tiny_model_file();
  model::Model m = model::load_model(f.path);
  CHECK_FALSE(m.gan.has_critics());
  // The training load of the same file: every network, initialised, then overwritten by the file.
  const model::Options o = model::model_options(f.path);
  model::Trainer tr(tiny_motions(f, o), o);
  model::restore_trainer(tr, f.path);
  REQUIRE(tr.gan().has_critics());
  std::map<std::string, Tensor> full;
  for (const auto& n : tr.gan().named_tensors()) full[n.name] = n.tensor;

  int critics = 0, loaded = 0;
  for (const model::Gan::Slot& sl : m.gan.slots()) {
    INFO(sl.name);
    REQUIRE(full.count(sl.name) == 1);
    if (sl.critic) {
      CHECK_FALSE(sl.tensor->defined());
      ++critics;
      continue;
    }
    REQUIRE(sl.tensor->defined());
    CHECK(sl.tensor->shape() == full.at(sl.name).shape());
    CHECK(sl.tensor->dtype() == full.at(sl.name).dtype());
    CHECK(sl.tensor->to_vector() == full.at(sl.name).to_vector());
    ++loaded;
  }
  CHECK(critics > 0);
  CHECK(loaded > 0);
  CHECK(critics + loaded == static_cast<int>(full.size()));
  CHECK(m.gan.named_tensors().size() == static_cast<size_t>(loaded));
  const Segs segs = make_segments({16});
  CHECK_THROWS_WITH(m.gan.critic(0, zeros({m.gan.config().channels, 16}), segs), Contains("built for inference"));

  // Sampling through the inference build = through the full network, bit for bit.
  model::Model with_full = model::load_model(f.path);
  with_full.gan = tr.gan();
  const model::MapContext ctx = model::map_context(m);
  const model::IdMap map = model::read_map_argument("0:30,ramp:10,1:30", ctx);
  CHECK(model::sample(m, map, 7).features == model::sample(with_full, map, 7).features);
  CHECK(model::reconstruct(m, 1).features == model::reconstruct(with_full, 1).features);
}

TEST_CASE("api open: the critics' entries are checked by shape, the generator's by value", "[api][model]") {
  const io::Checkpoint ck = good();
  const std::string critic = "net.s1.D.l0.w", generator = "net.s1.G.l0.w";
  REQUIRE(ck.has(critic));
  REQUIRE(ck.has(generator));

  // A critic entry of the wrong shape or dtype, or missing: refused, naming the file and the entry. (The
  // edits keep the count of stored weights, which check_network compares with the configuration first.)
  const Tensor w = ck.tensor(critic);
  REQUIRE(w.numel() % 2 == 0);
  std::string p = edited(with_tensor(ck, critic, ops::reshape(w, {2, w.numel() / 2})), "shape");
  CHECK_THROWS_WITH(model::load_model(p),
                    Contains("[model] " + p + ": entry '" + critic + "' is float32[2, " +
                             std::to_string(w.numel() / 2) + "], expected float32 [" + std::to_string(w.numel())));
  p = edited(with_tensor(ck, critic, w.to(DType::F64)), "dtype");
  CHECK_THROWS_WITH(model::load_model(p), Contains("[model] " + p + ": entry '" + critic + "' is float64"));
  p = edited(with_entry(ck, critic, [&](io::Checkpoint& o) { o.put_tensor("net.renamed", w); }), "missing");
  CHECK_THROWS_WITH(model::load_model(p), Contains(p) && Contains("no entry '" + critic + "'"));

  // A NaN in a critic (in a file re-sealed after the edit): inference never reads it and loads; a resume,
  // which trains the critic, refuses it.
  p = edited(with_first(ck, critic, std::nan("")), "critic-nan");
  model::Model m = model::load_model(p);
  use_model(m, tiny_model_file().dir + "/open-out.bvh");
  const model::Options o = model::model_options(p);
  model::Trainer tr(tiny_motions(tiny_model_file(), o), o);
  CHECK_THROWS_WITH(model::restore_trainer(tr, p), Contains("entry '" + critic + "': holds NaN/Inf"));

  // A NaN in a generator entry: refused by both.
  p = edited(with_first(ck, generator, std::nan("")), "generator-nan");
  CHECK_THROWS_WITH(model::load_model(p), Contains("[model] " + p + ": entry '" + generator + "': holds NaN/Inf"));

  // The stored bytes of a critic are still under the file's checksum: one flipped bit inside the critic's
  // data in an unsealed copy is refused before any entry is read.
  std::vector<uint8_t> b = ck.to_bytes();
  const Tensor cw = ck.tensor(critic);
  const auto* first = static_cast<const uint8_t*>(cw.raw_data());
  const auto at = std::search(b.begin(), b.end(), first, first + 64);
  REQUIRE(at != b.end());
  at[8] ^= 0x40;
  p = tiny_model_file().dir + "/open-flipped.skb";
  io::write_file_atomic(p, b);
  CHECK_THROWS_WITH(model::load_model(p), Contains(p) && Contains("checksum mismatch"));
}
