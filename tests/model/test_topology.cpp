// Skeleton topology (model/net/topology.h): SPEC §3's Mixamo neighbour sets and block count, small skeletons
// worked out by hand (distance 1, contacts, the enforce_contact switch, two contacts on one joint), the
// engine geometry built from the lists, SPEC §4's widths and SPEC §11's weight counts, and bad input.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "base/check.h"
#include "model/net/topology.h"

using namespace sb::model;
using V = std::vector<int>;

namespace {

const V kMixamoParents{-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 13, 16, 17, 18, 13, 20, 21, 22};
// LeftToe_End, RightToe_End, LeftToeBase, RightToeBase (GANimator's contact order).
const V kMixamoContacts{5, 10, 4, 9};

V range(int a, int b) {  // [a, b]
  V v;
  for (int i = a; i <= b; ++i) v.push_back(i);
  return v;
}

}  // namespace

TEST_CASE("topology: Mixamo neighbour sets of SPEC 3", "[model]") {
  const SkeletonTopology t = build_topology(kMixamoParents, kMixamoContacts);
  REQUIRE(t.entities() == 29);
  REQUIRE(t.root_entity() == 28);
  REQUIRE(t.contact_entity(2) == 26);
  const auto& n = t.neighbours;
  REQUIRE(n.size() == 29);
  CHECK(n[0] == V{0, 1, 2, 6, 7, 11, 12, 28});
  CHECK(n[4] == V{2, 3, 4, 5, 26});
  CHECK(n[13] == V{11, 12, 13, 14, 15, 16, 17, 20, 21});
  CHECK(n[26] == V{2, 3, 4, 5, 26, 28});
  V n28{0, 1, 2, 6, 7, 11, 12};
  for (int e : range(24, 28)) n28.push_back(e);
  CHECK(n[28] == n28);
  CHECK(t.mask_blocks() == 167);
  // Further sets that follow from the rules: the left toe end holds its contact, which holds the root.
  CHECK(n[5] == V{3, 4, 5, 24});
  CHECK(n[24] == V{3, 4, 5, 24, 28});
  // The mask is symmetric here: every step of SPEC 3 adds both directions for this rig.
  const auto m = t.entity_mask();
  int ones = 0;
  for (int a = 0; a < 29; ++a)
    for (int b = 0; b < 29; ++b) ones += m[a * 29 + b];
  CHECK(ones == 167);
  for (int e = 0; e < 29; ++e) CHECK(m[e * 29 + e] == 1);
}

TEST_CASE("topology: Mixamo widths and weight counts of SPEC 4 and 11", "[model]") {
  const SkeletonTopology t = build_topology(kMixamoParents, kMixamoContacts);
  const StackWidths g = generator_widths(29, 174);
  CHECK(g.per_entity == std::vector<int64_t>{6, 5, 9, 9, 6});
  CHECK(g.channels(0) == 174);
  CHECK(g.channels(1) == 145);
  CHECK(g.channels(2) == 261);
  CHECK(g.channels(3) == 261);
  CHECK(g.out_channels() == 174);
  const StackWidths d = critic_widths(29, 174);
  CHECK(d.per_entity == std::vector<int64_t>{6, 5, 9, 9});
  CHECK(d.final_plain_out == 1);
  CHECK(d.out_channels() == 1);
  // One-hot map with K = 8: q = 8 channels per entity in, C out.
  const StackWidths mw = modulation_widths(29, 8 * 29, 174);
  CHECK(mw.per_entity == std::vector<int64_t>{8, 5, 9, 9, 6});
  CHECK(round_up_to_entities(128, 29) == 145);
  CHECK(round_up_to_entities(256, 29) == 261);
  CHECK(round_up_to_entities(261, 29) == 261);

  // SPEC 11: dense / masked-effective weights per layer, and the parameter counts with biases.
  const auto gt = stack_topologies(t.neighbours, g);
  REQUIRE(gt.size() == 4);
  const int64_t dense[4] = {126150, 189225, 340605, 227070}, masked[4] = {25050, 37575, 67635, 45090};
  int64_t g_params = 0, g_eff = 0;
  for (int l = 0; l < 4; ++l) {
    CHECK(gt[l]->cout() * gt[l]->cin() * gt[l]->ksize == dense[l]);
    CHECK(gt[l]->masked_weights() == masked[l]);
    CHECK(gt[l]->entities_out == 29);
    CHECK(gt[l]->entities_in == 29);
    g_params += dense[l] + gt[l]->cout();
    g_eff += masked[l] + gt[l]->cout();
  }
  CHECK(g_params == 883891);
  CHECK(g_eff == 176191);
  const auto dt = stack_topologies(t.neighbours, d);
  REQUIRE(dt.size() == 4);
  CHECK(dt[3]->cout() == 1);
  CHECK(dt[3]->cin() == 261);
  CHECK(dt[3]->masked_weights() == 1305);
  int64_t d_params = 0, d_eff = 0;
  for (const auto& layer : dt) {
    d_params += layer->cout() * layer->cin() * layer->ksize + layer->cout();
    d_eff += layer->masked_weights() + layer->cout();
  }
  CHECK(d_params == 657953);
  CHECK(d_eff == 132233);
}

