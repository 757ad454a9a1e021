// `skelblend view` and the verbs' --view in a real browser: the generated page is opened by headless
// Chromium with networking off, and the page's data-* contract (viewer/viewer.js) is read back through
// --dump-dom: status, joint and frame counts (against skelblend's own BVH reader), the pixel statistics of
// the canvas after seeking, and the error a malformed BVH gives. The screenshot is checked to be a real
// PNG of the window's size. Without chromium or the npm modules the tests skip with the reason (CI=true
// fails instead). Tagged [slow]: each browser run takes seconds.
#include <sys/wait.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "base/text.h"
#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/contacts.h"
#include "io/fk.h"
#include "io/gltf_writer.h"
#include "io/json.h"
#include "model/eval/kinematic_metrics.h"
#include "model/file/model_file.h"
#include "model/train/trainer.h"
#include "model/train/training_set.h"
#include "support/cli.h"
#include "support/data.h"
#include "tools/clip_arg.h"

using namespace sb;
using sb::test::run_cli;
using sb::test::slurp;
using sb::test::temp_dir;

namespace {

std::string viewer_dir() { return std::string(SKELBLEND_SOURCE_DIR) + "/viewer"; }

std::string find_chromium() {
  if (const char* e = std::getenv("SKELBLEND_CHROMIUM"); e && *e) return e;
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"})
    if (io::path_exists(p)) return p;
  return "";
}

// Why the browser tests cannot run here ("" when they can).
std::string viewer_missing_reason() {
  if (find_chromium().empty()) return "no chromium (apt-get install -y chromium, or scripts/setup.sh)";
  if (!io::path_exists(viewer_dir() + "/node_modules/three/package.json"))
    return "three.js not installed (npm ci --prefix " + viewer_dir() + ", or scripts/setup.sh)";
  return "";
}

#define SB_REQUIRE_VIEWER()                                                              \
  do {                                                                                   \
    const std::string why = viewer_missing_reason();                                     \
    if (!why.empty()) {                                                                  \
      if (::sb::test::in_ci()) FAIL("CI=true but the viewer cannot be tested: " << why); \
      WARN("skipped: " << why);                                                          \
      return;                                                                            \
    }                                                                                    \
  } while (0)

struct Page {
  std::string dom;
  std::string attr(const std::string& name) const {
    const auto body = dom.find("<body");
    if (body == std::string::npos) return "";
    const std::string key = " " + name + "=\"";
    const auto p = dom.find(key, body), eol = dom.find('\n', body);
    if (p == std::string::npos || p > eol) return "";
    const auto q = dom.find('"', p + key.size());
    return dom.substr(p + key.size(), q - p - key.size());
  }
  // One field of data-pixels ("width:W;height:H;background:N;m0:N;...").
  long pixels(const std::string& field) const {
    std::smatch m;
    const std::string s = attr("data-pixels");
    if (!std::regex_search(s, m, std::regex("(^|;)" + field + ":(\\d+)"))) return -1;
    return std::stol(m[2]);
  }
};

// The page in headless Chromium, networking disabled, a fresh profile; optionally a screenshot.
Page open_page(const std::string& html, const std::string& hash, const std::string& png = "") {
  const std::string profile = temp_dir();
  const std::string out = profile + "/dom.html";
  std::string cmd = "timeout 240 " + find_chromium() +
                    " --headless --no-sandbox --disable-gpu --enable-unsafe-swiftshader --disable-quic"
                    " --no-first-run --disable-background-networking --disable-component-update --disable-sync"
                    " --hide-scrollbars --user-data-dir=" +
                    profile + " --window-size=1000,800 --virtual-time-budget=10000 --dump-dom";
  if (!png.empty()) cmd += " --screenshot=" + png;
  cmd += " 'file://" + html + hash + "' >" + out + " 2>/dev/null";
  const int rc = std::system(cmd.c_str());
  Page p{slurp(out)};
  std::system(("rm -rf '" + profile + "'").c_str());
  INFO(cmd);
  REQUIRE(rc == 0);
  return p;
}

uint32_t be32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}

// A real PNG: signature, an IHDR of the expected size, and more bytes than a blank image compresses to.
void check_png(const std::string& path, uint32_t width, uint32_t height, size_t min_bytes) {
  const std::string png = slurp(path);
  INFO(path << ": " << png.size() << " bytes");
  REQUIRE(png.size() > 33);
  CHECK(png.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0);
  CHECK(png.compare(12, 4, "IHDR") == 0);
  CHECK(be32(png, 16) == width);
  CHECK(be32(png, 20) == height);
  CHECK(png.size() > min_bytes);
}

