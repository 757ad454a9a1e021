// Flags shared by every verb that reads clips through io::load_clip (inspect, convert, train, crossfade,
// eval): --lenient, --family, --joints, --contacts, --contact-threshold, --contact-order, --scale, --fps,
// --from/--to, --up-axis, and for FBX/glTF/Collada files --skeleton and --take. One place so the verbs
// agree on names and meanings.
#pragma once
#include <cmath>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "io/clip.h"
#include "tools/cli.h"

namespace sb::cli {

struct MotionFlags {
  bool lenient = false;
  std::string family = "auto";
  std::vector<std::string> joints, contacts;  // repeatable, each may be comma-separated
  std::optional<std::string> contact_threshold, scale, fps, from, to, up_axis, contact_order;
  std::string skeleton, take;  // scene files: which skeleton and animation (empty: the default)

  void declare(Args& a) {
    a.flag("lenient", &lenient)
        .option("family", &family)
        .repeated("joints", &joints)
        .repeated("contacts", &contacts)
        .option("contact-threshold", &contact_threshold)
        .option("contact-order", &contact_order)
        .option("scale", &scale)
        .option("fps", &fps)
        .option("from", &from)
        .option("to", &to)
        .option("up-axis", &up_axis)
        .option("skeleton", &skeleton)
        .option("take", &take);
    // Each value checked as the option table checks train's (one rule, one message, before any file is read).
    a.check("family", option_value("skeleton_family"))
        .check("contact-threshold", option_value("contact_threshold"))
        .check("contact-order", option_value("contact_order"))
        .check("scale", option_value("unit_scale"))
        .check("fps", one_of({"30", "auto", "ganimator", "native"}))
        .check("from", number_in(0, 1e9))
        .check("to", number_in(0, 1e9))
        .check("up-axis", option_value("up_axis"));
  }

  static std::vector<std::string> split(const std::vector<std::string>& in) {
    std::vector<std::string> out;
    for (const auto& s : in) {
      std::stringstream ss(s);
      std::string item;
      while (std::getline(ss, item, ','))
        if (!item.empty()) out.push_back(item);
    }
    return out;
  }
  static double number(const std::string& flag, const std::string& v) {
    char* end = nullptr;
    const double d = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !std::isfinite(d))
      throw UsageError(fmt::format("[motion] --{} expects a number, got '{}'", flag, v));
    return d;
  }

  io::LoadOptions options() const {
    io::LoadOptions o;
    o.read.strict = !lenient;
    o.scene = {skeleton, take};
    o.select.family = family;
    o.select.joints = split(joints);
    o.select.contacts = split(contacts);
    if (contact_threshold && *contact_threshold != "auto")
      o.select.contact_threshold = number("contact-threshold", *contact_threshold);
    if (contact_order) {
      if (*contact_order == "ganimator")
        o.select.contact_order = io::ContactOrder::ganimator;
      else if (*contact_order == "blend_code")
        o.select.contact_order = io::ContactOrder::blend_code;
      else
        throw UsageError("[motion] --contact-order must be ganimator or blend_code, got '" + *contact_order + "'");
    }
    if (scale) o.unit_scale = *scale;
    if (fps) {
      if (*fps != "30" && *fps != "auto" && *fps != "ganimator" && *fps != "native")
        throw UsageError("[motion] --fps must be 30 (auto), ganimator or native, got '" + *fps + "'");
      o.fps_mode = io::parse_fps_mode(*fps);
    }
    if (from) o.from_s = number("from", *from);
    if (to) o.to_s = number("to", *to);
    if (up_axis) {
      if (*up_axis != "y" && *up_axis != "z")
        throw UsageError("[motion] --up-axis must be y or z, got '" + *up_axis + "'");
      o.up_axis = (*up_axis)[0];
    }
    return o;
  }

  static constexpr const char* help =
      "  --lenient               accept a Frames: count that disagrees with the data (uses the smaller, warns)\n"
      "  --family NAME           auto (default) | generic | mixamo24 | cmu31 | cmu25 | bandai21 | elephant40 | crab56\n"
      "  --joints A,B,...        keep exactly these joints (ancestor-closed)\n"
      "  --contacts A,B,...      contact joints (default: the family's)\n"
      "  --contact-threshold M   contact speed threshold in m/frame (default: the family's, 0.018)\n"
      "  --contact-order O       ganimator (default) | blend_code\n"
      "  --scale S               auto (default) | ganimator | metres per file unit\n"
      "  --fps MODE              30 = auto (default) | ganimator | native\n"
      "  --from S, --to S        trim the source clip to [S, S] seconds\n"
      "  --up-axis A             y (default) | z\n"
      "  --skeleton NAME         FBX/glTF/Collada: the skeleton to read (default: the one with most joints)\n"
      "  --take NAME             FBX/glTF/Collada: the animation to read (default: the first)\n";
};

}  // namespace sb::cli