TEST_CASE("topology: a 4-joint skeleton by hand, neighbour_dist 1", "[model]") {
  // 0 - 1 - 2, and 3 also a child of 1; one contact (entity 4) on joint 2; root entity 5.
  const V parents{-1, 0, 1, 1};
  TopologyOptions o;
  o.neighbour_dist = 1;
  SECTION("enforce_contact") {
    const auto n = neighbour_lists(parents, {2}, o);
    REQUIRE(n.size() == 6);
    CHECK(n[0] == V{0, 1, 5});
    CHECK(n[1] == V{0, 1, 2, 3, 5});
    CHECK(n[2] == V{1, 2, 4});
    CHECK(n[3] == V{1, 3});
    CHECK(n[4] == V{1, 2, 4, 5});
    CHECK(n[5] == V{0, 1, 4, 5});
  }
  SECTION("without enforce_contact the root does not see the contact") {
    o.enforce_contact = false;
    const auto n = neighbour_lists(parents, {2}, o);
    CHECK(n[4] == V{1, 2, 4});
    CHECK(n[5] == V{0, 1, 5});
    CHECK(n[0] == V{0, 1, 5});
  }
  SECTION("neighbour_dist 2 and 0") {
    o.neighbour_dist = 2;
    auto n = neighbour_lists(parents, {}, o);
    REQUIRE(n.size() == 5);
    CHECK(n[0] == V{0, 1, 2, 3, 4});
    CHECK(n[2] == V{0, 1, 2, 3, 4});  // 2 and 3 are siblings: distance 2
    CHECK(n[4] == V{0, 1, 2, 3, 4});
    o.neighbour_dist = 0;
    n = neighbour_lists(parents, {}, o);
    CHECK(n[1] == V{1});
    CHECK(n[0] == V{0, 4});
    CHECK(n[4] == V{0, 4});
  }
  SECTION("distances") {
    const auto d = joint_distances(parents);
    CHECK(d == V{0, 1, 2, 2, 1, 0, 1, 1, 2, 1, 0, 2, 2, 1, 2, 0});
  }
}

TEST_CASE("topology: two contacts on one joint follow SPEC 3 in order", "[model]") {
  TopologyOptions o;
  o.neighbour_dist = 1;
  const auto n = neighbour_lists({-1, 0, 1}, {2, 2}, o);
  REQUIRE(n.size() == 6);
  CHECK(n[2] == V{1, 2, 3, 4});
  CHECK(n[3] == V{1, 2, 3, 5});  // copied before contact 4 joined joint 2
  CHECK(n[4] == V{1, 2, 3, 4, 5});
  CHECK(n[5] == V{0, 1, 3, 4, 5});
}

TEST_CASE("topology: a single joint", "[model]") {
  const auto n = neighbour_lists({-1}, {});
  CHECK(n == std::vector<V>{{0, 1}, {0, 1}});
}

TEST_CASE("topology: conv geometry from the neighbour lists", "[model]") {
  TopologyOptions o;
  o.neighbour_dist = 1;
  const auto n = neighbour_lists({-1, 0, 1, 1}, {2}, o);
  const auto topo = conv_topology(n, 3, 2, 5);
  CHECK(topo->entities_out == 6);
  CHECK(topo->entities_in == 6);
  CHECK(topo->cout() == 18);
  CHECK(topo->cin() == 12);
  CHECK(topo->nbr_ptr == std::vector<int32_t>{0, 3, 8, 11, 13, 17, 21});
  CHECK(topo->masked_weights() == 21 * 3 * 2 * 5);
  const auto k1 = conv_topology(n, 1, 1, 1);  // FiLM-style per-frame layers
  CHECK(k1->ksize == 1);
}

TEST_CASE("topology: bad input is an error", "[model]") {
  auto msg = [](auto&& f) {
    try {
      f();
    } catch (const sb::Error& e) {
      return e.message();
    }
    return std::string("no error");
  };
  CHECK_THAT(msg([] { neighbour_lists({}, {}); }), Catch::Contains("at least one joint"));
  CHECK_THAT(msg([] { neighbour_lists({0, 0}, {}); }), Catch::Contains("joint 0 must be the root"));
  CHECK_THAT(msg([] { neighbour_lists({-1, 1}, {}); }), Catch::Contains("joint 1 has parent 1"));
  CHECK_THAT(msg([] { neighbour_lists({-1, 0}, {2}); }), Catch::Contains("contact 0 is on joint 2"));
  CHECK_THAT(msg([] { neighbour_lists({-1, 0}, {-1}); }), Catch::Contains("contact 0"));
  CHECK_THAT(msg([] {
               TopologyOptions o;
               o.neighbour_dist = -1;
               neighbour_lists({-1, 0}, {}, o);
             }),
             Catch::Contains("neighbour_dist"));
  CHECK_THAT(msg([] { stack_widths(29, 170, 174); }), Catch::Contains("not a positive multiple"));
  CHECK_THAT(msg([] { stack_widths(29, 174, 0); }), Catch::Contains("not a positive multiple"));
  CHECK_THAT(msg([] { conv_topology({{0}}, 0, 1); }), Catch::Contains("channels per entity"));
  CHECK_THAT(msg([] { stack_topologies({{0}}, generator_widths(2, 12)); }), Catch::Contains("neighbour lists"));
}