// One motion's projected box in one sheet cell (data-cells): its viewport in the cell and the screen box
// of its moving joints in that viewport (pixels, y down).
struct CellBox {
  int motion = 0;
  double vx = 0, vy = 0, vw = 0, vh = 0, x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};
std::vector<std::vector<CellBox>> cell_boxes(const Page& p) {
  std::vector<std::vector<CellBox>> cells;
  const std::string s = p.attr("data-cells");
  const std::regex box("m(\\d+)@(\\d+),(\\d+),(\\d+),(\\d+):([-0-9.e]+),([-0-9.e]+),([-0-9.e]+),([-0-9.e]+)");
  size_t at = 0;
  while (at <= s.size() && !s.empty()) {
    const size_t end = std::min(s.find(';', at), s.size());
    const std::string cell = s.substr(at, end - at);
    std::vector<CellBox> bs;
    for (auto it = std::sregex_iterator(cell.begin(), cell.end(), box); it != std::sregex_iterator(); ++it) {
      const std::smatch& m = *it;
      bs.push_back({std::stoi(m[1]), std::stod(m[2]), std::stod(m[3]), std::stod(m[4]), std::stod(m[5]),
                    std::stod(m[6]), std::stod(m[7]), std::stod(m[8]), std::stod(m[9])});
    }
    cells.push_back(bs);
    at = end + 1;
  }
  return cells;
}

// Pixels of motion k's colour in each sheet cell (data-cell-pixels).
std::vector<long> cell_pixels(const Page& p, int k) {
  std::vector<long> out;
  const std::string s = p.attr("data-cell-pixels");
  const std::regex re("(^|;|,)m" + std::to_string(k) + ":(\\d+)");
  for (auto it = std::sregex_iterator(s.begin(), s.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back(std::stol((*it)[2]));
  return out;
}

// The list after "KEY=" up to the next ':' or ';' in a data-quality entry of motion `name`.
std::string quality_list(const Page& p, const std::string& name, const std::string& key) {
  std::smatch m;
  const std::string s = p.attr("data-quality");
  if (!std::regex_search(s, m, std::regex("(^|;)" + name + ":jerk=([0-9,]*):slide=([0-9,]*)"))) return "?";
  return key == "jerk" ? m[2].str() : m[3].str();
}

std::string join_ints(const std::vector<int>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v[i]);
  return s;
}

// A copy of a BVH whose first frame-line value at `column` (a position channel) changes by `delta(t)`.
void write_shifted(const std::string& from, const std::string& to, int column,
                   const std::function<double(int, int)>& delta) {
  const std::string text = slurp(from);
  const size_t ft = text.find("Frame Time:");
  REQUIRE(ft != std::string::npos);
  size_t p = text.find('\n', ft) + 1;
  std::string out = text.substr(0, p);
  const int frames = std::stoi(text.substr(text.find("Frames:") + 7));
  for (int t = 0; t < frames; ++t) {
    const size_t e = text.find('\n', p);
    std::istringstream line(text.substr(p, e - p));
    std::string v;
    for (int c = 0; line >> v; ++c)
      out += (c ? " " : "") + (c == column ? fmt::format("{}", std::stod(v) + delta(t, frames)) : v);
    out += "\n";
    p = e + 1;
  }
  io::write_file_atomic(to, out);
}

std::string bandai_clip(const std::string& data, const std::string& name) {
  const std::string p = data + "/bandai-namco-1/" + name;
  return io::path_exists(p) ? p : "";
}

// The shared Bandai walk, or the test returns with a warning.
#define SB_REQUIRE_BANDAI_WALK(walk, data)                                             \
  const std::string walk = bandai_clip(data, "dataset-1_walk_normal_001.bvh");         \
  if (walk.empty()) {                                                                  \
    WARN("skipped: no bandai-namco-1/dataset-1_walk_normal_001.bvh under " << (data)); \
    return;                                                                            \
  }

std::string motions_entry(const std::string& name, const std::string& bvh_path) {
  const io::BvhData b = io::read_bvh(bvh_path);
  return name + ":" + std::to_string(b.skeleton.joints.size()) + ":" + std::to_string(b.frames);
}

}  // namespace

