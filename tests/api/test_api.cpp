// The embedding API (include/skelblend) in process: the bytes of the CLI's blend, generate and
// reconstruct for the same model, map and seed (BVH, raw BVH, contact CSV, sidecar), through both the
// C++ and the C API; what a result reads back (quaternions = Euler angles in source order, the BVH's
// root position, the skeleton); per-frame weights = the map they come from.
#include <catch2/catch.hpp>

#include <cmath>

#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/rotations.h"
#include "model/infer/idmap.h"
#include "skelblend/skelblend.h"
#include "skelblend/skelblend.hpp"
#include "support/data.h"
#include "tiny_model.h"

using sb::test::run_cli;
using sb::test::slurp;

namespace {

const std::string kFast = "foot_fix_iters=20";  // the fix itself is tested in tests/model/test_foot_fix.cpp

// Every output file of a CLI run at OUT = d/NAME.bvh against the API's texts for the same request.
void check_same_as_cli(const skelblend::Result& r, const std::string& d, const std::string& name) {
  const std::string base = d + "/" + name;
  CHECK(r.bvh() == slurp(base + ".bvh"));
  CHECK(r.bvh(skelblend::Pose::raw) == slurp(base + ".raw.bvh"));
  CHECK(r.contacts_csv() == slurp(base + ".contacts.csv"));
  CHECK(r.sidecar(base + ".bvh", base + ".contacts.csv", base + ".raw.bvh") == slurp(base + ".json"));
}

}  // namespace

TEST_CASE("api: blend, generate and reconstruct give the CLI's bytes", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& model = sb::test::api_tiny_model(data);
  const std::string d = sb::test::temp_dir();
  skelblend::OpenOptions oo;
  oo.settings = {kFast};
  const skelblend::Model m = skelblend::Model::open(model, oo);
  const std::string set = " --keep-raw --set " + kFast;

  REQUIRE(run_cli("blend " + model + " --map 0:20,ramp:10,proud:20 --seed 3 -o " + d + "/b.bvh" + set).rc == 0);
  check_same_as_cli(m.blend("0:20,ramp:10,proud:20", 3), d, "b");

  REQUIRE(run_cli("generate " + model + " --motion proud --frames 30 --seed 5 -o " + d + "/g.bvh" + set).rc == 0);
  check_same_as_cli(m.generate(m.find_motion("proud"), 30, 5), d, "g");

  REQUIRE(run_cli("reconstruct " + model + " --motion 0 -o " + d + "/r.bvh" + set).rc == 0);
  check_same_as_cli(m.reconstruct(0), d, "r");

  // Settings recorded as the CLI's overrides, and the default seed: the C API, open from a buffer.
  REQUIRE(run_cli("blend " + model + " --map 1:25,smooth:5,0:10 --no-foot-fix -o " + d + "/c.bvh").rc == 0);
  const auto bytes = sb::io::read_file_bytes(model);
  const char* settings[] = {"foot_fix=off"};
  sb_model* cm = nullptr;
  REQUIRE(sb_model_open_buffer(bytes.data(), bytes.size(), model.c_str(), SB_DEVICE_CPU, settings, 1, &cm) == SB_OK);
  sb_device dev = SB_DEVICE_CUDA;
  REQUIRE(sb_model_device(cm, &dev) == SB_OK);
  CHECK(dev == SB_DEVICE_CPU);
  CHECK(m.device() == skelblend::Device::cpu);
  sb_result* cr = nullptr;
  REQUIRE(sb_blend(cm, "1:25,smooth:5,0:10", 0, &cr) == SB_OK);
  size_t n = 0;
  REQUIRE(sb_result_text(cr, SB_TEXT_BVH, nullptr, 0, &n) == SB_OK);
  std::string text(n + 1, '\0');
  REQUIRE(sb_result_text(cr, SB_TEXT_BVH, &text[0], text.size(), &n) == SB_OK);
  text.resize(n);
  CHECK(text == slurp(d + "/c.bvh"));
  REQUIRE(sb_result_write_sidecar(cr, (d + "/c2.json").c_str(), "c.bvh", "c.contacts.csv", nullptr) == SB_OK);
  CHECK(slurp(d + "/c2.json") == slurp(d + "/c.json"));
  REQUIRE(sb_result_write_contacts(cr, (d + "/c2.csv").c_str()) == SB_OK);
  CHECK(slurp(d + "/c2.csv") == slurp(d + "/c.contacts.csv"));
  int fixed = -1;
  REQUIRE(sb_result_foot_fixed(cr, &fixed) == SB_OK);
  CHECK(fixed == 0);
  sb_result_free(cr);
  sb_model_close(cm);
}

