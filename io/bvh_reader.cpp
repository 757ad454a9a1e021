// BVH reader: a hand-written tokenizer and std::from_chars for the numbers, so a 2.5 MB file parses in a few
// milliseconds (bench/bench_bvh_parse). The file is streamed: the hierarchy and header are parsed from the
// first bytes (read on while they continue, at most io::limits::kMaxHierarchyBytes), then the frame lines
// are read in 1 MiB pieces and their numbers go straight into the frame array, so reading takes the
// decoded motion plus a piece (bench/bench_bvh_memory.cpp) and never the file's text.
// Robustness rules (issue 3): every error names file, line and problem; a NUL byte in the first bytes is
// refused at once (binary data, not text); the hierarchy is parsed without recursion and refuses what no
// model can hold (io/limits.h: depth, joint count, joint names); the file is read through io/input_file
// (regular files only, at most kMaxBvhBytes; UTF-16 named, a UTF-8 BOM skipped with a warning); buffers
// grow with the data actually read and are never sized from `Frames:` alone. Checked by
// tests/io/test_bvh_files.cpp, tests/io/test_bvh_fuzz.cpp and tests/io/test_bvh_limits.cpp.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <functional>

#include "base/check.h"
#include "io/bvh.h"
#include "io/input_file.h"
#include "io/limits.h"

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

Eigen::Matrix3d BvhData::local_rotation(int t, int j) const {
  if (rotations.empty()) return joint_local_rotation(skeleton.joints[static_cast<size_t>(j)], frame(t));
  return rotations[static_cast<size_t>(t) * skeleton.joints.size() + static_cast<size_t>(j)];
}

void fill_euler_channels(BvhData& b) {
  if (b.rotations.empty()) return;
  const auto& js = b.skeleton.joints;
  SB_CHECK(b.rotations.size() == static_cast<size_t>(b.frames) * js.size(),
           "[bvh] {}: {} rotations for {} frames of {} joints", b.path, b.rotations.size(), b.frames, js.size());
  for (int t = 0; t < b.frames; ++t)
    for (size_t j = 0; j < js.size(); ++j) {
      const BvhJoint& J = js[j];
      if (!J.rotation_channel_count()) continue;
      const Eigen::Vector3d e = matrix_to_euler(b.rotations[t * js.size() + j], J.rotation_order());
      double* f = b.frame(t) + J.first_channel;
      int m = 0;
      for (size_t k = 0; k < J.channels.size(); ++k)
        if (is_rotation(J.channels[k])) f[k] = e[m++];
    }
  std::vector<Eigen::Matrix3d>().swap(b.rotations);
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
      const Eigen::Matrix3d R = b.local_rotation(t, static_cast<int>(i));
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

namespace lim = sb::io::limits;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }  // no '\n'

template <typename... A>
[[noreturn]] void fail_at(const std::string& path, int ln, const char* fmt_str, A&&... a) {
  throw sb::Error(fmt::format("[bvh] {}:{}: {}", path, ln, fmt::format(fmt::runtime(fmt_str), std::forward<A>(a)...)));
}

// A token for a message: at most 40 bytes, control bytes escaped (a NUL cuts no message).
std::string clip(std::string_view t) { return lim::printable(t, 40); }

double parse_number(std::string_view t, const std::string& path, int ln, const char* what) {
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (b < e && *b == '+') ++b;  // from_chars rejects a leading '+', which some exporters write
  if (b < e && *b == '-' && b != t.data())
    fail_at(path, ln, "{}: expected a number, got '{}'", what, clip(t));  // "+-1"
  double v = 0;
  auto r = std::from_chars(b, e, v);
  if (r.ec == std::errc::result_out_of_range) fail_at(path, ln, "{} '{}' is out of range", what, clip(t));
  if (r.ec != std::errc() || r.ptr != e) fail_at(path, ln, "{}: expected a number, got '{}'", what, clip(t));
  if (!std::isfinite(v)) fail_at(path, ln, "{} '{}' is not finite", what, clip(t));
  // No unit or angle convention produces such magnitudes; they are corruption, and would overflow FK.
  if (std::abs(v) > lim::kMaxMagnitude)
    fail_at(path, ln, "{} '{}' is implausibly large (|value| > {:g})", what, clip(t), lim::kMaxMagnitude);
  return v;
}

