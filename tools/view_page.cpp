// The viewer page builder and the headless Chromium runner (tools/view_page.h, docs/viewer.md).
#include "tools/view_page.h"
#include "base/text.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <regex>

#include "base/check.h"
#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/contacts.h"
#include "io/fk.h"
#include "io/json.h"
#include "io/run_journal.h"
#include "model/eval/kinematic_metrics.h"
#include "model/infer/idmap.h"
#include "tools/cli.h"
#include "tools/output_writer.h"
#include "tools/signals.h"

namespace sb::cli {

namespace {

using io::json::Value;

bool is_file(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string read_text(const std::string& path, const char* who) {
  const std::vector<uint8_t> b = io::read_file_bytes(path, who);
  return std::string(b.begin(), b.end());
}

using text::base_name;

std::string stem_of(const std::string& p) {
  std::string b = base_name(p);
  const auto dot = b.find_last_of('.');
  if (dot != std::string::npos && dot > 0) b = b.substr(0, dot);
  for (char& c : b)
    if (c == ':' || c == ';') c = '_';
  return b;
}

// The three.js modules the page imports, by import-map specifier. three.module.js imports the core
// through a relative path, which a data: URL cannot resolve: it is rewritten to the bare "three/core".
struct Module {
  const char* specifier;
  const char* file;  // under node_modules/three/
};
const Module kModules[] = {
    {"three", "build/three.module.js"},
    {"three/core", "build/three.core.js"},
    {"three/addons/loaders/BVHLoader.js", "examples/jsm/loaders/BVHLoader.js"},
    {"three/addons/controls/OrbitControls.js", "examples/jsm/controls/OrbitControls.js"},
};

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

// Replaces the template's one marker `<!--@NAME@-->`; a template without it is not ours.
void fill(std::string& page, const std::string& name, const std::string& text, const std::string& verb) {
  const std::string marker = "<!--@" + name + "@-->";
  const auto p = page.find(marker);
  SB_CHECK(p != std::string::npos, "[{}] the viewer template has no {} marker", verb, marker);
  page.replace(p, marker.size(), text);
}

// JSON inside <script>: every '<' (only ever inside strings) becomes \u003c, so no "</script" or "<!--"
// can end or confuse the element.
std::string script_safe_json(const Value& v) { return replace_all(io::json::dump(v), "<", "\\u003c"); }

std::string pinned_three_version(const std::string& dir, const std::string& verb) {
  const std::string pkg = read_text(dir + "/package.json", verb.c_str());
  std::smatch m;
  SB_CHECK(std::regex_search(pkg, m, std::regex("\"three\"\\s*:\\s*\"([^\"]+)\"")),
           "[{}] {}/package.json does not pin three", verb, dir);
  return m[1];
}

std::string import_map(const std::string& dir, const std::string& verb) {
  Value imports = Value::object();
  for (const Module& mod : kModules) {
    const std::string path = dir + "/node_modules/three/" + mod.file;
    std::string text = read_text(path, verb.c_str());
    text = replace_all(text, "from './three.core.js'", "from 'three/core'");
    for (const char* rel : {"from './", "from \"./", "from '../", "from \"../", "import('./", "import(\"./"})
      SB_CHECK(text.find(rel) == std::string::npos,
               "[{}] {} imports a relative path ({}...) that the page cannot inline; the viewer is "
               "written for three {}: run npm ci --prefix {}",
               verb, path, rel, pinned_three_version(dir, verb), dir);
    imports.set(mod.specifier, "data:text/javascript;base64," + text::base64(text));
  }
  Value map = Value::object();
  map.set("imports", imports);
  return io::json::dump(map);
}

// The sidecar's map resolved to per-frame weights (the page draws them; it does not know the grammar).
Value blend_data(const std::string& verb, const std::string& path, const std::string& text) {
  Value side;
  try {
    side = io::json::parse(text);
  } catch (const sb::Error& e) {
    throw sb::Error(fmt::format("[{}] {}: {}", verb, path, e.message()));
  }
  try {
    const Value& names = side.at("model").at("motions");
    model::MapContext ctx;
    ctx.motions = static_cast<int64_t>(names.size());
    for (size_t k = 0; k < names.size(); ++k) ctx.names.push_back(names[k].as_string());
    const model::IdMap map = model::map_from_json(side.at("map"), ctx);
    const int64_t frames = side.at("frames").as_int();
    SB_CHECK(map.frames == frames, "the map has {} frames, the sidecar says frames = {}", map.frames, frames);
    Value b = Value::object();
    b.set("frames", frames);
    b.set("motions", map.motions);
    Value nv = Value::array();
    for (const auto& n : ctx.names) nv.push(n);
    b.set("names", nv);
    Value w = Value::array();
    for (double x : map.weights) w.push(std::round(x * 1e4) / 1e4);
    b.set("weights", w);
    // The switch points as the map gives them (the sidecar's own list comes from the same map).
    Value sw = Value::array();
    for (double at : map.switch_points()) {
      Value o = Value::object();
      o.set("at", at);
      sw.push(o);
    }
    b.set("switches", sw);
    const Value* mt = side.find("map_text");
    b.set("map_text", mt && mt->is_string() ? *mt : Value());
    return b;
  } catch (const sb::Error& e) {
    throw sb::Error(fmt::format("[{}] {}: not a usable skelblend sidecar: {}", verb, path, e.message()));
  }
}

// OUT.contacts.csv: "frame,NAME,..." then one row per frame.
Value contacts_data(const std::string& verb, const std::string& path, const std::string& text) {
  std::vector<std::string> lines;
  for (size_t p = 0; p < text.size();) {
    size_t e = text.find('\n', p);
    if (e == std::string::npos) e = text.size();
    std::string l = text.substr(p, e - p);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(l);
    p = e + 1;
  }
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  auto split = [](const std::string& l) {
    std::vector<std::string> f;
    size_t p = 0;
    for (;;) {
      const auto c = l.find(',', p);
      f.push_back(l.substr(p, c == std::string::npos ? std::string::npos : c - p));
      if (c == std::string::npos) return f;
      p = c + 1;
    }
  };
  SB_CHECK(!lines.empty(), "[{}] {}: empty contact CSV", verb, path);
  const auto head = split(lines[0]);
  SB_CHECK(head.size() >= 2 && head[0] == "frame", "[{}] {}:1: expected the header 'frame,JOINT,...', got '{}'", verb,
           path, lines[0]);
  std::vector<Value> cols(head.size() - 1, Value::array());
  for (size_t i = 1; i < lines.size(); ++i) {
    const auto f = split(lines[i]);
    SB_CHECK(f.size() == head.size(), "[{}] {}:{}: {} fields, the header has {}", verb, path, i + 1, f.size(),
             head.size());
    SB_CHECK(f[0] == std::to_string(i - 1), "[{}] {}:{}: expected frame {}, got '{}'", verb, path, i + 1, i - 1, f[0]);
    for (size_t c = 1; c < f.size(); ++c) {
      char* end = nullptr;
      const double v = std::strtod(f[c].c_str(), &end);
      SB_CHECK(!f[c].empty() && end && *end == '\0' && std::isfinite(v), "[{}] {}:{}: column {} '{}' is not a number",
               verb, path, i + 1, c + 1, f[c]);
      cols[c - 1].push(std::round(v * 1e3) / 1e3);
    }
  }
  Value joints = Value::array(), values = Value::array();
  for (size_t c = 1; c < head.size(); ++c) {
    joints.push(head[c]);
    values.push(std::move(cols[c - 1]));
  }
  Value d = Value::object();
  d.set("joints", joints);
  d.set("values", values);
  return d;
}

// Display values: 1e-7 m is far below anything a plot shows (the marks come from the exact values).
Value rounded(const std::vector<double>& v) {
  Value a = Value::array();
  for (double x : v) a.push(std::isfinite(x) ? std::round(x * 1e7) / 1e7 : 0.0);
  return a;
}

Value int_list(const std::vector<int>& v) {
  Value a = Value::array();
  for (int x : v) a.push(static_cast<int64_t>(x));
  return a;
}

Value quality_json(const MotionQuality& q) {
  Value o = Value::object();
  o.set("frame_time", q.frame_time);
  o.set("frames", static_cast<int64_t>(q.frames));
  o.set("velocity", rounded(q.velocity));
  o.set("acceleration", rounded(q.acceleration));
  o.set("jerk", rounded(q.jerk));
  o.set("jerk_marks", int_list(q.jerk_marks));
  Value feet = Value::array();
  for (const auto& f : q.feet) {
    Value fo = Value::object();
    fo.set("joint", f.joint);
    fo.set("slide_marks", int_list(f.slide_marks));
    feet.push(fo);
  }
  o.set("feet", feet);
  return o;
}

// The contact CSV's columns as labels of the clip's contacts, when every contact has its column and the
// rows are the clip's frames; otherwise none (FK labels are used).
std::optional<Eigen::MatrixXd> csv_labels(const io::Clip& clip, const Value& contacts) {
  const io::Skeleton& sk = clip.skeleton;
  Eigen::MatrixXd l(sk.num_contacts(), clip.motion.frames);
  for (int c = 0; c < sk.num_contacts(); ++c) {
    const std::string& name = sk.names[sk.contacts[c]];
    const Value* col = nullptr;
    for (size_t k = 0; k < contacts.at("joints").size(); ++k)
      if (contacts.at("joints")[k].as_string() == name) col = &contacts.at("values")[k];
    if (!col || static_cast<int>(col->size()) != clip.motion.frames) return std::nullopt;
    for (int t = 0; t < clip.motion.frames; ++t) l(c, t) = (*col)[static_cast<size_t>(t)].as_number();
  }
  return l;
}

// file:///abs/path with everything but unreserved characters and '/' percent-encoded.
std::string file_url(const std::string& path) {
  const std::string abs = std::filesystem::absolute(path).lexically_normal().string();
  std::string u = "file://";
  for (unsigned char c : abs) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~')
      u += static_cast<char>(c);
    else
      u += fmt::format("%{:02X}", c);
  }
  return u;
}

struct BrowserRun {
  int rc = -1;  // the exit status, -1 when it died of a signal or was stopped
  std::string out;
  bool timed_out = false;
};

// One headless Chromium run with networking off and the profile `profile`: in a process group of its own
// (its helper processes too), tracked by the run (io/run_journal.h) so that a signal to skelblend kills the
// whole group; the group is killed when the browser exits (no helper outlives it) and after `limit_s` seconds.
BrowserRun run_chromium(const std::string& verb, const std::string& exe, const std::string& profile,
                        const std::vector<std::string>& args, double limit_s) {
  std::vector<std::string> argv{exe,
                                "--headless",
                                "--no-sandbox",
                                "--disable-gpu",
                                "--enable-unsafe-swiftshader",
                                "--disable-quic",
                                "--no-first-run",
                                "--disable-background-networking",
                                "--disable-component-update",
                                "--disable-sync",
                                "--hide-scrollbars",
                                "--user-data-dir=" + profile};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargv;
  for (auto& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  int pipefd[2];
  SB_CHECK(::pipe2(pipefd, O_CLOEXEC) == 0, "[{}] cannot start headless Chromium: pipe: {}", verb,
           std::strerror(errno));
  const int null = ::open("/dev/null", O_RDWR | O_CLOEXEC);
  pid_t pid = -1;
  {
    // Forked and tracked under the run's lock: a signal's cleanup either comes first or finds the group.
    std::lock_guard<std::recursive_mutex> lock(io::run_mutex());
    pid = ::fork();
    if (pid == 0) {  // only async-signal-safe calls until exec
      ::setpgid(0, 0);
      reset_signals_in_child();
      ::dup2(null, 0);
      ::dup2(pipefd[1], 1);
      ::dup2(null, 2);
      ::execv(cargv[0], cargv.data());
      ::_exit(127);
    }
    if (pid > 0) {
      ::setpgid(pid, pid);  // also here, whichever of the two runs first
      io::track_process_group(pid);
    }
  }
  const int fork_errno = errno;
  ::close(pipefd[1]);
  if (null >= 0) ::close(null);
  if (pid < 0) {
    ::close(pipefd[0]);
    SB_FAIL("[{}] cannot start headless Chromium ({}): fork: {}", verb, exe, std::strerror(fork_errno));
  }
  BrowserRun r;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  bool exited = false, eof = false;
  int status = 0;
  while (!(exited && eof)) {
    pollfd pfd{pipefd[0], POLLIN, 0};
    if (!eof && ::poll(&pfd, 1, 50) > 0) {
      char buf[65536];
      const ssize_t n = ::read(pipefd[0], buf, sizeof buf);
      if (n > 0) r.out.append(buf, static_cast<size_t>(n));
      if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) eof = true;
    } else if (eof) {
      ::usleep(20000);
    }
    if (!exited) {
      // Exited but not reaped yet (WNOWAIT): its group id cannot be anybody else's while its helpers are killed.
      siginfo_t info{};
      if (::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid) {
        ::kill(-pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        exited = true;
      }
    }
    if (!(exited && eof) && std::chrono::steady_clock::now() > deadline) {
      ::kill(-pid, SIGKILL);
      if (!exited) ::waitpid(pid, &status, 0);
      exited = true;
      r.timed_out = true;
      break;
    }
  }
  io::untrack_process_group(pid);
  ::close(pipefd[0]);
  r.rc = !r.timed_out && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// An attribute of <body> in --dump-dom output. The serializer escapes '"' and '&' in values (not '<' or
// '>'), so the value runs to the next quote.
std::string body_attribute(const std::string& dom, const std::string& name) {
  const auto body = dom.find("<body");
  if (body == std::string::npos) return "";
  const std::string key = " " + name + "=\"";
  const auto p = dom.find(key, body);
  const auto tag_end = dom.find('\n', body);  // the body tag is serialized on one line
  if (p == std::string::npos || (tag_end != std::string::npos && p > tag_end)) return "";
  const auto q = dom.find('"', p + key.size());
  if (q == std::string::npos) return "";
  const std::string v = dom.substr(p + key.size(), q - p - key.size());
  return replace_all(replace_all(replace_all(v, "&quot;", "\""), "&lt;", "<"), "&amp;", "&");
}

}  // namespace

std::string viewer_dir(const std::string& verb) {
  std::string dir;
  if (const char* env = std::getenv("SKELBLEND_VIEWER_DIR"); env && *env) dir = env;
#ifdef SKELBLEND_VIEWER_SOURCE_DIR
  else
    dir = SKELBLEND_VIEWER_SOURCE_DIR;
#endif
  SB_CHECK(!dir.empty() && is_file(dir + "/page.html") && is_file(dir + "/viewer.js"),
           "[{}] the viewer files (page.html, viewer.js) are not in '{}'; set SKELBLEND_VIEWER_DIR to "
           "the source tree's viewer/ folder",
           verb, dir);
  const std::string want = pinned_three_version(dir, verb);
  const std::string pkg = dir + "/node_modules/three/package.json";
  SB_CHECK(is_file(pkg),
           "[{}] three.js is not installed ({} is missing): run `npm ci --prefix {}` "
           "(scripts/setup.sh does this)",
           verb, pkg, dir);
  std::smatch m;
  const std::string have_text = read_text(pkg, verb.c_str());
  const bool found = std::regex_search(have_text, m, std::regex("\"version\"\\s*:\\s*\"([^\"]+)\""));
  SB_CHECK(found && m[1] == want,
           "[{}] {}/node_modules holds three {}, package.json pins {}: run `npm "
           "ci --prefix {}`",
           verb, dir, found ? m[1].str() : "(unknown)", want, dir);
  return dir;
}

ViewMotion view_motion(const std::string& path, std::string text) {
  return {stem_of(path), base_name(path), std::move(text)};
}

// A motion file's BVH text: a BVH as read; an FBX, glTF or Collada file read by io/scene_reader and
// written as the BVH of the same skeleton and motion (the page plays every format through one parser).
static std::string motion_text(const std::string& path, const std::string& verb) {
  if (!io::is_scene_path(path)) return read_text(path, verb.c_str());
  return io::format_bvh(io::read_scene(path));
}

ViewSource read_view_source(const std::string& verb, const std::vector<std::string>& bvh_paths) {
  SB_CHECK(!bvh_paths.empty(), "[{}] no motion to show", verb);
  ViewSource src;
  for (const auto& p : bvh_paths) {
    ViewMotion m = view_motion(p, motion_text(p, verb));
    try {
      (void)io::parse_bvh(m.text, p);
    } catch (const sb::Error& e) {
      std::fprintf(stderr, "[%s] note: %s (the page shows this file's error)\n", verb.c_str(), e.message().c_str());
    }
    src.motions.push_back(std::move(m));
  }
  const OutputFiles f = output_files(bvh_paths[0], false);
  if (is_file(f.json)) {
    std::string text = read_text(f.json, verb.c_str());
    if (text.find("\"skelblend\"") != std::string::npos) {
      src.sidecar_path = f.json;
      src.sidecar = std::move(text);
    } else {
      std::fprintf(stderr, "[%s] note: %s is not a skelblend sidecar; no timeline\n", verb.c_str(), f.json.c_str());
    }
  }
  if (is_file(f.csv)) {
    src.contacts_path = f.csv;
    src.contacts = read_text(f.csv, verb.c_str());
  }
  const std::string raw = output_files(bvh_paths[0], true).raw;
  if (!src.sidecar_path.empty() && is_file(raw)) src.raw = view_motion(raw, motion_text(raw, verb));
  return src;
}

std::string build_view_page(const std::string& verb, const ViewSource& src, const std::string& dir) {
  Value data = Value::object();
  Value motions = Value::array();
  std::string title = "skelblend view:";
  data.set("blend", src.sidecar_path.empty() ? Value() : blend_data(verb, src.sidecar_path, src.sidecar));
  data.set("contacts", src.contacts_path.empty() ? Value() : contacts_data(verb, src.contacts_path, src.contacts));
  // Every motion as skelblend loads it (none where its reader or loader rejects it: the page shows why).
  std::vector<const ViewMotion*> shown;
  for (const auto& m : src.motions) shown.push_back(&m);
  if (src.raw) shown.push_back(&*src.raw);
  // The clips are loaded for the first motion (its landing frames) and, beside a sidecar, for all.
  const bool quality = !src.sidecar_path.empty();
  std::vector<std::optional<io::Clip>> clips;
  std::vector<int> statics;
  for (const ViewMotion* m : shown) {
    try {
      io::BvhData b = io::parse_bvh(m->text, m->file);
      statics.push_back(static_cast<int>(io::analyse_source(b, Eigen::Matrix3d::Identity()).collapsed.size()));
      if (quality || clips.empty())
        clips.emplace_back(io::clip_from_bvh(std::move(b)));
      else
        clips.emplace_back(std::nullopt);
    } catch (const sb::Error&) {
      if (statics.size() < clips.size() + 1) statics.push_back(0);
      clips.emplace_back(std::nullopt);
    }
  }
  // The quality curves beside a blend's sidecar: the sources are the other motions given with the
  // output's skeleton; the contact CSV labels the output (and its raw version), FK labels the rest.
  double p99 = std::nan("");
  Value qsources = Value::array();
  if (quality && clips[0]) {
    std::vector<const io::Clip*> srcs;
    for (size_t i = 1; i < src.motions.size(); ++i)
      if (clips[i] && clips[i]->skeleton.names == clips[0]->skeleton.names &&
          clips[i]->skeleton.parents == clips[0]->skeleton.parents) {
        srcs.push_back(&*clips[i]);
        qsources.push(src.motions[i].name);
      }
    if (!srcs.empty()) p99 = source_jerk_p99(srcs);
  }
  for (size_t i = 0; i < shown.size(); ++i) {
    const ViewMotion& m = *shown[i];
    Value o = Value::object();
    o.set("name", m.name);
    o.set("file", m.file);
    o.set("bvh", m.text);
    o.set("static_roots", static_cast<int64_t>(statics[i]));
    o.set("raw", src.raw && i + 1 == shown.size());
    const bool output = i == 0 || (src.raw && i + 1 == shown.size());
    std::optional<MotionQuality> q;
    if (clips[i] && (quality || i == 0)) {
      std::optional<Eigen::MatrixXd> labels;
      if (output && !data.at("contacts").is_null()) labels = csv_labels(*clips[i], data.at("contacts"));
      q = motion_quality(*clips[i], p99, labels ? &*labels : nullptr);
    }
    o.set("quality", q && quality ? quality_json(*q) : Value());
    // The frames where a foot contact starts (for the sheet's close-ups of the feet), at the clip's rate.
    Value feet = Value::array();
    if (q)
      for (const auto& f : q->feet) {
        Value fo = Value::object();
        fo.set("joint", f.joint);
        fo.set("starts", int_list(f.contact_starts));
        feet.push(fo);
      }
    o.set("feet", feet);
    o.set("clip_frame_time", q ? Value(q->frame_time) : Value());
    motions.push(o);
    title += " " + m.name;
  }
  data.set("motions", motions);
  if (quality) {
    Value qo = Value::object();
    qo.set("jerk_p99", std::isfinite(p99) ? Value(p99) : Value());
    qo.set("sources", qsources);
    qo.set("slide_speed", clips[0] ? Value(slide_speed(*clips[0])) : Value());
    data.set("quality", qo);
  } else {
    data.set("quality", Value());
  }

  const std::string script = read_text(dir + "/viewer.js", verb.c_str());
  SB_CHECK(script.find("</script") == std::string::npos,
           "[{}] {}/viewer.js contains '</script', which would end its element", verb, dir);
  std::string page = read_text(dir + "/page.html", verb.c_str());
  fill(page, "TITLE", replace_all(replace_all(replace_all(title, "&", "&amp;"), "<", "&lt;"), ">", "&gt;"), verb);
  fill(page, "STYLE", read_text(dir + "/viewer.css", verb.c_str()), verb);
  fill(page, "IMPORTMAP", import_map(dir, verb), verb);
  fill(page, "DATA", script_safe_json(data), verb);
  fill(page, "SCRIPT", script, verb);
  return page;
}

double slide_speed(const io::Clip& clip) { return 0.5 * clip.skeleton.contact_threshold / clip.motion.frame_time; }

MotionQuality motion_quality(const io::Clip& clip, double jerk_p99, const Eigen::MatrixXd* labels) {
  MotionQuality q;
  const io::Skeleton& sk = clip.skeleton;
  const io::FkResult fk = io::forward_kinematics(sk, clip.motion);
  const int T = fk.frames;
  q.frame_time = clip.motion.frame_time;
  q.frames = T;
  const model::SpeedCurves c = model::speed_curves(fk, model::l2_joints(sk, model::L2Joints::blend_code));
  auto row_mean = [](const Eigen::MatrixXd& m) {
    std::vector<double> v(static_cast<size_t>(m.cols()), 0.0);
    for (Eigen::Index t = 0; t < m.cols(); ++t) v[static_cast<size_t>(t)] = m.rows() ? m.col(t).mean() : 0.0;
    return v;
  };
  q.velocity = row_mean(c.velocity);
  q.acceleration = row_mean(c.acceleration);
  for (int t = 0; t + 3 < T; ++t) {
    q.jerk.push_back(model::peak_jerk(fk, {t, t + 1}));
    if (std::isfinite(jerk_p99) && q.jerk.back() > jerk_p99) q.jerk_marks.push_back(t);
  }
  const Eigen::MatrixXd fk_labels = labels ? Eigen::MatrixXd() : io::contact_labels(sk, fk);
  const Eigen::MatrixXd& l = labels ? *labels : fk_labels;
  const double slide = slide_speed(clip);
  for (int k = 0; k < sk.num_contacts(); ++k) {
    MotionQuality::Foot f;
    const int j = sk.contacts[k];
    f.joint = sk.names[j];
    for (int t = 1; t < T; ++t) {
      if (!(l(k, t) > 0.5)) continue;
      // Frame 0 is never labelled (SPEC §2), so a contact held from the start does not land at frame 1.
      if (t >= 2 && !(l(k, t - 1) > 0.5)) f.contact_starts.push_back(t);
      const Eigen::Vector3d d = fk.pos(t, j) - fk.pos(t - 1, j);
      if (std::hypot(d.x(), d.z()) / q.frame_time > slide) f.slide_marks.push_back(t);
    }
    q.feet.push_back(std::move(f));
  }
  return q;
}

double source_jerk_p99(const std::vector<const io::Clip*>& sources) {
  std::vector<double> all;
  for (const io::Clip* c : sources) {
    const io::FkResult fk = io::forward_kinematics(c->skeleton, c->motion);
    const std::vector<double> j = model::jerk_values(fk, {0, fk.frames});
    all.insert(all.end(), j.begin(), j.end());
  }
  return model::quantile(std::move(all), 0.99);
}

std::pair<int, int> parse_png_size(const std::string& text) {
  std::smatch m;
  if (!std::regex_match(text, m, std::regex("([0-9]{1,5})x([0-9]{1,5})")))
    throw UsageError(fmt::format("[view] --png-size expects WIDTHxHEIGHT in pixels (e.g. 1600x900), got '{}'", text));
  const int w = std::stoi(m[1]), h = std::stoi(m[2]);
  if (w < 320 || w > 8192 || h < 240 || h > 8192)
    throw UsageError(
        fmt::format("[view] --png-size {}: the width must be in 320..8192 and the height in 240..8192", text));
  return {w, h};
}

std::string view_page_path(const std::string& bvh_path) {
  const OutputFiles f = output_files(bvh_path, false);
  return f.json.substr(0, f.json.size() - 5) + ".html";
}

ViewPage make_view_page(const std::string& verb, const std::vector<std::string>& bvh_paths) {
  const std::string dir = viewer_dir(verb);
  const ViewSource src = read_view_source(verb, bvh_paths);
  return {build_view_page(verb, src, dir), src.motions.size(), !src.sidecar_path.empty(), !src.contacts_path.empty()};
}

std::optional<std::string> find_chromium() {
  if (const char* env = std::getenv("SKELBLEND_CHROMIUM"); env && *env) {
    if (::access(env, X_OK) == 0) return std::string(env);
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  const std::string dirs = path ? path : "/usr/bin:/bin";
  for (const char* name : {"chromium", "chromium-browser", "google-chrome", "google-chrome-stable"}) {
    for (size_t p = 0; p <= dirs.size();) {
      size_t e = dirs.find(':', p);
      if (e == std::string::npos) e = dirs.size();
      const std::string cand = (e > p ? dirs.substr(p, e - p) : ".") + "/" + name;
      if (is_file(cand) && ::access(cand.c_str(), X_OK) == 0) return cand;
      p = e + 1;
    }
  }
  return std::nullopt;
}

double chromium_time_limit(size_t page_bytes) {
  if (const char* env = std::getenv("SKELBLEND_CHROMIUM_TIMEOUT"); env && *env) {
    char* end = nullptr;
    const double v = std::strtod(env, &end);
    if (end && *end == '\0' && std::isfinite(v) && v > 0) return v;
  }
  return 30.0 + 10.0 * static_cast<double>(page_bytes) / (1024.0 * 1024.0);
}

ContactSheet render_contact_sheet(const std::string& verb, const std::string& html, const std::string& page_name,
                                  const SheetLayout& l) {
  const auto exe = find_chromium();
  SB_CHECK(exe.has_value(),
           "[{}] --png needs headless Chromium: install it (apt-get install -y chromium, or scripts/setup.sh) or set "
           "SKELBLEND_CHROMIUM",
           verb);
  // A private directory (tracked by the run: removed on every exit path, a signal's included) holds the
  // browser's profile, a copy of the page and the screenshot; the outputs themselves are written by the caller.
  char tmpl[] = "/tmp/skelblend_chromium_XXXXXX";
  std::string work;
  {
    std::lock_guard<std::recursive_mutex> lock(io::run_mutex());
    const char* d = ::mkdtemp(tmpl);
    SB_CHECK(d != nullptr, "[{}] cannot create a temporary browser directory: {}", verb, std::strerror(errno));
    work = d;
    io::track_temp_dir(work);
  }
  struct Remove {
    std::string dir;
    ~Remove() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
      io::untrack_temp(dir);
    }
  } remove{work};
  const std::string page = work + "/page.html", shot = work + "/sheet.png";  // Chromium picks PNG by the ending
  io::write_file_atomic(page, html, verb.c_str(), io::Replace::never);
  const double limit = chromium_time_limit(html.size());
  auto timed_out = [&](const char* what) {
    return fmt::format(
        "[{}] headless Chromium ({}) did not finish {} {} within {:.0f} s (the limit for a page of {:.1f} MiB: 30 s + "
        "10 s per MiB, or SKELBLEND_CHROMIUM_TIMEOUT); it was stopped and nothing was written",
        verb, *exe, what, page_name, limit, static_cast<double>(html.size()) / (1024.0 * 1024.0));
  };
  std::string url =
      file_url(page) + fmt::format("#sheet={}x{}&cell={}x{}", l.columns, l.rows, l.cell_width, l.cell_height);
  if (l.width > 0) url += fmt::format("&size={}x{}", l.width, l.height);
  // First the DOM: the page's status and the sheet's size; then the screenshot at exactly that size.
  const std::string budget = "--virtual-time-budget=20000";
  BrowserRun dom =
      run_chromium(verb, *exe, work + "/profile", {budget, "--window-size=800,600", "--dump-dom", url}, limit);
  if (dom.timed_out) throw sb::Error(timed_out("rendering"));
  const std::string status = body_attribute(dom.out, "data-status");
  SB_CHECK(dom.rc == 0 && !status.empty(), "[{}] headless Chromium ({}) did not render {} (exit {})", verb, *exe,
           page_name, dom.rc);
  SB_CHECK(status == "ready", "[{}] the page {} reports {}", verb, page_name, status);
  std::smatch m;
  const std::string size = body_attribute(dom.out, "data-sheet");
  SB_CHECK(std::regex_match(size, m, std::regex("(\\d+)x(\\d+)")), "[{}] the page {} gave no sheet size", verb,
           page_name);
  BrowserRun run = run_chromium(
      verb, *exe, work + "/profile",
      {budget, fmt::format("--window-size={},{}", m[1].str(), m[2].str()), "--screenshot=" + shot, url}, limit);
  if (run.timed_out) throw sb::Error(timed_out("the screenshot of"));
  SB_CHECK(run.rc == 0 && is_file(shot), "[{}] headless Chromium ({}) wrote no screenshot of {} (exit {})", verb, *exe,
           page_name, run.rc);
  const std::vector<uint8_t> png = io::read_file_bytes(shot, verb.c_str());
  return {std::string(png.begin(), png.end()), body_attribute(dom.out, "data-frame"), size,
          body_attribute(dom.out, "data-cell"), body_attribute(dom.out, "data-feet")};
}

}  // namespace sb::cli