TEST_CASE("viewer: a page of real clips reports skelblend's joint and frame counts and draws each skeleton",
          "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  const std::string d = temp_dir();
  const std::string a = data + "/ganimator/Xia/normal.bvh";          // CMU 31 joints, End Sites
  const std::string b = data + "/ganimator/Joe/Walk-In-Circle.bvh";  // Mixamo 65 joints, ':' names
  const auto r = run_cli("view " + a + " " + b + " -o " + d + "/v.html");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("wrote " + d + "/v.html"));
  const std::string html = slurp(d + "/v.html");
  // The same inputs give the same bytes.
  REQUIRE(run_cli("view " + a + " " + b + " -o " + d + "/v2.html").rc == 0);
  CHECK(slurp(d + "/v2.html") == html);
  // Self-contained: the modules are inlined and the page's policy forbids every fetch.
  CHECK_THAT(html,
             Catch::Contains("default-src 'none'") && Catch::Contains("\"three\":\"data:text/javascript;base64,"));

  const Page p = open_page(d + "/v.html", "#frame=30", d + "/shot.png");
  INFO(p.dom.substr(0, 400));
  REQUIRE(p.attr("data-status") == "ready");
  CHECK(p.attr("data-motions") == motions_entry("normal", a) + ";" + motions_entry("Walk-In-Circle", b));
  CHECK(p.attr("data-frame") == "30");
  CHECK(p.attr("data-blend").empty());  // no sidecar beside normal.bvh
  // Not blank: mostly background, and both skeletons' colours are on the canvas.
  const long w = p.pixels("width"), h = p.pixels("height");
  REQUIRE(w > 0);
  CHECK(p.pixels("background") > w * h / 2);
  CHECK(p.pixels("background") < w * h);
  CHECK(p.pixels("m0") > 40);
  CHECK(p.pixels("m1") > 40);
  check_png(d + "/shot.png", 1000, 800, 20000);

  // Another frame is another pose: the same page, seeked elsewhere, reports it.
  const Page q = open_page(d + "/v.html", "#frame=200");
  REQUIRE(q.attr("data-status") == "ready");
  CHECK(q.attr("data-frame") == "200");
  CHECK(q.attr("data-pixels") != p.attr("data-pixels"));
}

TEST_CASE("viewer: a malformed BVH shows a readable error in the page", "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  const std::string d = temp_dir();
  // The shared malformed file: its header says 3069 frames, 3070 data lines follow.
  const std::string bad = data + "/_malformed/Boxing_Toes.bvh";
  auto r = run_cli("view " + data + "/ganimator/Xia/normal.bvh " + bad + " -o " + d + "/bad.html");
  REQUIRE(r.rc == 0);  // the page is written; it is the page that shows the error
  CHECK_THAT(r.err, Catch::Contains("Boxing_Toes.bvh") && Catch::Contains("the page shows"));
  Page p = open_page(d + "/bad.html", "#frame=0");
  INFO(p.dom.substr(0, 400));
  CHECK(p.attr("data-status") == "error: Boxing_Toes.bvh: line 3199: more frame lines than Frames: 3069");
  CHECK_THAT(p.dom, Catch::Contains("<div id=\"error\">skelblend viewer: Boxing_Toes.bvh: line 3199"));

  // A truncated frame line of a real clip: the line and the counts are named.
  std::string text = slurp(data + "/ganimator/Xia/proud.bvh");
  const auto last = text.find_last_of('\n', text.size() - 2);
  text = text.substr(0, text.find(' ', last + 1)) + "\n";
  io::write_file_atomic(d + "/cut.bvh", text);
  const int lines = static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  r = run_cli("view " + d + "/cut.bvh");
  REQUIRE(r.rc == 0);
  p = open_page(d + "/cut.html", "");
  CHECK(p.attr("data-status") ==
        "error: cut.bvh: line " + std::to_string(lines) + ": frame 325 has 1 values, the hierarchy has 96 channels");
}

TEST_CASE("viewer: view --png writes the contact sheet the page draws", "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  const std::string d = temp_dir();
  const std::string a = data + "/ganimator/Xia/normal.bvh";
  auto r = run_cli("view " + a + " -o " + d + "/s.html --png " + d +
                   "/s.png --columns 3 --rows 2 --cell-width 200 "
                   "--cell-height 150");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("contact sheet of 600x450 px, 3 x 2 frames of 200x150 px") &&
                        Catch::Contains("(0,72,144,215,287,359), feet at contact frames"));
  check_png(d + "/s.png", 600, 450, 10000);  // the cells and a row of the feet's close-ups
  // --png-size sets the whole sheet; the cells fill it.
  r = run_cli("view " + a + " -o " + d + "/z.html --png " + d + "/z.png --png-size 900x500");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("contact sheet of 900x500 px, 4 x 2 frames of 225x166 px"));
  check_png(d + "/z.png", 900, 500, 10000);
  for (const char* bad : {"900", "900x", "x500", "-900x500", "900x500x2", "100x500", "900x99999"}) {
    r = run_cli("view " + a + " -o " + d + "/y.html --png " + d + "/y.png --png-size " + bad);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Catch::Contains("[view] --png-size"));
  }
  r = run_cli("view " + a + " -o " + d + "/y.html --png " + d + "/y.png --png-size 900x500 --cell-width 100");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("cannot be combined with --cell-width"));
  CHECK_FALSE(io::path_exists(d + "/y.html"));
  // Never overwritten without --force (neither the page nor the sheet), and the message says so.
  r = run_cli("view " + a + " -o " + d + "/s.html --png " + d + "/t.png");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains(d + "/s.html exists; pass --force"));
  CHECK_FALSE(io::path_exists(d + "/t.png"));
  // A page that reports an error makes --png fail with the page's message, and no sheet is left.
  r = run_cli("view " + data + "/_malformed/Boxing_Toes.bvh -o " + d + "/m.html --png " + d + "/m.png");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("reports error: Boxing_Toes.bvh: line 3199"));
  CHECK_FALSE(io::path_exists(d + "/m.png"));
  CHECK_FALSE(io::path_exists(d + "/m.html"));  // page and sheet land together or not at all
}