// Thrown by the head's cursor when it reaches the end of the bytes read so far but not of the file: the
// caller reads more and parses the head again.
struct NeedMore {};

// Cursor over the head's text (hierarchy and header) that knows its line number. `complete`: the text
// is the whole file (else reaching its end asks for more, see NeedMore).
class Cursor {
 public:
  Cursor(std::string_view text, const std::string& path, bool complete) : s_(text), path_(path), complete_(complete) {}

  // Skips whitespace (any of space, tab, CR, LF, FF, VT), counting lines.
  void skip_space() {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == '\n')
        ++line_;
      else if (!is_blank(c))
        break;
      ++i_;
    }
    more_if_at_end();
  }
  // Next whitespace-separated token; empty at end of input.
  std::string_view token() {
    skip_space();
    const size_t b = i_;
    while (i_ < s_.size() && !is_space(s_[i_])) ++i_;
    more_if_at_end();
    return s_.substr(b, i_ - b);
  }
  // Rest of the current line's tokens joined by single spaces (joint names with spaces).
  std::string rest_of_line_tokens() {
    std::string out;
    while (true) {
      while (i_ < s_.size() && is_blank(s_[i_])) ++i_;
      more_if_at_end();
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
    return parse_number(t, path_, ln, what);
  }
  void more_if_at_end() const { more_if_at_end(i_); }
  void more_if_at_end(size_t i) const {
    if (i >= s_.size() && !complete_) throw NeedMore{};
  }
  int line() const { return line_; }
  size_t pos() const { return i_; }
  std::string_view text() const { return s_; }
  const std::string& path() const { return path_; }

  template <typename... A>
  [[noreturn]] void fail(int ln, const char* fmt_str, A&&... a) const {
    fail_at(path_, ln, fmt_str, std::forward<A>(a)...);
  }

 private:
  std::string_view s_;
  const std::string& path_;
  bool complete_;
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
      if (t.empty()) c.fail(lk, "unexpected end of file in CHANNELS of '{}'", lim::printable(j.raw_name));
      c.fail(lk, "unknown channel '{}' in CHANNELS of '{}' (CHANNELS {} lists {} names?)", clip(t),
             lim::printable(j.raw_name), static_cast<int>(n), k);
    }
    if (seen & (1 << type))
      c.fail(lk, "channel '{}' repeated in joint '{}'", channel_name(static_cast<ChannelType>(type)),
             lim::printable(j.raw_name));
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
    c.fail(ln, "expected '{{' after {}, got '{}'", after, clip(t));
  }
}

