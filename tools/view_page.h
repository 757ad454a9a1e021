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

// Writes the page for OUT.bvh beside it (the verbs' --view): HTML path = output's stem + ".html".
std::string view_page_path(const std::string& bvh_path);
// The page is never written over an existing file unless `mode` allows it (io/atomic_file.h).
void write_view_page(const std::string& verb, const std::vector<std::string>& bvh_paths, const std::string& html_path,
                     io::Replace mode);

// Headless Chromium: $SKELBLEND_CHROMIUM, else chromium / chromium-browser / google-chrome on PATH.
std::optional<std::string> find_chromium();

struct SheetLayout {
  int columns = 4, rows = 2, cell_width = 320, cell_height = 240;
};
// Renders the page's contact sheet (#sheet=CxR&cell=WxH) to `png_path` with headless Chromium (networking
// off). Throws with the page's own message when the page reports an error.
void render_contact_sheet(const std::string& verb, const std::string& html_path, const SheetLayout& layout,
                          const std::string& png_path, io::Replace mode);

}  // namespace sb::cli
