// BVH reader: a hand-written tokenizer over the whole file in memory (one read, no iostreams per value)
// and std::from_chars for the numbers, so a 2.5 MB file parses in a few milliseconds (bench/bench_bvh_parse).
// Robustness rules (issue 3): every error names file, line and problem; the hierarchy is parsed without
// recursion (deep nesting cannot overflow the stack) and at most kMaxBvhDepth deep; the file is read through
// io/input_file (regular files only, at most kMaxBvhBytes; UTF-16 named, a UTF-8 BOM skipped with a warning); buffers
// grow with the data actually read and are never sized from `Frames:` alone. Checked by tests/io/test_bvh_files.cpp and
// tests/io/test_bvh_fuzz.cpp.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "io/bvh.h"
#include "io/input_file.h"
#include "kernels/check.h"

namespace sb::io {

const char* channel_name(ChannelType c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  return names[static_cast<int>(c)];
}

bool BvhJoint::has_position_channels() const {
  return std::any_of(channels.begin(), channels.end(), [](ChannelType c) { return !is_rotation(c); });
}
int BvhJoint::rotation_channel_count() const {
  return static_cast<int>(std::count_if(channels.begin(), channels.end(), is_rotation));
}
EulerOrder BvhJoint::rotation_order() const {
  EulerOrder o;
  int n = 0, seen = 0;
  for (ChannelType c : channels)
    if (is_rotation(c)) {
      o.axes[n++] = channel_axis(c);
      seen |= 1 << channel_axis(c);
    }
  for (int a = 0; a < 3 && n < 3; ++a)
    if (!(seen & (1 << a))) o.axes[n++] = a;
  return o;
}

std::vector<std::vector<int>> BvhSkeleton::children() const {
  std::vector<std::vector<int>> ch(joints.size());
  for (size_t i = 1; i < joints.size(); ++i) ch[joints[i].parent].push_back(static_cast<int>(i));
  return ch;
}
int BvhSkeleton::find(const std::string& n) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == n) return static_cast<int>(i);
  return -1;
}

Eigen::Matrix3d joint_local_rotation(const BvhJoint& j, const double* f) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  for (size_t k = 0; k < j.channels.size(); ++k)
    if (is_rotation(j.channels[k])) R = R * axis_rotation(channel_axis(j.channels[k]), f[j.first_channel + k] * kDeg);
  return R;
}

Eigen::Vector3d joint_local_translation(const BvhJoint& j, const double* f) {
  Eigen::Vector3d t = j.offset;
  for (size_t k = 0; k < j.channels.size(); ++k)
    if (!is_rotation(j.channels[k])) t[channel_axis(j.channels[k])] = f[j.first_channel + k];
  return t;
}

std::vector<Eigen::Vector3d> bvh_world_positions(const BvhData& b) {
  const auto& js = b.skeleton.joints;
  const size_t J = js.size();
  std::vector<Eigen::Vector3d> out(static_cast<size_t>(b.frames) * J);
  std::vector<Eigen::Matrix3d> G(J);
  for (int t = 0; t < b.frames; ++t) {
    const double* f = b.frame(t);
    for (size_t i = 0; i < J; ++i) {
      const Eigen::Matrix3d R = joint_local_rotation(js[i], f);
      const Eigen::Vector3d tr = joint_local_translation(js[i], f);
      if (js[i].parent < 0) {
        G[i] = R;
        out[t * J + i] = tr;
      } else {
        const int p = js[i].parent;
        G[i] = G[p] * R;
        out[t * J + i] = out[t * J + p] + G[p] * tr;
      }
    }
  }
  return out;
}

namespace {

// Deepest accepted nesting of joints and End Sites (the deepest real rigs, hands and tails, are ~40).
constexpr int kMaxBvhDepth = 256;

// Cursor over the file text that knows its line number.
class Cursor {
 public:
  Cursor(std::string_view text, const std::string& path) : s_(text), path_(path) {}

