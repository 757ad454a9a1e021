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

#include "io/atomic_file.h"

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
};

// Reads the motions and finds the first one's sidecar and contact CSV (SPEC §9 file names). A motion that
// skelblend's own BVH reader rejects is still embedded (the page shows the error) and noted on stderr.
ViewSource read_view_source(const std::string& verb, const std::vector<std::string>& bvh_paths);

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
};
// How long one headless Chromium run on a page of `page_bytes` may take (docs/viewer.md): 30 s + 10 s per
// MiB of the page; SKELBLEND_CHROMIUM_TIMEOUT (seconds) replaces the formula.
double chromium_time_limit(size_t page_bytes);

struct ContactSheet {
  std::string png;     // the PNG file's bytes
  std::string frames;  // the frames drawn, comma-separated (the page's data-frame)
};
// Renders the contact sheet (#sheet=CxR&cell=WxH) of the page `html` with headless Chromium (networking off;
// the page, profile and screenshot in a private temp directory, removed afterwards). The browser runs in a
// process group of its own that is killed when it exits, when it takes longer than chromium_time_limit, and
// when skelblend gets a signal. Throws with the page's own message when the page reports an error; writes no
// output (the caller stages page and PNG as one io::OutputSet). `page_name` is for the messages.
ContactSheet render_contact_sheet(const std::string& verb, const std::string& html, const std::string& page_name,
                                  const SheetLayout& layout);

}  // namespace sb::cli