TEST_CASE("viewer: view says what to run when three.js is missing", "[viewer]") {
  SB_REQUIRE_DATA(data);
  const std::string d = temp_dir();
  for (const char* f : {"page.html", "viewer.js", "viewer.css", "package.json"})
    io::write_file_atomic(d + "/" + f, slurp(viewer_dir() + "/" + f));
  // The viewer's own files without node_modules, as on a fresh clone before npm ci.
  const std::string cmd = "SKELBLEND_VIEWER_DIR=" + d + " " + std::string(SKELBLEND_BINARY) + " view " + data +
                          "/ganimator/Xia/normal.bvh -o " + d + "/v.html 2>" + d + "/err.txt";
  const int st = std::system(cmd.c_str());
  CHECK(WEXITSTATUS(st) == 1);
  CHECK_THAT(slurp(d + "/err.txt"),
             Catch::Contains("three.js is not installed") && Catch::Contains("run `npm ci --prefix " + d + "`"));
  CHECK_FALSE(io::path_exists(d + "/v.html"));
}

TEST_CASE("viewer: blend --view writes a page with the id map's timeline and the foot contacts", "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  const std::string d = temp_dir();
  // A tiny two-motion model (the verbs' plumbing is under test, not the quality).
  model::Options o = model::Options::preset("quick");
  o.set("iterations", "2");
  o.set("stages", "2");
  o.set("group_size", "1");
  o.set("critic_steps", "1");
  model::Trainer tr(model::load_training_motions({cli::parse_clip_arg(data + "/ganimator/Xia/normal.bvh@0:40"),
                                                  cli::parse_clip_arg(data + "/ganimator/Xia/proud.bvh@0:36")},
                                                 o, false),
                    o);
  tr.train({}, {}, {});
  model::save_model(d + "/m.skb", tr);

  const std::string blend =
      "blend " + d + "/m.skb --map 0:20,ramp:10,1:20 -o " + d + "/b.bvh --view --keep-raw --set foot_fix_iters=5";
  auto r = run_cli(blend);
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out,
             Catch::Contains("wrote " + d + "/b.html: viewer page, 1 motion(s), id-map timeline, foot contacts"));
  const Page p = open_page(d + "/b.html", "#frame=25");
  INFO(p.dom.substr(0, 400));
  REQUIRE(p.attr("data-status") == "ready");
  CHECK(p.attr("data-motions") == motions_entry("b", d + "/b.bvh"));
  CHECK(p.attr("data-blend") == "50:2:25");  // 50 frames, K = 2, the ramp's switch point at 20 + 10/2
  // Every contact column of the CSV is a joint of the exported rig, highlighted on the feet.
  const std::string csv = slurp(d + "/b.contacts.csv");
  std::string header = csv.substr(6, csv.find('\n') - 6);
  CHECK(p.attr("data-contacts") == header);
  CHECK(p.pixels("m0") > 20);
  // The quality curves of the output (no sources given: no jerk threshold), and the raw output beside it
  // on request.
  CHECK(p.attr("data-quality-p99") == "none");
  CHECK(quality_list(p, "b", "jerk").empty());
  const Page raw = open_page(d + "/b.html", "#frame=25&raw=1");
  REQUIRE(raw.attr("data-status") == "ready");
  CHECK(raw.attr("data-motions") == motions_entry("b", d + "/b.bvh") + ";" + motions_entry("b.raw", d + "/b.raw.bvh"));
  CHECK(quality_list(raw, "b.raw", "slide") != "?");

  // --view is an output like the others: never overwritten without --force (and nothing else is written).
  std::remove((d + "/b.bvh").c_str());
  std::remove((d + "/b.json").c_str());
  std::remove((d + "/b.contacts.csv").c_str());
  std::remove((d + "/b.raw.bvh").c_str());
  r = run_cli(blend);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains(d + "/b.html exists; pass --force"));
  CHECK_FALSE(io::path_exists(d + "/b.bvh"));
  r = run_cli(blend + " --force");
  CHECK(r.rc == 0);
}