  // Skips whitespace (any of space, tab, CR, LF, FF, VT), counting lines.
  void skip_space() {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == '\n')
        ++line_;
      else if (c != ' ' && c != '\t' && c != '\r' && c != '\f' && c != '\v')
        break;
      ++i_;
    }
  }
  bool at_end() {
    skip_space();
    return i_ >= s_.size();
  }
  // Next whitespace-separated token; empty at end of input.
  std::string_view token() {
    skip_space();
    const size_t b = i_;
    while (i_ < s_.size() && !is_space(s_[i_])) ++i_;
    return s_.substr(b, i_ - b);
  }
  // Rest of the current line's tokens joined by single spaces (joint names with spaces).
  std::string rest_of_line_tokens() {
    std::string out;
    while (true) {
      while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\r')) ++i_;
      if (i_ >= s_.size() || s_[i_] == '\n') break;
      if (s_[i_] == '{') break;  // "JOINT Name {" on one line
      const size_t b = i_;
      while (i_ < s_.size() && !is_space(s_[i_]) && s_[i_] != '{') ++i_;
      if (!out.empty()) out += ' ';
      out.append(s_.substr(b, i_ - b));
    }
    return out;
  }
  double number(const char* what) {
    const int ln = (skip_space(), line_);
    std::string_view t = token();
    if (t.empty()) fail(ln, "unexpected end of file while reading {}", what);
    return parse_number(t, ln, what);
  }
  double parse_number(std::string_view t, int ln, const char* what) const {
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (b < e && *b == '+') ++b;  // from_chars rejects a leading '+', which some exporters write
    if (b < e && *b == '-' && b != t.data()) fail(ln, "{}: expected a number, got '{}'", what, clip(t));  // "+-1"
    double v = 0;
    auto r = std::from_chars(b, e, v);
    if (r.ec == std::errc::result_out_of_range) fail(ln, "{} '{}' is out of range", what, t);
    if (r.ec != std::errc() || r.ptr != e) fail(ln, "{}: expected a number, got '{}'", what, clip(t));
    if (!std::isfinite(v)) fail(ln, "{} '{}' is not finite", what, t);
    // No unit or angle convention produces such magnitudes; they are corruption, and would overflow FK.
    if (std::abs(v) > 1e9) fail(ln, "{} '{}' is implausibly large (|value| > 1e9)", what, t);
    return v;
  }
  int line() const { return line_; }
  size_t pos() const { return i_; }
  std::string_view text() const { return s_; }
  void set(size_t i, int line) { i_ = i, line_ = line; }
  const std::string& path() const { return path_; }

  template <typename... A>
  [[noreturn]] void fail(int ln, const char* fmt_str, A&&... a) const {
    throw sb::Error(
        fmt::format("[bvh] {}:{}: {}", path_, ln, fmt::format(fmt::runtime(fmt_str), std::forward<A>(a)...)));
  }
  static std::string clip(std::string_view t) {
    return t.size() > 40 ? std::string(t.substr(0, 40)) + "..." : std::string(t);
  }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
  std::string_view s_;
  const std::string& path_;
  size_t i_ = 0;
  int line_ = 1;
};

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  return true;
}

std::string strip_namespace(const std::string& n) {
  const auto p = n.rfind(':');
  return p == std::string::npos ? n : n.substr(p + 1);
}

void parse_channel_list(Cursor& c, BvhJoint& j) {
  const int ln = (c.skip_space(), c.line());
  const double n = c.number("channel count");
  if (n != std::floor(n) || n < 0 || n > 6) c.fail(ln, "CHANNELS count must be 0..6, got {}", n);
  int seen = 0;
  for (int k = 0; k < static_cast<int>(n); ++k) {
    const int lk = (c.skip_space(), c.line());
    std::string_view t = c.token();
    int type = -1;
    for (int q = 0; q < 6; ++q)
      if (iequals(t, channel_name(static_cast<ChannelType>(q)))) type = q;
    if (type < 0) {
      if (t.empty()) c.fail(lk, "unexpected end of file in CHANNELS of '{}'", j.raw_name);
      c.fail(lk, "unknown channel '{}' in CHANNELS of '{}' (CHANNELS {} lists {} names?)", Cursor::clip(t), j.raw_name,
             static_cast<int>(n), k);
    }
    if (seen & (1 << type))
      c.fail(lk, "channel '{}' repeated in joint '{}'", channel_name(static_cast<ChannelType>(type)), j.raw_name);
    seen |= 1 << type;
    j.channels.push_back(static_cast<ChannelType>(type));
  }
}

Eigen::Vector3d parse_offset(Cursor& c) {
  Eigen::Vector3d o;
  for (int k = 0; k < 3; ++k) o[k] = c.number("OFFSET value");
  return o;
}

void expect_brace(Cursor& c, const char* after) {
  const int ln = (c.skip_space(), c.line());
  std::string_view t = c.token();
  if (t != "{") {
    if (t.empty()) c.fail(ln, "unexpected end of file after {}", after);
    c.fail(ln, "expected '{{' after {}, got '{}'", after, Cursor::clip(t));
  }
}

