// Skeleton families (SPEC §2): mixamo24's parents list and contacts, cmu31 vs cmu25, explicit families,
// contact order, explicit joints and the ancestor-closure rule, generic fallback on a synthetic rig.
#include <catch2/catch.hpp>

#include "io/clip.h"
#include "io/skeleton_family.h"
#include "support/data.h"

using namespace sb::io;

TEST_CASE("io families: mixamo24 keeps the listed order and SPEC's parents", "[io]") {
  SB_REQUIRE_DATA(dir);
  for (const char* f : {"ganimator/Joe/Salsa-Dancing-6.bvh", "ganimator/Malcolm/Gangnam-Style.bvh",
                        "ganimator-pr17/Walking/walking.bvh"}) {
    INFO(f);
    const Clip c = load_clip(dir + "/" + f);
    CHECK(c.skeleton.parents ==
          std::vector<int>{-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 13, 16, 17, 18, 13, 20, 21, 22});
    CHECK(c.skeleton.names == find_family("mixamo24")->joints);
    // SPEC §3's Mixamo check: entities 24..27 are LeftToe_End, RightToe_End, LeftToeBase, RightToeBase.
    CHECK(c.skeleton.contacts == std::vector<int>{5, 10, 4, 9});
    CHECK(c.skeleton.num_entities() == 29);
    CHECK(c.skeleton.num_channels() == 174);
    CHECK(c.skeleton.contact_threshold == 0.018);
  }
}

TEST_CASE("io families: contact order blend_code for Mixamo", "[io]") {
  SB_REQUIRE_DATA(dir);
  LoadOptions o;
  o.select.contact_order = ContactOrder::blend_code;
  const Clip c = load_clip(dir + "/ganimator/Joe/Walk-In-Circle.bvh", o);
  CHECK(c.skeleton.contacts == std::vector<int>{4, 5, 9, 10});  // LeftToeBase, LeftToe_End, RightToeBase, RightToe_End
}

TEST_CASE("io families: CMU variants and their contacts", "[io]") {
  SB_REQUIRE_DATA(dir);
  const Clip x = load_clip(dir + "/ganimator/Xia/normal.bvh");
  CHECK(x.skeleton.family == "cmu31");
  CHECK(x.skeleton.names[x.skeleton.contacts[0]] == "LeftToeBase");
  CHECK(x.skeleton.names[x.skeleton.contacts[1]] == "RightToeBase");
  // the file's depth-first order is kept
  CHECK(x.skeleton.names[1] == "LHipJoint");
  CHECK(x.skeleton.names[6] == "RHipJoint");
  // cmu25 can be asked for on a cmu31 file: the six hand joints go
  LoadOptions o;
  o.select.family = "cmu25";
  const Clip y = load_clip(dir + "/ganimator/Xia/normal.bvh", o);
  CHECK(y.skeleton.num_joints() == 25);
  CHECK(y.skeleton.index_of("LThumb") < 0);
  CHECK(y.skeleton.index_of("LeftHand") >= 0);
  // cgspeed 01_01 lacks LeftHandIndex1: cmu31 cannot be forced on it
  o.select.family = "cmu31";
  CHECK_THROWS_WITH(load_clip(dir + "/cmu-cgspeed-assimp/BVH/01_01.bvh", o),
                    Catch::Contains("family cmu31 does not fit") && Catch::Contains("LeftHandIndex1"));
}