// HIERARCHY ... up to and including the closing brace of the root.
void parse_hierarchy(Cursor& c, BvhSkeleton& sk) {
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (t.empty()) c.fail(ln, "empty file (expected HIERARCHY)");
    if (!iequals(t, "HIERARCHY")) c.fail(ln, "expected HIERARCHY, got '{}'", clip(t));
  }
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (!iequals(t, "ROOT")) c.fail(ln, "expected ROOT, got '{}'", t.empty() ? "end of file" : clip(t));
  }
  // Explicit stack of open blocks: a joint's, or an End Site's (always the innermost, below its joint).
  struct Open {
    int joint;
    bool end_site;
    bool has_offset;
  };
  std::vector<Open> stack;
  // Real rigs nest a few dozen levels; the bound keeps a hostile file from making every consumer of the
  // tree (inspect's indented listing, FK chains) quadratic in its size. Joints count, End Sites do not:
  // a chain of kMaxDepth joints may end in its End Site.
  auto open_joint = [&](int parent, int ln) {
    if (stack.size() >= static_cast<size_t>(lim::kMaxDepth))
      c.fail(ln, "the hierarchy is nested deeper than {} levels of joints", lim::kMaxDepth);
    if (sk.joints.size() >= static_cast<size_t>(lim::kMaxSourceJoints))
      c.fail(ln, "more than {} joints (no model holds such a rig)", lim::kMaxSourceJoints);
    BvhJoint j;
    j.raw_name = c.rest_of_line_tokens();
    if (j.raw_name.empty()) c.fail(ln, "joint without a name");
    const std::string why = lim::joint_name_problem(j.raw_name);
    if (!why.empty()) c.fail(ln, "joint name '{}' {}", lim::printable(j.raw_name), why);
    j.name = strip_namespace(j.raw_name);
    j.parent = parent;
    j.line = ln;
    sk.joints.push_back(std::move(j));
    expect_brace(c, "the joint name");
    stack.push_back({static_cast<int>(sk.joints.size()) - 1, false, false});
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
        c.fail(ln, "joint '{}' has no OFFSET", lim::printable(sk.joints[top.joint].raw_name));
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
      if (!j.channels.empty()) c.fail(ln, "second CHANNELS line in joint '{}'", lim::printable(j.raw_name));
      parse_channel_list(c, j);
    } else if (iequals(t, "JOINT")) {
      if (top.end_site) c.fail(ln, "JOINT inside an End Site");
      open_joint(top.joint, ln);
    } else if (iequals(t, "End")) {
      if (top.end_site) c.fail(ln, "End Site inside an End Site");
      const int l2 = (c.skip_space(), c.line());
      std::string_view s = c.token();
      if (!iequals(s, "Site")) c.fail(l2, "expected 'Site' after 'End', got '{}'", clip(s));
      if (sk.joints[top.joint].end_sites.size() >= static_cast<size_t>(lim::kMaxEndSites))
        c.fail(ln, "joint '{}' has more than {} End Sites", lim::printable(sk.joints[top.joint].raw_name),
               lim::kMaxEndSites);
      expect_brace(c, "End Site");
      stack.push_back({top.joint, true, false});
    } else if (iequals(t, "ROOT")) {
      c.fail(ln, "a second ROOT (only one skeleton per file is supported)");
    } else if (iequals(t, "MOTION")) {
      c.fail(ln, "MOTION before the hierarchy was closed (unbalanced braces)");
    } else {
      c.fail(ln, "unexpected '{}' in the hierarchy", clip(t));
    }
  }
  sk.assign_columns();
}

// What comes before the first frame line.
struct Head {
  BvhSkeleton skeleton;
  int header_frames = 0, frames_line = 0;
  double frame_time = 0;
  size_t end = 0;  // offset of the '\n' that ends the Frame Time line (or the end of the text)
  int line = 0;    // the Frame Time line
};

// HIERARCHY ... MOTION, Frames: N, Frame Time: t and the rest of that line.
Head parse_head(Cursor& c) {
  Head h;
  parse_hierarchy(c, h.skeleton);
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (t.empty()) c.fail(ln, "missing MOTION section (file ends after the hierarchy)");
    if (!iequals(t, "MOTION")) c.fail(ln, "expected MOTION after the hierarchy, got '{}'", clip(t));
  }
  {
    const int ln = (c.skip_space(), c.line());
    std::string_view t = c.token();
    if (iequals(t, "Frames")) {
      const int l2 = (c.skip_space(), c.line());
      if (c.token() != ":") c.fail(l2, "expected ':' after 'Frames'");
    } else if (!iequals(t, "Frames:")) {
      c.fail(ln, "expected 'Frames:', got '{}'", t.empty() ? "end of file" : clip(t));
    }
    h.frames_line = (c.skip_space(), c.line());
    const double n = c.number("frame count");
    if (n != std::floor(n) || n < 0 || n > 2e9)
      c.fail(h.frames_line, "frame count must be a non-negative integer, got {}", n);
    h.header_frames = static_cast<int>(n);
  }
  {
    const int ln = (c.skip_space(), c.line());
    std::string t(c.token());  // a copy: the next token may be past the end of what is read so far
    const int l2 = (c.skip_space(), c.line());
    std::string_view t2 = c.token();
    if (!iequals(t, "Frame")) c.fail(ln, "expected 'Frame Time:', got '{}'", t.empty() ? "end of file" : clip(t));
    if (iequals(t2, "Time")) {
      const int l3 = (c.skip_space(), c.line());
      if (c.token() != ":") c.fail(l3, "expected ':' after 'Frame Time'");
    } else if (!iequals(t2, "Time:")) {
      c.fail(l2, "expected 'Time:' after 'Frame', got '{}'", clip(t2));
    }
    const int l4 = (c.skip_space(), c.line());
    std::string_view v = c.token();
    if (v.empty()) c.fail(l4, "missing Frame Time value");
    const double ft = parse_number(v, c.path(), l4, "Frame Time");
    if (!(ft >= 1e-4 && ft <= 1.0)) c.fail(l4, "Frame Time {} s is outside [1e-4 s, 1 s]", ft);
    h.frame_time = ft;
  }
  if (h.skeleton.num_channels == 0) c.fail(h.frames_line, "no joint has CHANNELS: the file holds no motion");
  // The rest of the Frame Time line: the first data line starts on the next line.
  std::string_view s = c.text();
  size_t i = c.pos();
  while (i < s.size() && s[i] != '\n') {
    if (s[i] != ' ' && s[i] != '\t' && s[i] != '\r') c.fail(c.line(), "unexpected text after the Frame Time value");
    ++i;
  }
  c.more_if_at_end(i);
  h.end = i;
  h.line = c.line();
  return h;
}