// HIERARCHY ... up to and including the closing brace of the root.
void parse_hierarchy(Cursor& c, BvhSkeleton& sk) {
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (t.empty()) c.fail(ln, "empty file (expected HIERARCHY)");
    if (!iequals(t, "HIERARCHY")) c.fail(ln, "expected HIERARCHY, got '{}'", Cursor::clip(t));
  }
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (!iequals(t, "ROOT")) c.fail(ln, "expected ROOT, got '{}'", t.empty() ? "end of file" : Cursor::clip(t));
  }
  // Explicit stack of open blocks: joint index, or -2 for an End Site block.
  struct Open {
    int joint;
    bool end_site;
    bool has_offset;
  };
  std::vector<Open> stack;
  // Real rigs nest a few dozen levels; the bound keeps a hostile file from making every consumer of the
  // tree (inspect's indented listing, FK chains) quadratic in its size.
  auto push = [&](Open o, int ln) {
    if (stack.size() >= static_cast<size_t>(kMaxBvhDepth))
      c.fail(ln, "the hierarchy is nested deeper than {} levels", kMaxBvhDepth);
    stack.push_back(o);
  };
  auto open_joint = [&](int parent, int ln) {
    BvhJoint j;
    j.raw_name = c.rest_of_line_tokens();
    if (j.raw_name.empty()) c.fail(ln, "joint without a name");
    j.name = strip_namespace(j.raw_name);
    j.parent = parent;
    j.line = ln;
    sk.joints.push_back(std::move(j));
    expect_brace(c, "the joint name");
    push({static_cast<int>(sk.joints.size()) - 1, false, false}, ln);
  };
  open_joint(-1, c.line());
  while (!stack.empty()) {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    Open& top = stack.back();
    if (t.empty()) c.fail(ln, "unexpected end of file inside the hierarchy (unclosed '{{')");
    if (t == "}") {
      if (!top.has_offset) {
        if (top.end_site) c.fail(ln, "End Site without OFFSET");
        c.fail(ln, "joint '{}' has no OFFSET", sk.joints[top.joint].raw_name);
      }
      stack.pop_back();
    } else if (iequals(t, "OFFSET")) {
      if (top.has_offset) c.fail(ln, "second OFFSET in one block");
      const Eigen::Vector3d o = parse_offset(c);
      if (top.end_site)
        sk.joints[top.joint].end_sites.push_back(o);
      else
        sk.joints[top.joint].offset = o;
      top.has_offset = true;
    } else if (iequals(t, "CHANNELS")) {
      if (top.end_site) c.fail(ln, "CHANNELS inside an End Site");
      BvhJoint& j = sk.joints[top.joint];
      if (!j.channels.empty()) c.fail(ln, "second CHANNELS line in joint '{}'", j.raw_name);
      parse_channel_list(c, j);
    } else if (iequals(t, "JOINT")) {
      if (top.end_site) c.fail(ln, "JOINT inside an End Site");
      open_joint(top.joint, ln);
    } else if (iequals(t, "End")) {
      if (top.end_site) c.fail(ln, "End Site inside an End Site");
      const int l2 = (c.skip_space(), c.line());
      std::string_view s = c.token();
      if (!iequals(s, "Site")) c.fail(l2, "expected 'Site' after 'End', got '{}'", Cursor::clip(s));
      expect_brace(c, "End Site");
      push({top.joint, true, false}, ln);
    } else if (iequals(t, "ROOT")) {
      c.fail(ln, "a second ROOT (only one skeleton per file is supported)");
    } else if (iequals(t, "MOTION")) {
      c.fail(ln, "MOTION before the hierarchy was closed (unbalanced braces)");
    } else {
      c.fail(ln, "unexpected '{}' in the hierarchy", Cursor::clip(t));
    }
  }
  sk.assign_columns();
}

}  // namespace

void BvhSkeleton::assign_columns() {
  int col = 0;
  for (auto& j : joints) {
    j.first_channel = col;
    col += static_cast<int>(j.channels.size());
  }
  num_channels = col;
}