TEST_CASE("viewer: a broken sidecar or contact CSV beside the BVH is an error naming the file and line", "[viewer]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  const std::string d = temp_dir();
  io::write_file_atomic(d + "/x.bvh", slurp(data + "/ganimator/Xia/normal.bvh"));
  // A sidecar whose map does not fit its own frame count.
  io::write_file_atomic(d + "/x.json",
                        "{\"skelblend\": \"0.1.0\", \"model\": {\"motions\": [\"a\", \"b\"]},\n"
                        " \"map\": {\"segments\": [{\"motion\": 0, \"frames\": 30}]}, \"frames\": 31}\n");
  auto r = run_cli("view " + d + "/x.bvh");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("[view] " + d +
                                    "/x.json: not a usable skelblend sidecar: the map has 30 frames, "
                                    "the sidecar says frames = 31"));
  CHECK_FALSE(io::path_exists(d + "/x.html"));
  io::write_file_atomic(d + "/x.json",
                        "{\"skelblend\": \"0.1.0\", \"model\": {\"motions\": [\"a\", \"b\"]},\n"
                        " \"map\": {\"segments\": [{\"motion\": 0, \"frames\": 30}]}, \"frames\": 30}\n");
  io::write_file_atomic(d + "/x.contacts.csv", "frame,LeftToe,RightToe\n0,0.9,0.1\n1,abc,0.2\n");
  r = run_cli("view " + d + "/x.bvh");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("[view] " + d + "/x.contacts.csv:3: column 2 'abc' is not a number"));
  io::write_file_atomic(d + "/x.contacts.csv", "frame,LeftToe,RightToe\n0,0.9,0.1\n1,0.8,0.2\n");
  r = run_cli("view " + d + "/x.bvh");
  CHECK(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("id-map timeline, foot contacts"));
  // The resolved weights are in the page: 30 rows of motion 0.
  CHECK_THAT(slurp(d + "/x.html"), Catch::Contains("\"blend\":{\"frames\":30,\"motions\":2"));
}

TEST_CASE("viewer: braces in a file name or a CSV header reach the error message unchanged", "[viewer]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  // The messages are formatted once: '{' and '}' of a path or of the file's text are never a format.
  const std::string d = temp_dir() + "/a{}b{";
  REQUIRE(std::filesystem::create_directory(d));
  io::write_file_atomic(d + "/x.bvh", slurp(data + "/ganimator/Xia/normal.bvh"));
  io::write_file_atomic(d + "/x.contacts.csv", "oops{,LeftToe\n0,1\n");
  auto r = run_cli("view '" + d + "/x.bvh'");
  CHECK(r.rc == 1);
  CHECK(r.err == "[view] " + d + "/x.contacts.csv:1: expected the header 'frame,JOINT,...', got 'oops{,LeftToe'\n");
  io::write_file_atomic(d + "/x.contacts.csv", "frame,Left}Toe\n0,{}\n");
  r = run_cli("view '" + d + "/x.bvh'");
  CHECK(r.rc == 1);
  CHECK(r.err == "[view] " + d + "/x.contacts.csv:2: column 2 '{}' is not a number\n");
  CHECK_FALSE(io::path_exists(d + "/x.html"));
}

TEST_CASE("viewer: a Bandai figure fills at least a third of every sheet cell, uncut, without its static root",
          "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  SB_REQUIRE_BANDAI_WALK(walk, data);
  const std::string d = temp_dir();
  REQUIRE(run_cli("view " + walk + " -o " + d + "/w.html").rc == 0);
  // The page leaves out the joints skelblend's loader collapses above the moving root (joint_Root).
  const io::BvhData bvh = io::read_bvh(walk);
  const io::SourceAnalysis an = io::analyse_source(bvh, Eigen::Matrix3d::Identity());
  REQUIRE(an.collapsed.size() == 1);
  const Page p = open_page(d + "/w.html", "#sheet=4x2&cell=320x240");
  INFO(p.dom.substr(0, 600));
  REQUIRE(p.attr("data-status") == "ready");
  CHECK(p.attr("data-static-roots") == "dataset-1_walk_normal_001:" + bvh.skeleton.joints[an.collapsed[0]].name);
  const auto cells = cell_boxes(p);
  REQUIRE(cells.size() == 8);
  const auto pixels = cell_pixels(p, 0);
  REQUIRE(pixels.size() == 8);
  for (size_t i = 0; i < cells.size(); ++i) {
    INFO("cell " << i << ": " << p.attr("data-cells"));
    REQUIRE(cells[i].size() == 1);
    const CellBox& b = cells[i][0];
    CHECK(b.vw == 320);
    CHECK(b.vh == 240);
    CHECK(b.y1 - b.y0 >= b.vh / 3);  // the projected moving joints span a third of the cell's height
    CHECK(b.x0 >= 0);                // and none is outside it
    CHECK(b.y0 >= 0);
    CHECK(b.x1 <= b.vw);
    CHECK(b.y1 <= b.vh);
    CHECK(pixels[i] > 100);  // the figure is drawn there, in its colour
  }
  // A close-up of the feet at landing frames: a row under the cells.
  CHECK_FALSE(p.attr("data-feet").empty());
  CHECK(p.attr("data-sheet") == "1280x720");
}