TEST_CASE("io families: crab and elephant contacts, bandai collapse", "[io]") {
  SB_REQUIRE_DATA(dir);
  const Clip crab = load_clip(dir + "/ganimator/Crabnew/Crab-dance-long.bvh");
  CHECK(crab.skeleton.contact_threshold == 0.006);
  for (int k : crab.skeleton.contacts) {
    const std::string& n = crab.skeleton.names[k];
    CHECK(n.substr(n.size() - 4) == "_end");
  }
  const Clip el = load_clip(dir + "/ganimator/Elephant/idle1.bvh");
  std::vector<std::string> names;
  for (int k : el.skeleton.contacts) names.push_back(el.skeleton.names[k]);
  CHECK(names == std::vector<std::string>{"Bip01_R_Foot", "Bip01_R_Toe0", "Bip01_L_Foot", "Bip01_L_Toe0",
                                          "Bip01_R_Hand", "Bip01_L_Hand"});
  const Clip b = load_clip(dir + "/bandai-namco-1/dataset-1_walk_normal_001.bvh");
  CHECK(b.skeleton.names[0] == "Hips");
  CHECK(b.rig.collapsed == std::vector<int>{0});
  // Hips carries the translation through its own position channels (offset 93.9 cm is its rest height)
  CHECK(b.motion.root_positions[0].y() == Approx(0.902704));
}

TEST_CASE("io families: explicit joints, contacts and threshold", "[io]") {
  SB_REQUIRE_DATA(dir);
  LoadOptions o;
  o.select.joints = {"Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"};
  o.select.contacts = {"LeftToeBase"};
  o.select.contact_threshold = 0.02;
  const Clip c = load_clip(dir + "/ganimator/Xia/normal.bvh", o);
  CHECK(c.skeleton.family == "custom");
  CHECK(c.skeleton.num_joints() == 6);
  CHECK(c.skeleton.contacts == std::vector<int>{5});
  CHECK(c.skeleton.contact_threshold == 0.02);
  o.select.joints = {"Hips", "LeftLeg"};  // LeftLeg's parents are missing
  o.select.contacts.clear();
  CHECK_THROWS_WITH(load_clip(dir + "/ganimator/Xia/normal.bvh", o), Catch::Contains("ancestor-closed"));
  o.select.joints.clear();
  o.select.family = "nosuch";
  CHECK_THROWS_WITH(load_clip(dir + "/ganimator/Xia/normal.bvh", o), Catch::Contains("unknown family 'nosuch'"));
}

TEST_CASE("io families: generic fallback on a synthetic rig (constant leaves dropped, contacts by height)", "[io]") {
  // Root with a moving arm (a1 -> a2 constant -> a3 constant leaf) and two moving legs without foot names.
  const char* text =
      "HIERARCHY\nROOT root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
      "Yrotation\n"
      " JOINT a1\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT a2\n  {\n   OFFSET 0 5 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "   JOINT a3\n   {\n    OFFSET 0 5 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "    End Site\n    {\n     OFFSET 0 1 0\n    }\n   }\n  }\n }\n"
      " JOINT l1\n {\n  OFFSET 2 -40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 "
      "0\n  }\n }\n"
      " JOINT r1\n {\n  OFFSET -2 -40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 "
      "0\n  }\n }\n"
      "}\nMOTION\nFrames: 3\nFrame Time: .0333333\n"
      "0 85 0 0 0 0  1 0 0  5 5 5  7 7 7  0 0 1  0 0 -1\n"
      "1 85 0 0 0 0  2 0 0  5 5 5  7 7 7  0 0 2  0 0 -2\n"
      "2 85 0 0 0 0  3 0 0  5 5 5  7 7 7  0 0 3  0 0 -3\n";
  const BvhData b = parse_bvh(text, "synthetic.bvh");
  CHECK(b.frame_time == Approx(0.0333333));
  const Clip c = clip_from_bvh(b);
  CHECK(c.skeleton.family == "generic");
  CHECK(c.skeleton.names == std::vector<std::string>{"root", "a1", "l1", "r1"});  // a3 then a2 dropped
  std::vector<std::string> contacts;
  for (int k : c.skeleton.contacts) contacts.push_back(c.skeleton.names[k]);
  CHECK(contacts == std::vector<std::string>{"l1", "r1"});  // the two lowest leaves
  CHECK(c.unit_scale == 0.01);                              // h = 40 > 20
}