BvhData parse_bvh(std::string_view text, const std::string& path, const BvhReadOptions& opt) {
  BvhData out;
  out.path = path;
  if (check_text_encoding(text, path, "bvh") == TextStart::utf8_bom) {
    text.remove_prefix(3);
    out.warnings.push_back(fmt::format("[bvh] {}: starts with a UTF-8 byte-order mark (skipped)", path));
  }
  Cursor c(text, path);
  parse_hierarchy(c, out.skeleton);

  // MOTION, Frames: N, Frame Time: t
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (t.empty()) c.fail(ln, "missing MOTION section (file ends after the hierarchy)");
    if (!iequals(t, "MOTION")) c.fail(ln, "expected MOTION after the hierarchy, got '{}'", Cursor::clip(t));
  }
  int frames_line = 0;
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (iequals(t, "Frames")) {
      const int l2 = (c.skip_space(), c.line());
      if (c.token() != ":") c.fail(l2, "expected ':' after 'Frames'");
    } else if (!iequals(t, "Frames:")) {
      c.fail(ln, "expected 'Frames:', got '{}'", t.empty() ? "end of file" : Cursor::clip(t));
    }
    frames_line = (c.skip_space(), c.line());
    const double n = c.number("frame count");
    if (n != std::floor(n) || n < 0 || n > 2e9)
      c.fail(frames_line, "frame count must be a non-negative integer, got {}", n);
    out.header_frames = static_cast<int>(n);
  }
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    const int l2 = (c.skip_space(), c.line());
    std::string_view t2 = c.token();
    if (!iequals(t, "Frame"))
      c.fail(ln, "expected 'Frame Time:', got '{}'", t.empty() ? "end of file" : Cursor::clip(t));
    if (iequals(t2, "Time")) {
      const int l3 = (c.skip_space(), c.line());
      if (c.token() != ":") c.fail(l3, "expected ':' after 'Frame Time'");
    } else if (!iequals(t2, "Time:")) {
      c.fail(l2, "expected 'Time:' after 'Frame', got '{}'", Cursor::clip(t2));
    }
    const int l4 = (c.skip_space(), c.line());
    std::string_view v = c.token();
    if (v.empty()) c.fail(l4, "missing Frame Time value");
    const double ft = c.parse_number(v, l4, "Frame Time");
    if (!(ft >= 1e-4 && ft <= 1.0)) c.fail(l4, "Frame Time {} s is outside [1e-4 s, 1 s]", ft);
    out.frame_time = ft;
  }

  // Data lines: one frame per non-empty line, exactly num_channels numbers each.
  const int C = out.skeleton.num_channels;
  if (C == 0) c.fail(frames_line, "no joint has CHANNELS: the file holds no motion");
  std::string_view s = c.text();
  size_t i = c.pos();
  int line = c.line();
  // Skip to the end of the Frame Time line: the first data line starts on the next line.
  while (i < s.size() && s[i] != '\n') {
    if (s[i] != ' ' && s[i] != '\t' && s[i] != '\r') c.fail(line, "unexpected text after the Frame Time value");
    ++i;
  }
  // Reserve from what the remaining bytes can hold at most (each value needs >= 2 bytes), not from the header.
  const size_t remaining = s.size() - i;
  const size_t cap = C > 0 ? remaining / 2 + 1 : 0;
  out.values.reserve(std::min(cap, static_cast<size_t>(out.header_frames) * static_cast<size_t>(C)));
  int data_lines = 0;
  bool truncated_last = false;
  int truncated_line = 0, truncated_count = 0;
  while (i < s.size()) {
    // i is at '\n' (end of previous line) or at start
    if (s[i] == '\n') {
      ++i;
      ++line;
    }
    size_t count = 0;
    const size_t line_start_values = out.values.size();
    while (i < s.size() && s[i] != '\n') {
      const char ch = s[i];
      if (ch == ' ' || ch == '\t' || ch == '\r' || ch == '\f' || ch == '\v') {
        ++i;
        continue;
      }
      size_t e = i;
      while (e < s.size() && s[e] != ' ' && s[e] != '\t' && s[e] != '\r' && s[e] != '\n' && s[e] != '\f' &&
             s[e] != '\v')
        ++e;
      std::string_view tok = s.substr(i, e - i);
      const double v = c.parse_number(tok, line, "motion value");
      ++count;
      if (count > static_cast<size_t>(C)) c.fail(line, "expected {} values, got more", C);
      out.values.push_back(v);
      i = e;
    }
    if (count == 0) continue;  // blank line (trailing newlines, stray CR)
    if (count != static_cast<size_t>(C)) {
      const bool at_eof = (i >= s.size()) || s.find_first_not_of(" \t\r\n\f\v", i) == std::string_view::npos;
      if (at_eof) {
        truncated_last = true;
        truncated_line = line;
        truncated_count = static_cast<int>(count);
        out.values.resize(line_start_values);
        break;
      }
      c.fail(line, "expected {} values, got {}", C, count);
    }
    ++data_lines;
  }
  if (truncated_last) {
    if (opt.strict) c.fail(truncated_line, "expected {} values, got {} (truncated file?)", C, truncated_count);
    out.warnings.push_back(fmt::format("[bvh] {}:{}: last line has {} of {} values (truncated file?); dropped", path,
                                       truncated_line, truncated_count, C));
  }
  if (data_lines != out.header_frames) {
    if (opt.strict)
      c.fail(frames_line, "Frames: says {} but {} data lines follow (use --lenient to load the smaller count)",
             out.header_frames, data_lines);
    out.warnings.push_back(fmt::format("[bvh] {}:{}: Frames: says {} but {} data lines follow; using {}", path,
                                       frames_line, out.header_frames, data_lines,
                                       std::min(data_lines, out.header_frames)));
  }
  out.frames = std::min(data_lines, out.header_frames);
  out.values.resize(static_cast<size_t>(out.frames) * C);
  if (out.frames < 1) c.fail(frames_line, "no frames of motion");
  return out;
}

BvhData read_bvh(const std::string& path, const BvhReadOptions& opt) {
  return parse_bvh(read_input_file(path, kMaxBvhBytes, "bvh", "a BVH file"), path, opt);
}

}  // namespace sb::io