// The frame lines, fed in pieces: every number goes straight into `values` (no token strings, no line
// buffers). One frame per non-empty line, exactly C numbers each; lines past the header's count are
// checked and counted but not kept (the smaller count is what a lenient read loads, and a strict one
// fails). A short line is an error unless only white space follows it (a truncated last line).
class FrameReader {
 public:
  FrameReader(const std::string& path, int C, int header_frames, int line, std::vector<double>& values)
      : path_(path), C_(C), header_(header_frames), line_(line), values_(values) {}

  // Parses what `d` holds; returns how many bytes it used (a number cut at the end of `d` is left for the
  // next piece unless `last`).
  size_t feed(std::string_view d, bool last) {
    size_t i = 0;
    const size_t n = d.size();
    while (i < n) {
      const char ch = d[i];
      if (ch == '\n') {
        end_line();
        ++line_;
        ++i;
        continue;
      }
      if (is_blank(ch)) {
        ++i;
        continue;
      }
      size_t e = i;
      while (e < n && !is_space(d[e])) ++e;
      if (e == n && !last) {
        // No number is this long: the file is not BVH text (and the piece would grow without bound).
        if (e - i > kMaxToken)
          fail_at(path_, line_, "motion value: expected a number, got '{}'", clip(d.substr(i, e - i)));
        return i;
      }
      value(d.substr(i, e - i));
      i = e;
    }
    return n;
  }

  // After the last piece: the truncated-last-line and Frames: rules; returns the frames kept.
  int finish(const BvhReadOptions& opt, int frames_line, std::vector<std::string>& warnings) {
    end_line();
    if (pending_line_) {
      if (opt.strict) fail_at(path_, pending_line_, "expected {} values, got {} (truncated file?)", C_, pending_count_);
      warnings.push_back(fmt::format("[bvh] {}:{}: last line has {} of {} values (truncated file?); dropped", path_,
                                     pending_line_, pending_count_, C_));
    }
    if (data_lines_ != header_) {
      if (opt.strict)
        fail_at(path_, frames_line,
                "Frames: says {} but {} data lines follow (use --lenient to load the smaller count)", header_,
                data_lines_);
      warnings.push_back(fmt::format("[bvh] {}:{}: Frames: says {} but {} data lines follow; using {}", path_,
                                     frames_line, header_, data_lines_, std::min(data_lines_, header_)));
    }
    const int frames = std::min(data_lines_, header_);
    values_.resize(static_cast<size_t>(frames) * static_cast<size_t>(C_));
    if (frames < 1) fail_at(path_, frames_line, "no frames of motion");
    return frames;
  }

 private:
  static constexpr size_t kMaxToken = 4096;

  void value(std::string_view tok) {
    if (pending_line_) fail_at(path_, pending_line_, "expected {} values, got {}", C_, pending_count_);
    const double v = parse_number(tok, path_, line_, "motion value");
    if (++count_ > C_) fail_at(path_, line_, "expected {} values, got more", C_);
    if (data_lines_ < header_) {
      values_.push_back(v);
      ++pushed_;
    }
  }
  void end_line() {
    if (count_ == 0) return;  // blank line (trailing newlines, stray CR)
    if (count_ != C_) {
      // Either the truncated last line (only white space follows) or an error (at the next number).
      pending_line_ = line_;
      pending_count_ = count_;
      values_.resize(values_.size() - pushed_);
    } else {
      ++data_lines_;
    }
    count_ = pushed_ = 0;
  }