TEST_CASE("viewer: two motions that end 20 m apart are both visible in every sheet cell", "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  SB_REQUIRE_BANDAI_WALK(walk, data);
  const std::string d = temp_dir();
  // The same walk with its hips sliding sideways to 20 m (2000 cm; Hips Xposition is value 6 of a frame).
  write_shifted(walk, d + "/apart.bvh", 6, [](int t, int frames) { return 2000.0 * t / (frames - 1); });
  REQUIRE(run_cli("view " + walk + " " + d + "/apart.bvh -o " + d + "/a.html").rc == 0);
  for (const char* layout : {"", "&layout=row"}) {
    const Page p = open_page(d + "/a.html", std::string("#sheet=4x2&cell=320x240") + layout);
    INFO(layout << ": " << p.dom.substr(0, 600));
    REQUIRE(p.attr("data-status") == "ready");
    // They drift apart, so each gets its own viewport (unless one view of both is asked for).
    CHECK(p.attr("data-layout") == (*layout ? "row" : "split"));
    CHECK(std::stod(p.attr("data-drift")) > 10);
    const auto cells = cell_boxes(p);
    REQUIRE(cells.size() == 8);
    for (int k = 0; k < 2; ++k) {
      const auto px = cell_pixels(p, k);
      REQUIRE(px.size() == 8);
      for (size_t i = 0; i < 8; ++i) {
        INFO("cell " << i << " motion " << k << ": " << p.attr("data-cells"));
        // One view of both: they are far apart and small, but inside it (their projected boxes).
        if (!*layout) CHECK(px[i] > 100);
        const auto it = std::find_if(cells[i].begin(), cells[i].end(), [&](const CellBox& b) { return b.motion == k; });
        REQUIRE(it != cells[i].end());
        CHECK(it->x0 >= 0);
        CHECK(it->y0 >= 0);
        CHECK(it->x1 <= it->vw);
        CHECK(it->y1 <= it->vh);
        if (!*layout) CHECK(it->y1 - it->y0 >= it->vh / 3);
      }
    }
  }
}

TEST_CASE("viewer: the quality plot marks the frames whose jerk exceeds the sources' 99th percentile",
          "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  SB_REQUIRE_BANDAI_WALK(walk, data);
  const std::string d = temp_dir();
  // A pop: the hips 6 cm up at frame 100 only (Hips Yposition is value 7), beside a one-segment sidecar.
  write_shifted(walk, d + "/pop.bvh", 7, [](int t, int) { return t == 100 ? 6.0 : 0.0; });
  const io::Clip out = io::load_clip(d + "/pop.bvh"), src = io::load_clip(walk);
  const int T = out.motion.frames;
  io::write_file_atomic(d + "/pop.json",
                        fmt::format("{{\"skelblend\": \"0.1.0\", \"model\": {{\"motions\": [\"walk\"]}}, "
                                    "\"map\": {{\"segments\": [{{\"motion\": 0, \"frames\": {}}}]}}, "
                                    "\"frames\": {}}}\n",
                                    T, T));
  REQUIRE(run_cli("view " + d + "/pop.bvh " + walk + " -o " + d + "/p.html").rc == 0);
  const Page p = open_page(d + "/p.html", "#frame=100");
  INFO(p.dom.substr(0, 1500));
  REQUIRE(p.attr("data-status") == "ready");

  // The eval's scale of the sources' jerk: `eval --motion` reports it.
  REQUIRE(run_cli("eval --motion " + d + "/pop.bvh --against " + walk + " --json " + d + "/e.json").rc == 0);
  const double eval_p99 = io::json::parse(slurp(d + "/e.json")).at("peak_jerk").at("source_p99").as_number();
  const io::FkResult fk_src = io::forward_kinematics(src.skeleton, src.motion);
  const double p99 = model::quantile(model::jerk_values(fk_src, {0, fk_src.frames}), 0.99);
  CHECK(p99 == Approx(eval_p99).epsilon(1e-12));
  CHECK(std::stod(p.attr("data-quality-p99")) == Approx(eval_p99).epsilon(1e-12));
  // The frames t whose third difference (frames t..t+3) of some joint exceeds it, and the frames a foot
  // labelled in contact (FK labels) moves faster than half the label's threshold horizontally.
  auto expected = [&](const io::Clip& c, std::string* slides) {
    const io::FkResult fk = io::forward_kinematics(c.skeleton, c.motion);
    std::vector<int> jerk, slide;
    for (int t = 0; t + 3 < fk.frames; ++t)
      if (model::peak_jerk(fk, {t, t + 1}) > p99) jerk.push_back(t);
    const Eigen::MatrixXd labels = io::contact_labels(c.skeleton, fk);
    for (int t = 1; t < fk.frames; ++t)
      for (int k = 0; k < c.skeleton.num_contacts(); ++k) {
        const Eigen::Vector3d dp = fk.pos(t, c.skeleton.contacts[k]) - fk.pos(t - 1, c.skeleton.contacts[k]);
        const double ft = c.motion.frame_time;
        if (labels(k, t) > 0.5 && std::hypot(dp.x(), dp.z()) / ft > 0.5 * c.skeleton.contact_threshold / ft) {
          slide.push_back(t);
          break;
        }
      }
    *slides = join_ints(slide);
    return join_ints(jerk);
  };
  std::string slide_out, slide_src;
  const std::string jerk_out = expected(out, &slide_out), jerk_src = expected(src, &slide_src);
  CHECK(quality_list(p, "pop", "jerk") == jerk_out);
  CHECK(quality_list(p, "pop", "slide") == slide_out);
  CHECK(quality_list(p, "dataset-1_walk_normal_001", "jerk") == jerk_src);
  CHECK(quality_list(p, "dataset-1_walk_normal_001", "slide") == slide_src);
  // The pop is marked on the output and not on the source.
  for (const char* t : {",97,", ",98,", ",99,", ",100,"}) {
    CHECK_THAT("," + jerk_out + ",", Catch::Contains(t));
    CHECK_THAT("," + jerk_src + ",", !Catch::Contains(t));
  }
}

