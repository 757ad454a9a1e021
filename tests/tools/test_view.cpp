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
#include <regex>
#include <string>

#include "io/atomic_file.h"
#include "io/bvh.h"
#include "model/model_file.h"
#include "model/trainer.h"
#include "model/training_set.h"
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
  CHECK_THAT(r.out, Catch::Contains("contact sheet, 3 x 2 frames") && Catch::Contains("(0,72,144,215,287,359)"));
  check_png(d + "/s.png", 600, 300, 10000);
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
      "blend " + d + "/m.skb --map 0:20,ramp:10,1:20 -o " + d + "/b.bvh --view --set foot_fix_iters=5";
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

  // --view is an output like the others: never overwritten without --force (and nothing else is written).
  std::remove((d + "/b.bvh").c_str());
  std::remove((d + "/b.json").c_str());
  std::remove((d + "/b.contacts.csv").c_str());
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