TEST_CASE("api: a result reads back: skeleton, quaternions = Euler angles, the BVH root", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  skelblend::OpenOptions oo;
  oo.settings = {kFast, "export_rig=kept"};  // BVH joints = model joints, so they line up one to one
  const skelblend::Model m = skelblend::Model::open(sb::test::api_tiny_model(data), oo);
  REQUIRE(m.motions() == std::vector<std::string>{"normal", "proud"});
  CHECK(m.frames(0) == 40);
  CHECK(m.fps(1) == Approx(30));
  CHECK(m.id().size() == 16);
  const skelblend::Skeleton sk = m.skeleton(0);
  REQUIRE(sk.joints.size() == 31);  // cmu31
  CHECK(sk.joints[0].parent == -1);
  for (size_t j = 1; j < sk.joints.size(); ++j) CHECK(sk.joints[j].parent < static_cast<int>(j));
  CHECK(sk.contacts.size() == 2);

  const skelblend::Result r = m.blend("normal:10,ramp:4,proud:10", 7);
  const int T = r.frames(), J = r.joints();
  REQUIRE(T == 24);
  REQUIRE(J == 31);
  CHECK(r.frame_time() == Approx(1.0 / 30));
  CHECK(r.skeleton().joints[5].name == sk.joints[5].name);
  const auto q = r.quaternions(), e = r.euler(), root = r.root_positions();
  REQUIRE(q.size() == size_t(T) * J * 4);
  REQUIRE(e.size() == size_t(T) * J * 3);
  REQUIRE(root.size() == size_t(T) * 3);
  CHECK(r.contacts().size() == size_t(2 * T));
  const sb::io::BvhData bvh = sb::io::parse_bvh(r.bvh(), "api.bvh");
  REQUIRE(bvh.frames == T);
  for (int t = 0; t < T; t += 7)
    for (int j = 0; j < J; ++j) {
      const size_t qi = (size_t(t) * J + j) * 4, ei = (size_t(t) * J + j) * 3;
      const sb::io::EulerOrder order = sb::io::EulerOrder::parse(r.skeleton().joints[j].channel_order);
      const Eigen::Matrix3d from_q = Eigen::Quaterniond(q[qi], q[qi + 1], q[qi + 2], q[qi + 3]).toRotationMatrix();
      const Eigen::Matrix3d from_e = sb::io::euler_to_matrix({e[ei], e[ei + 1], e[ei + 2]}, order);
      CHECK((from_q - from_e).norm() < 1e-9);
      CHECK(q[qi] >= 0);
    }
  // The BVH's root channels are the root position in file units (Xia: the cmu31 scale), written with
  // %.6f: the scale is read off the largest coordinate, where that rounding weighs least (a height near
  // zero would leave it few digits).
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(bvh.frame(0)[i]) > std::abs(bvh.frame(0)[k])) k = i;
  const double scale = root[k] / bvh.frame(0)[k];
  CHECK(scale > 0);
  for (int i = 0; i < 3; ++i) CHECK(bvh.frame(0)[i] * scale == Approx(root[i]).margin(1e-5));
  // The raw pose is the generator's own: different from the fixed one only where the fix moved it.
  CHECK(r.root_positions(skelblend::Pose::raw).size() == root.size());
}

TEST_CASE("api: per-frame weights give the blend of the map they come from", "[api][slow]") {
  SB_REQUIRE_DATA(data);
  skelblend::OpenOptions oo;
  oo.settings = {kFast};
  const skelblend::Model m = skelblend::Model::open(sb::test::api_tiny_model(data), oo);
  sb::model::MapContext ctx;
  ctx.motions = 2;
  ctx.names = m.motions();
  const sb::model::IdMap map = sb::model::parse_map("0:12,smooth:6,1:12", ctx);
  const skelblend::Result a = m.blend("0:12,smooth:6,1:12", 11);
  const skelblend::Result b = m.blend_weights(map.weights, map.frames, 11);
  CHECK(a.bvh() == b.bvh());
  CHECK(a.contacts_csv() == b.contacts_csv());
  CHECK(a.bvh() != m.blend("0:12,smooth:6,1:12", 12).bvh());  // the seed matters
}