  const std::string& path_;
  const int C_, header_;
  int line_;
  std::vector<double>& values_;
  int count_ = 0, data_lines_ = 0, pending_line_ = 0, pending_count_ = 0;
  size_t pushed_ = 0;
};

// The bytes of a BVH text, in pieces: `more(buf, n)` appends up to n bytes to buf, 0 at the end.
using ReadMore = std::function<size_t(std::string& buf, size_t n)>;

// NUL bytes never occur in text: the first one (from `from` on) makes the file binary data, refused at once.
void check_no_nul(const std::string& head, size_t from, const std::string& path) {
  const size_t z = head.find('\0', from);
  if (z == std::string::npos) return;
  const int line = 1 + static_cast<int>(std::count(head.begin(), head.begin() + static_cast<long>(z), '\n'));
  const size_t b = head.rfind('\n', z) == std::string::npos ? 0 : head.rfind('\n', z) + 1;
  const size_t e = std::min(head.find('\n', z), b + 40);
  fail_at(path, line, "a NUL byte (at offset {}, in '{}'): binary data, not BVH text", z,
          lim::printable(std::string_view(head).substr(b, e - b), 40));
}

BvhData read_pieces(const ReadMore& more, uint64_t size, const std::string& path, const BvhReadOptions& opt) {
  BvhData out;
  out.path = path;
  constexpr size_t kFirst = size_t{64} << 10, kPiece = size_t{1} << 20;
  std::string head;
  bool eof = false;
  auto fill = [&](size_t n) {
    const size_t from = head.size();
    while (!eof && head.size() < from + n) eof = more(head, from + n - head.size()) == 0;
  };
  fill(kFirst);
  size_t skip = 0;
  if (check_text_encoding(head, path, "bvh") == TextStart::utf8_bom) {
    skip = 3;
    out.warnings.push_back(fmt::format("[bvh] {}: starts with a UTF-8 byte-order mark (skipped)", path));
  }
  check_no_nul(head, 0, path);
  Head h;
  while (true) {
    try {
      Cursor c(std::string_view(head).substr(skip), path, eof);
      h = parse_head(c);
      break;
    } catch (const NeedMore&) {}
    SB_CHECK(head.size() < lim::kMaxHierarchyBytes,
             "[bvh] {}: no frame data within the first {} MiB (a BVH hierarchy and header are at most that)", path,
             lim::kMaxHierarchyBytes >> 20);
    const size_t from = head.size();
    fill(std::min(head.size(), lim::kMaxHierarchyBytes - head.size()));
    check_no_nul(head, from, path);
  }
  out.skeleton = std::move(h.skeleton);
  out.header_frames = h.header_frames;
  out.frame_time = h.frame_time;
  const int C = out.skeleton.num_channels;
  const size_t start = skip + h.end;
  // Reserve from what the remaining bytes can hold at most (each value needs >= 2 bytes), not from the header.
  const uint64_t remaining = size > start ? size - start : 0;
  out.values.reserve(static_cast<size_t>(
      std::min<uint64_t>(remaining / 2 + 1, static_cast<uint64_t>(out.header_frames) * static_cast<uint64_t>(C))));
  FrameReader fr(path, C, out.header_frames, h.line, out.values);
  std::string buf = head.substr(start);
  std::string().swap(head);
  size_t used = fr.feed(buf, eof);
  while (!eof) {
    buf.erase(0, used);
    eof = more(buf, kPiece) == 0;
    used = fr.feed(buf, eof);
  }
  out.frames = fr.finish(opt, h.frames_line, out.warnings);
  return out;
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
  size_t at = 0;
  return read_pieces(
      [&](std::string& buf, size_t n) {
        const size_t k = std::min(n, text.size() - at);
        buf.append(text.substr(at, k));
        at += k;
        return k;
      },
      text.size(), path, opt);
}

BvhData read_bvh(const std::string& path, const BvhReadOptions& opt) {
  InputFile f(path, kMaxBvhBytes, "bvh", "a BVH file");
  return read_pieces([&](std::string& buf, size_t n) { return f.read_some(buf, n); }, f.size(), path, opt);
}

}  // namespace sb::io
