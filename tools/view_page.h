// The browser viewer (docs/viewer.md): builds the one self-contained HTML page of `skelblend view` and
// `--view` from the viewer/ folder (page.html, viewer.css, viewer.js) and the npm-installed three.js modules,
// which are inlined as data: URLs under an import map, and runs headless Chromium for the --png contact
// sheet. The page parses the motions itself (viewer/viewer.js); this side only gathers the files, the
// blend's sidecar (its id map resolved to per-frame weights) and the contact CSV. Checked by
// tests/tools/test_view.cpp (real headless Chromium, networking off).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "io/atomic_file.h"
#include "io/motion.h"

namespace sb::cli {

// The viewer folder: $SKELBLEND_VIEWER_DIR, else the source tree's viewer/ (compiled in). Throws, naming
// the command to run, when the folder or its three.js modules (npm ci) are missing or not the pinned version.
std::string viewer_dir(const std::string& verb);

struct ViewMotion {
  std::string name;  // the file's stem (':' and ';' replaced by '_': they separate data-motions entries)
  std::string file;  // the file name, for the page's messages
  std::string text;  // the BVH text as read
};

// A motion of the page from its path and BVH text (name and file derived from the path).
ViewMotion view_motion(const std::string& path, std::string text);

struct ViewSource {
  std::vector<ViewMotion> motions;      // the first is the output (a blend's sidecar belongs to it)
  std::string sidecar_path, sidecar;    // OUT.json next to the first motion, when it is a skelblend sidecar
  std::string contacts_path, contacts;  // OUT.contacts.csv next to it, when present
  std::optional<ViewMotion> raw;        // OUT.raw.bvh (blend --keep-raw) beside a sidecar: the unfixed output
};

// Reads the motions and finds the first one's sidecar and contact CSV (SPEC §9 file names). A motion that
// skelblend's own BVH reader rejects is still embedded (the page shows the error) and noted on stderr.
ViewSource read_view_source(const std::string& verb, const std::vector<std::string>& bvh_paths);

// What the page gets per motion besides its text, from skelblend's own loader and metrics
// (model/eval/kinematic_metrics.h): the number of static roots above the moving root (io::analyse_source; the page
// neither draws nor frames them), the frames where a foot contact starts (FK labels, io/contacts.h; the
// sheet's close-ups of the feet) and, with a blend's sidecar, the eval's per-frame curves: L2 velocity and
// acceleration (mean over the L2 joints), peak jerk per frame t (the largest third difference over frames
// t..t+3 of any joint), the frames t whose jerk exceeds `jerk_p99` (the sources' 99th percentile; none when
// it is NaN) and, per contact joint, the frames in contact (the contact CSV for the output, FK labels
// otherwise) whose horizontal speed exceeds `slide_speed` (m/s). Frames are the loaded clip's (30 fps).
struct MotionQuality {
  double frame_time = 1.0 / 30.0;
  int frames = 0;
  std::vector<double> velocity, acceleration, jerk;
  std::vector<int> jerk_marks;
  struct Foot {
    std::string joint;
    std::vector<int> contact_starts, slide_marks;
  };
  std::vector<Foot> feet;
};
// The speed (m/s) above which a foot in contact slides: half the contact label's threshold per frame.
double slide_speed(const io::Clip& clip);
// `labels`: n_c x T contact values of the clip's contacts (nullptr: FK labels).
MotionQuality motion_quality(const io::Clip& clip, double jerk_p99, const Eigen::MatrixXd* labels);
// The sources' jerk scale as the eval computes it: quantile 0.99 over every frame and joint of the clips.
double source_jerk_p99(const std::vector<const io::Clip*>& sources);

// The complete HTML page. Errors (a broken sidecar or CSV) name the file and line.
std::string build_view_page(const std::string& verb, const ViewSource& src, const std::string& viewer_dir);

// The page's file name for OUT.bvh (the verbs' --view): the output's stem + ".html".
std::string view_page_path(const std::string& bvh_path);

// The page of `skelblend view` for these files (read_view_source + build_view_page) and what it shows.
struct ViewPage {
  std::string html;
  size_t motions = 0;
  bool timeline = false, contacts = false;
};
ViewPage make_view_page(const std::string& verb, const std::vector<std::string>& bvh_paths);

// Headless Chromium: $SKELBLEND_CHROMIUM, else chromium / chromium-browser / google-chrome on PATH.
std::optional<std::string> find_chromium();

struct SheetLayout {
  int columns = 4, rows = 2, cell_width = 320, cell_height = 240;
  int width = 0, height = 0;  // --png-size: the whole sheet's size (0: C x W by R x H cells plus the strips)
};
// "WxH" of --png-size: whole numbers, width 320..8192, height 240..8192; anything else is a UsageError.
std::pair<int, int> parse_png_size(const std::string& text);
// How long one headless Chromium run on a page of `page_bytes` may take (docs/viewer.md): 30 s + 10 s per
// MiB of the page; SKELBLEND_CHROMIUM_TIMEOUT (seconds) replaces the formula.
double chromium_time_limit(size_t page_bytes);

struct ContactSheet {
  std::string png;     // the PNG file's bytes
  std::string frames;  // the frames drawn, comma-separated (the page's data-frame)
  std::string size;    // the sheet's WxH (data-sheet)
  std::string cell;    // one cell's WxH (data-cell)
  std::string feet;    // the frames of the feet's close-ups, comma-separated (data-feet; empty without contacts)
};
// Renders the contact sheet (#sheet=CxR&cell=WxH) of the page `html` with headless Chromium (networking off;
// the page, profile and screenshot in a private temp directory, removed afterwards). The browser runs in a
// process group of its own that is killed when it exits, when it takes longer than chromium_time_limit, and
// when skelblend gets a signal. Throws with the page's own message when the page reports an error; writes no
// output (the caller stages page and PNG as one io::OutputSet). `page_name` is for the messages.
ContactSheet render_contact_sheet(const std::string& verb, const std::string& html, const std::string& page_name,
                                  const SheetLayout& layout);

}  // namespace sb::cli
