// `skelblend view OUT.bvh [A.bvh B.bvh ...] [-o view.html] [--png SHEET.png]`: one self-contained HTML page
// that plays the motions side by side in the browser, offline (tools/view_page.h, docs/viewer.md); with a
// blend's sidecar beside OUT.bvh, the id map's timeline and the foot contacts. --png renders a contact sheet
// through the same page in headless Chromium. Checked by tests/tools/test_view.cpp.
#include <cstdio>
#include <optional>
#include <tuple>

#include "io/atomic_file.h"
#include "io/run_journal.h"
#include "tools/cli.h"
#include "tools/output_writer.h"
#include "tools/view_page.h"

namespace {

using namespace sb;

int parse_count(const std::string& flag, int64_t v, int64_t lo, int64_t hi) {
  if (v < lo || v > hi) throw cli::UsageError(fmt::format("[view] {} must be in {}..{}, got {}", flag, lo, hi, v));
  return static_cast<int>(v);
}

int run_view(const std::vector<std::string>& argv) {
  cli::Args a("view");
  std::string out, png, png_size;
  bool force = false;
  int64_t columns = 4, rows = 2, cell_w = -1, cell_h = -1;  // -1: not given (320 x 240, or from --png-size)
  a.option("output", &out)
      .short_alias('o', "output")
      .option("png", &png)
      .option("columns", &columns)
      .option("rows", &rows)
      .option("cell-width", &cell_w)
      .option("cell-height", &cell_h)
      .option("png-size", &png_size)
      .flag("force", &force);
  const auto pos = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("view").help.c_str());
    return cli::kExitOk;
  }
  if (pos.empty()) throw cli::UsageError("[view] expects OUT.bvh and optionally more BVH files to show beside it");
  cli::SheetLayout layout;
  layout.columns = parse_count("--columns", columns, 1, 16);
  layout.rows = parse_count("--rows", rows, 1, 16);
  if (cell_w >= 0 || cell_w < -1) layout.cell_width = parse_count("--cell-width", cell_w, 64, 1920);
  if (cell_h >= 0 || cell_h < -1) layout.cell_height = parse_count("--cell-height", cell_h, 64, 1080);
  if (!png_size.empty()) {
    if (png.empty()) throw cli::UsageError("[view] --png-size sets the size of the --png sheet; pass --png FILE too");
    if (cell_w != -1 || cell_h != -1)
      throw cli::UsageError(
          "[view] --png-size sets the whole sheet's size; it cannot be combined with --cell-width or "
          "--cell-height");
    std::tie(layout.width, layout.height) = cli::parse_png_size(png_size);
  }
  if (out.empty()) out = cli::view_page_path(pos[0]);
  // Every check before anything is written. What view reads (the motions, the first one's sidecar and contact
  // CSV) is never written over, even with --force (io/run_journal.h).
  const io::Replace mode = force ? io::Replace::regular : io::Replace::never;
  std::vector<std::pair<std::string, std::string>> inputs;
  for (const auto& p : pos) inputs.push_back({p, "input motion"});
  const cli::OutputFiles beside = cli::output_files(pos[0], false);
  inputs.push_back({beside.json, "sidecar of " + pos[0]});
  inputs.push_back({beside.csv, "contact CSV of " + pos[0]});
  inputs.push_back({cli::output_files(pos[0], true).raw, "raw output of " + pos[0]});
  for (const auto& [p, role] : inputs) io::note_input(p, role);
  io::check_output_path(out, mode, inputs, "view");
  if (!png.empty()) {
    if (png == out) throw cli::UsageError("[view] --png and -o name the same file");
    io::check_output_path(png, mode, inputs, "view");
    if (!cli::find_chromium())
      throw sb::Error(
          "[view] --png needs headless Chromium: install it (apt-get install -y chromium, or "
          "scripts/setup.sh) or set SKELBLEND_CHROMIUM");
  }
  for (const auto& p : pos)
    if (p == out || p == png) throw cli::UsageError(fmt::format("[view] {} is an input; choose another output", p));
  // The page and its sheet are one output set: both land or neither (a page whose sheet failed is not left).
  const cli::ViewPage page = cli::make_view_page("view", pos);
  std::optional<cli::ContactSheet> sheet;
  if (!png.empty()) sheet = cli::render_contact_sheet("view", page.html, out, layout);
  io::OutputSet set("view", mode);
  set.stage(out, page.html);
  if (sheet) set.stage(png, sheet->png);
  set.commit();
  std::printf("[view] wrote %s: viewer page, %zu motion(s)%s%s\n", out.c_str(), page.motions,
              page.timeline ? ", id-map timeline" : "", page.contacts ? ", foot contacts" : "");
  if (sheet)
    std::printf("[view] wrote %s: contact sheet of %s px, %d x %d frames of %s px (%s)%s\n", png.c_str(),
                sheet->size.c_str(), layout.columns, layout.rows, sheet->cell.c_str(), sheet->frames.c_str(),
                sheet->feet.empty() ? "" : (", feet at contact frames " + sheet->feet).c_str());
  return cli::kExitOk;
}

const std::string kHelp =
    "usage: skelblend view OUT.bvh [A.bvh B.bvh ...] [-o view.html] [--png SHEET.png] [--force]\n\n"
    "One self-contained HTML page (three.js inlined, no network) that plays the motions side by side:\n"
    "orbit camera (drag, wheel), ground grid, each motion's bones and joints in its own colour,\n"
    "play/pause, frame scrubber, speed, loop. When OUT.json (a blend's sidecar) is beside OUT.bvh, a\n"
    "timeline shows which motion the id map selects at each frame (weights on the ramps) and\n"
    "OUT.contacts.csv marks the foot contacts on the feet. Open page.html#frame=30 to start paused at a\n"
    "frame. A malformed BVH gives a page that shows its error. GLB, glTF, FBX and Collada files are read\n"
    "as the other verbs read them and play beside BVH ones (docs/gltf-output.md). Exit 0 on success, 1 on\n"
    "an error, 2 on a usage error.\n\n"
    "  -o, --output FILE       the page (default: OUT's stem + .html)\n"
    "  --png FILE              also a PNG contact sheet of the page, from headless Chromium (page and\n"
    "                          sheet are written together or not at all; the browser may take 30 s +\n"
    "                          10 s per MiB of the page, SKELBLEND_CHROMIUM_TIMEOUT=S sets another limit)\n"
    "  --columns N, --rows N   the sheet's grid (default 4 x 2; frames at fixed intervals)\n"
    "  --cell-width PX, --cell-height PX   one cell's size (default 320 x 240)\n"
    "  --png-size WxH          the whole sheet's size instead (e.g. 1600x900; width 320..8192, height\n"
    "                          240..8192): the cells, the feet's close-ups and the plots fill it\n"
    "  --force                 overwrite existing outputs\n\n"
    "Needs the viewer's three.js modules: npm ci --prefix viewer (scripts/setup.sh runs it);\n"
    "SKELBLEND_VIEWER_DIR points at another viewer/ folder, SKELBLEND_CHROMIUM at another browser.\n";

static cli::VerbRegistrar reg{
    {"view", "write a self-contained HTML page that plays BVH motions (and a PNG sheet)", kHelp, run_view}};

}  // namespace