namespace {

// A page that loads `glb` with three.js's own GLTFLoader (the pinned npm module, inlined as data: URLs as
// the viewer's are; its relative imports of ../utils/ become bare specifiers) and reports on <body>: the
// scene's objects made from glTF nodes, the first animation's track count, key count and duration, and
// the world positions of nodes 0..joints-1 after AnimationMixer.setTime(seconds).
std::string gltf_loader_page(const std::string& glb, int joints, double seconds) {
  const std::string three = viewer_dir() + "/node_modules/three/";
  const std::pair<const char*, const char*> mods[] = {
      {"three", "build/three.module.js"},
      {"three/core", "build/three.core.js"},
      {"three/addons/loaders/GLTFLoader.js", "examples/jsm/loaders/GLTFLoader.js"},
      {"three/addons/utils/BufferGeometryUtils.js", "examples/jsm/utils/BufferGeometryUtils.js"},
      {"three/addons/utils/SkeletonUtils.js", "examples/jsm/utils/SkeletonUtils.js"}};
  io::json::Value imports = io::json::Value::object();
  for (const auto& [spec, file] : mods) {
    std::string text = slurp(three + file);
    REQUIRE(!text.empty());
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"from './three.core.js'", "from 'three/core'"},
                                   {"from '../utils/", "from 'three/addons/utils/"}})
      for (size_t p = text.find(from); p != std::string::npos; p = text.find(from, p + to.size()))
        text.replace(p, from.size(), to);
    imports.set(spec, "data:text/javascript;base64," + sb::text::base64(text));
  }
  io::json::Value map = io::json::Value::object();
  map.set("imports", imports);
  return "<!doctype html><html><head><meta charset=\"utf-8\"><script type=\"importmap\">" + io::json::dump(map) +
         "</script></head><body data-status=\"loading\"><script type=\"module\">\n"
         "import * as THREE from 'three';\n"
         "import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';\n"
         "const body = document.body;\n"
         "const bytes = Uint8Array.from(atob('" +
         sb::text::base64(glb) +
         "'), (c) => c.charCodeAt(0));\n"
         "new GLTFLoader().parse(bytes.buffer, '', (gltf) => {\n"
         "  const node = (o) => gltf.parser.associations.get(o)?.nodes;\n"
         "  let nodes = 0;\n"
         "  gltf.scene.traverse((o) => { if (node(o) !== undefined) nodes++; });\n"
         "  const clip = gltf.animations[0];\n"
         "  body.dataset.nodes = nodes;\n"
         "  body.dataset.tracks = clip.tracks.length;\n"
         "  body.dataset.keys = clip.tracks[0].times.length;\n"
         "  body.dataset.duration = clip.duration.toFixed(6);\n"
         "  const mixer = new THREE.AnimationMixer(gltf.scene);\n"
         "  mixer.clipAction(clip).play();\n"
         "  mixer.setTime(" +
         fmt::format("{:.9g}", seconds) +
         ");\n"
         "  gltf.scene.updateMatrixWorld(true);\n"
         "  const pos = [];\n"
         "  gltf.scene.traverse((o) => {\n"
         "    const n = node(o);\n"
         "    if (n !== undefined && n < " +
         std::to_string(joints) +
         ") pos[n] = o.getWorldPosition(new THREE.Vector3()).toArray().map((x) => x.toFixed(6)).join(',');\n"
         "  });\n"
         "  body.dataset.positions = pos.join(';');\n"
         "  body.dataset.status = 'ready';\n"
         "}, (e) => { body.dataset.status = 'error: ' + e.message; });\n"
         "</script></body></html>\n";
}

}  // namespace

TEST_CASE("viewer: three.js GLTFLoader loads a skelblend GLB with its node and frame counts and poses",
          "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  const std::string d = temp_dir();
  // Mixamo Joe: 65 joints with ':' in their names, 60 fps; 90 frames of it in metres (file unit cm).
  io::BvhData bvh = io::read_bvh(data + "/ganimator/Joe/Walk-In-Circle.bvh");
  bvh.frames = bvh.header_frames = 90;
  bvh.values.resize(static_cast<size_t>(bvh.frames) * bvh.skeleton.num_channels);
  io::GltfOptions g;
  g.metres_per_unit = 0.01;
  const std::string glb = io::format_glb(bvh, g);
  const int J = static_cast<int>(bvh.skeleton.joints.size());
  size_t ends = 0;
  for (const auto& j : bvh.skeleton.joints) ends += j.end_sites.size();
  const int frame = 47;
  io::write_file_atomic(d + "/gltf.html", gltf_loader_page(glb, J, frame * bvh.frame_time));
  const Page p = open_page(d + "/gltf.html", "");
  INFO(p.dom.substr(0, 600));
  REQUIRE(p.attr("data-status") == "ready");
  CHECK(p.attr("data-nodes") == std::to_string(J + ends));
  CHECK(p.attr("data-tracks") == std::to_string(J + 1));  // a rotation per joint, the root's translation
  CHECK(p.attr("data-keys") == std::to_string(bvh.frames));
  CHECK(std::stod(p.attr("data-duration")) == Approx((bvh.frames - 1) * bvh.frame_time).margin(1e-5));
  // The pose three.js plays at frame 47 is the BVH's (FK by skelblend's reader), within 0.1 mm.
  const auto world = io::bvh_world_positions(bvh);
  std::istringstream all(p.attr("data-positions"));
  std::string joint;
  double gap = 0;
  int j = 0;
  for (; std::getline(all, joint, ';'); ++j) {
    Eigen::Vector3d v;
    REQUIRE(std::sscanf(joint.c_str(), "%lf,%lf,%lf", &v[0], &v[1], &v[2]) == 3);
    gap = std::max(gap, (v - 0.01 * world[static_cast<size_t>(frame) * J + j]).norm());
  }
  CHECK(j == J);
  INFO("largest gap " << gap << " m");
  CHECK(gap < 1e-4);
}

TEST_CASE("viewer: view plays a GLB output beside a BVH on one clock", "[viewer][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_VIEWER();
  const std::string d = temp_dir();
  const std::string a = data + "/ganimator/Xia/normal.bvh";  // 120 fps
  REQUIRE(run_cli("crossfade " + a + "@0:200 " + data + "/ganimator/Xia/proud.bvh@0:200 --at 1 --over 0.5 -o " + d +
                  "/c.glb")
              .rc == 0);
  REQUIRE(run_cli("crossfade " + a + "@0:200 " + data + "/ganimator/Xia/proud.bvh@0:200 --at 1 --over 0.5 -o " + d +
                  "/cb.bvh")
              .rc == 0);
  const auto r = run_cli("view " + d + "/c.glb " + a + " -o " + d + "/v.html");
  REQUIRE(r.rc == 0);
  const Page p = open_page(d + "/v.html", "#frame=20");
  INFO(p.dom.substr(0, 400));
  REQUIRE(p.attr("data-status") == "ready");
  // The GLB's joints and frames are those of the BVH the same crossfade writes; the 120 fps clip beside it.
  const io::BvhData cb = io::read_bvh(d + "/cb.bvh");
  CHECK(p.attr("data-motions") == "c:" + std::to_string(cb.skeleton.joints.size()) + ":" + std::to_string(cb.frames) +
                                      ";" + motions_entry("normal", a));
  CHECK(p.pixels("m0") > 40);
  CHECK(p.pixels("m1") > 40);
}
