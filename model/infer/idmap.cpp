// Id-map parsing, weights, switch points and encodings (model/infer/idmap.h). Both input forms (the grammar and
// JSON segments) are first reduced to the same list of items (segment or transition, each with a label
// for error messages), so they share one validator and one weight builder and cannot drift apart.
// Weights are computed in double and rounded to float only in the encoded buffer. Checked by
// tests/model/test_idmap.cpp.
#include "model/infer/idmap.h"
#include "base/text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "base/check.h"
#include "io/input_file.h"

namespace sb::model {

const char* transition_name(Transition t) {
  switch (t) {
    case Transition::hard:
      return "hard";
    case Transition::ramp:
      return "ramp";
    case Transition::smooth:
      return "smooth";
    case Transition::soft:
      return "soft";
  }
  return "?";
}

double transition_curve(Transition t, double u) {
  switch (t) {
    case Transition::ramp:
      return u;
    case Transition::smooth:
      return u * u * (3.0 - 2.0 * u);
    default:
      return u < 0.5 ? 0.0 : 1.0;
  }
}

namespace {

// One parsed item before validation; `label` is how errors name it ("token 3 'ramp:-5' (column 12)").
struct Item {
  bool transition = false;
  Transition kind = Transition::hard;
  int motion = 0;
  int64_t frames = 0;
  std::string label;
};

using text::lower;
using text::trim;

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool is_reserved(const std::string& s) {
  const std::string l = lower(s);
  return l == "ramp" || l == "smooth";
}

std::string known_motions(const MapContext& ctx) {
  std::string out;
  for (int64_t k = 0; k < ctx.motions; ++k) {
    if (k) out += ", ";
    out += std::to_string(k);
    if (static_cast<size_t>(k) < ctx.names.size()) out += " '" + ctx.names[static_cast<size_t>(k)] + "'";
  }
  return out.empty() ? "none" : out;
}

// Motion by index (digits only) or by clip name: exact first, then case-insensitive if that is unique.
int resolve_motion(const std::string& m, const MapContext& ctx, const std::string& label) {
  SB_CHECK(!m.empty(), "[idmap] {}: missing motion before ':'", label);
  const std::string known =
      fmt::format("the model has K = {} motion{}: {}", ctx.motions, ctx.motions == 1 ? "" : "s", known_motions(ctx));
  const bool signed_int = (m[0] == '-' || m[0] == '+') && all_digits(m.substr(1));
  SB_CHECK(!signed_int, "[idmap] {}: motion index must be a non-negative integer, got {} ({})", label, m, known);
  if (all_digits(m)) {
    const std::string d = m.substr(std::min(m.find_first_not_of('0'), m.size() - 1));
    SB_CHECK(d.size() <= 9 && std::stoll(d) < ctx.motions, "[idmap] {}: motion {} is not trained ({})", label, m,
             known);
    return static_cast<int>(std::stoll(d));
  }
  int found = -1, found_ci = -1, n_ci = 0;
  for (size_t k = 0; k < ctx.names.size() && static_cast<int64_t>(k) < ctx.motions; ++k) {
    if (ctx.names[k] == m) {
      SB_CHECK(found < 0, "[idmap] {}: motion name '{}' is ambiguous: clips {} and {} share it; use the index", label,
               m, found, k);
      found = static_cast<int>(k);
    }
    if (lower(ctx.names[k]) == lower(m)) found_ci = static_cast<int>(k), ++n_ci;
  }
  if (found >= 0) return found;
  if (n_ci == 1) return found_ci;
  const bool looks_joined = m.find_first_of(": \t") != std::string::npos;
  SB_FAIL("[idmap] {}: unknown motion '{}' ({}){}", label, m, known,
          looks_joined ? "; tokens are separated by ','" : "");
}

// Why the length is bounded, for every length error: a blend is computed whole in memory.
constexpr const char* kLimitWhy = " (a blend is held in memory whole, ~3 GB per 100000 frames; docs/id-map.md)";

// A duration: frames ("60", "60f") or seconds ("4s", "1.5s", ".5s"); seconds round to the nearest frame,
// halves up (computed as floor(s·fps + 0.5 + 1e-9), so "0.05s" is 2 frames even though 0.05·30 is a hair
// above 1.5 in binary). Returns >= 1; zero, negative, malformed and too long are errors.
int64_t parse_duration(const std::string& text, const MapContext& ctx, const std::string& label) {
  const std::string d = trim(text);
  SB_CHECK(!d.empty(), "[idmap] {}: missing length after ':'", label);
  SB_CHECK(d[0] != '-', "[idmap] {}: negative length {}", label, d);
  std::string num = d;
  bool seconds = false;
  if (num.back() == 's' || num.back() == 'S')
    seconds = true, num.pop_back();
  else if (num.back() == 'f' || num.back() == 'F')
    num.pop_back();
  const size_t dot = num.find('.');
  const std::string ip = num.substr(0, dot), fp = dot == std::string::npos ? "" : num.substr(dot + 1);
  const bool ok = (all_digits(ip) || (ip.empty() && dot != std::string::npos)) &&
                  (dot == std::string::npos || all_digits(fp)) && (seconds || dot == std::string::npos);
  SB_CHECK(ok, "[idmap] {}: malformed length '{}' (expected frames like 60 or seconds like 4s or 1.5s)", label, d);
  const int64_t cap = ctx.max_frames;
  int64_t frames = 0;
  if (!seconds) {
    const std::string digits = ip.substr(std::min(ip.find_first_not_of('0'), ip.size()));
    SB_CHECK(digits.size() <= 12, "[idmap] {}: length {} exceeds the {}-frame limit{}", label, d, cap, kLimitWhy);
    frames = digits.empty() ? 0 : std::stoll(digits);
  } else {
    SB_CHECK(ip.size() <= 12 && fp.size() <= 12, "[idmap] {}: length {} has too many digits", label, d);
    double s = 0;
    const std::string n = ip.empty() ? "0" + num : num;  // ".5": from_chars wants a leading digit
    std::from_chars(n.data(), n.data() + n.size(), s);   // the text was validated above
    const double x = std::floor(s * ctx.fps + 0.5 + 1e-9);
    SB_CHECK(x <= static_cast<double>(cap), "[idmap] {}: length {} exceeds the {}-frame limit{}", label, d, cap,
             kLimitWhy);
    frames = static_cast<int64_t>(x);
    SB_CHECK(frames > 0 || s <= 0, "[idmap] {}: length {} rounds to 0 frames at {} fps", label, d, ctx.fps);
  }
  SB_CHECK(frames > 0, "[idmap] {}: zero length", label);
  SB_CHECK(frames <= cap, "[idmap] {}: length {} exceeds the {}-frame limit{}", label, d, cap, kLimitWhy);
  return frames;
}

void check_context(const MapContext& ctx) {
  SB_CHECK(ctx.motions >= 1, "[idmap] the model has no motions (K = {})", ctx.motions);
  SB_CHECK(ctx.names.empty() || static_cast<int64_t>(ctx.names.size()) == ctx.motions,
           "[idmap] {} clip names for K = {} motions", ctx.names.size(), ctx.motions);
  SB_CHECK(ctx.fps >= 1, "[idmap] fps must be >= 1, got {}", ctx.fps);
  SB_CHECK(ctx.max_frames >= 1, "[idmap] max_frames must be >= 1");
}

// Validates the order of items and builds weights, segments and switches.
IdMap build(const std::vector<Item>& items, const MapContext& ctx) {
  SB_CHECK(!items.empty(), "[idmap] empty map");
  for (size_t i = 0; i < items.size(); ++i) {
    if (!items[i].transition) continue;
    SB_CHECK(i != 0, "[idmap] {}: a transition cannot start the map (it blends two segments)", items[i].label);
    SB_CHECK(i + 1 != items.size(), "[idmap] {}: a transition cannot end the map (it blends two segments)",
             items[i].label);
    SB_CHECK(!items[i - 1].transition, "[idmap] {}: two transitions in a row (after {})", items[i].label,
             items[i - 1].label);
  }
  int64_t total = 0;
  for (const Item& it : items) {
    total += it.frames;  // each <= max_frames, so this cannot overflow before the check
    SB_CHECK(total <= ctx.max_frames, "[idmap] {}: the map grows past the {}-frame limit{}", it.label, ctx.max_frames,
             kLimitWhy);
  }

  IdMap m;
  m.motions = ctx.motions;
  m.frames = total;
  m.weights.assign(static_cast<size_t>(total * ctx.motions), 0.0);
  const int64_t K = ctx.motions;
  int64_t t = 0;
  const Item* pending = nullptr;  // the transition waiting for its incoming segment
  int prev_motion = -1;
  for (const Item& it : items) {
    if (it.transition) {
      pending = &it;
      t += it.frames;  // filled once the incoming motion is known
      continue;
    }
    MapSegment seg;
    seg.motion = it.motion;
    seg.start = t;
    seg.frames = it.frames;
    if (pending) {
      const int64_t s = t - pending->frames, r = pending->frames;
      seg.enter = pending->kind;
      seg.transition_frames = r;
      for (int64_t f = s; f < t; ++f) {
        const double u = (static_cast<double>(f - s) + 0.5) / static_cast<double>(r);
        const double w_in = transition_curve(pending->kind, u);
        // A transition between a motion and itself is a no-op: 1 - f(u) + f(u) = 1 on the same motion.
        m.weights[static_cast<size_t>(f * K + it.motion)] += w_in;
        m.weights[static_cast<size_t>(f * K + prev_motion)] += 1.0 - w_in;
      }
      if (prev_motion != it.motion)
        m.switches.push_back(
            {static_cast<double>(s) + 0.5 * static_cast<double>(r), prev_motion, it.motion, s, r, pending->kind});
      pending = nullptr;
    } else if (prev_motion >= 0 && prev_motion != it.motion) {
      m.switches.push_back({static_cast<double>(t), prev_motion, it.motion, t, 0, Transition::hard});
    }
    for (int64_t f = t; f < t + it.frames; ++f) m.weights[static_cast<size_t>(f * K + it.motion)] = 1.0;
    t += it.frames;
    prev_motion = it.motion;
    m.segments.push_back(seg);
  }
  return m;
}

// Switches of a weight map: wherever the dominant motion changes from frame t-1 to t, at the crossing of
// the two motions' weights interpolated between frame centres (t-1 + 0.5 and t + 0.5).
void find_soft_switches(IdMap& m) {
  m.switches.clear();
  for (int64_t t = 1; t < m.frames; ++t) {
    const int a = m.dominant(t - 1), b = m.dominant(t);
    if (a == b) continue;
    const double d0 = m.weight(t - 1, b) - m.weight(t - 1, a), d1 = m.weight(t, b) - m.weight(t, a);
    const double denom = d1 - d0;
    const double x =
        denom > 0 ? static_cast<double>(t - 1) + std::clamp(-d0 / denom, 0.0, 1.0) : static_cast<double>(t) - 0.5;
    MapSwitch s;
    s.at = x + 0.5;
    s.from = a;
    s.to = b;
    s.start = t;
    s.frames = 0;
    s.kind = Transition::soft;
    m.switches.push_back(s);
  }
}

// Checks and normalises soft weight rows; `row_label(t)` names row t in errors.
IdMap weights_map(std::vector<double> weights, int64_t frames, int64_t motions,
                  const std::function<std::string(int64_t)>& row_label) {
  SB_CHECK(motions >= 1, "[idmap] weights need K >= 1 motions, got {}", motions);
  SB_CHECK(frames >= 1, "[idmap] empty map (no weight rows)");
  SB_CHECK(static_cast<int64_t>(weights.size()) == frames * motions, "[idmap] {} weights for {} frames x {} motions",
           weights.size(), frames, motions);
  IdMap m;
  m.motions = motions;
  m.frames = frames;
  m.weights = std::move(weights);
  for (int64_t t = 0; t < frames; ++t) {
    double* row = &m.weights[static_cast<size_t>(t * motions)];
    double mx = 0;
    for (int64_t k = 0; k < motions; ++k) {
      SB_CHECK(std::isfinite(row[k]), "[idmap] {}: weight of motion {} is not finite", row_label(t), k);
      SB_CHECK(row[k] >= 0, "[idmap] {}: negative weight {} for motion {}", row_label(t), row[k], k);
      mx = std::max(mx, row[k]);
    }
    SB_CHECK(mx > 0, "[idmap] {}: all weights are zero", row_label(t));
    // Divide by the largest first so that huge rows (1e308) cannot overflow the sum.
    double sum = 0;
    for (int64_t k = 0; k < motions; ++k) sum += (row[k] /= mx);
    for (int64_t k = 0; k < motions; ++k) row[k] /= sum;
  }
  find_soft_switches(m);
  return m;
}

std::string json_where(const io::json::Value& v) {
  return v.line() > 0 ? fmt::format(" ({})", v.where()) : std::string();
}

// "[json] line 3, column 4: ..." -> "[idmap] <what>: line 3, column 4: ...".
[[noreturn]] void rethrow_json(const sb::Error& e, const std::string& what) {
  std::string msg = e.message();
  const std::string prefix = "[json] ";
  if (msg.rfind(prefix, 0) == 0) msg = msg.substr(prefix.size());
  SB_FAIL("[idmap] {}: {}", what, msg);
}

}  // namespace

// ---- IdMap -------------------------------------------------------------------------------------------

int IdMap::dominant(int64_t t) const {
  int best = 0;
  for (int64_t k = 1; k < motions; ++k)
    if (weight(t, k) > weight(t, best)) best = static_cast<int>(k);
  return best;
}

std::vector<double> IdMap::switch_points() const {
  std::vector<double> b;
  for (const auto& s : switches) b.push_back(s.at);
  return b;
}

std::string IdMap::to_string() const {
  SB_CHECK(!segments.empty(), "[idmap] a map given by per-frame weights has no segment text; use to_json()");
  std::string out;
  for (size_t i = 0; i < segments.size(); ++i) {
    const MapSegment& s = segments[i];
    if (i) out += ',';
    if (s.transition_frames > 0) out += fmt::format("{}:{},", transition_name(s.enter), s.transition_frames);
    out += fmt::format("{}:{}", s.motion, s.frames);
  }
  return out;
}

io::json::Value IdMap::to_json() const {
  io::json::Value root = io::json::Value::object();
  if (!segments.empty()) {
    io::json::Value& arr = root.set("segments", io::json::Value::array());
    for (const MapSegment& s : segments) {
      if (s.transition_frames > 0)
        arr.push(io::json::Value::object({{transition_name(s.enter), io::json::Value(s.transition_frames)}}));
      arr.push(io::json::Value::object({{"motion", io::json::Value(s.motion)}, {"frames", io::json::Value(s.frames)}}));
    }
  } else {
    io::json::Value& arr = root.set("weights", io::json::Value::array());
    for (int64_t t = 0; t < frames; ++t) {
      io::json::Value row = io::json::Value::array();
      for (int64_t k = 0; k < motions; ++k) row.push(io::json::Value(weight(t, k)));
      arr.push(std::move(row));
    }
  }
  return root;
}

// ---- parsing -----------------------------------------------------------------------------------------

IdMap parse_map(const std::string& text, const MapContext& ctx) {
  check_context(ctx);
  SB_CHECK(!trim(text).empty(), "[idmap] empty map");
  std::vector<Item> items;
  size_t a = 0;
  for (int index = 1;; ++index) {
    size_t b = text.find(',', a);
    if (b == std::string::npos) b = text.size();
    const std::string raw = text.substr(a, b - a);
    const std::string tok = trim(raw);
    const size_t lead = raw.empty() ? 0 : std::min(raw.find_first_not_of(" \t\r\n"), raw.size());
    Item it;
    it.label = fmt::format("token {} '{}' (column {})", index, tok, a + lead + 1);
    SB_CHECK(!tok.empty(), "[idmap] {}: empty token (two commas in a row, or a comma at an end)", it.label);
    const size_t colon = tok.rfind(':');
    if (colon == std::string::npos) {
      SB_CHECK(!is_reserved(tok), "[idmap] {}: {} needs a length, as in {}:15", it.label, lower(tok), lower(tok));
      SB_FAIL("[idmap] {}: expected motion:length, ramp:r or smooth:r", it.label);
    }
    const std::string head = trim(tok.substr(0, colon)), tail = tok.substr(colon + 1);
    if (is_reserved(head)) {
      it.transition = true;
      it.kind = lower(head) == "ramp" ? Transition::ramp : Transition::smooth;
    } else {
      it.motion = resolve_motion(head, ctx, it.label);
    }
    it.frames = parse_duration(tail, ctx, it.label);
    items.push_back(std::move(it));
    if (b == text.size()) break;
    a = b + 1;
  }
  return build(items, ctx);
}

IdMap map_from_json(const io::json::Value& doc, const MapContext& ctx) {
  check_context(ctx);
  SB_CHECK(doc.is_object(), "[idmap] a JSON map must be an object with \"segments\" or \"weights\"{}", json_where(doc));
  for (const auto& m : doc.as_object())
    SB_CHECK(m.first == "segments" || m.first == "weights",
             "[idmap] JSON map{}: unknown key {} (expected \"segments\" or \"weights\")", json_where(m.second),
             io::json::quote(m.first));
  const io::json::Value* segs = doc.find("segments");
  const io::json::Value* weights = doc.find("weights");
  SB_CHECK(!(segs && weights), "[idmap] JSON map{}: give \"segments\" or \"weights\", not both", json_where(doc));
  SB_CHECK(segs || weights, "[idmap] JSON map{}: needs \"segments\" or \"weights\"", json_where(doc));

  if (weights) {
    SB_CHECK(weights->is_array(), "[idmap] weights{}: expected an array of rows, got {}", json_where(*weights),
             io::json::type_name(weights->type()));
    const auto& rows = weights->as_array();
    SB_CHECK(!rows.empty(), "[idmap] weights{}: empty map", json_where(*weights));
    SB_CHECK(static_cast<int64_t>(rows.size()) <= ctx.max_frames,
             "[idmap] weights: {} frames exceed the {}-frame limit{}", rows.size(), ctx.max_frames, kLimitWhy);
    std::vector<double> w;
    w.reserve(rows.size() * static_cast<size_t>(ctx.motions));
    for (size_t t = 0; t < rows.size(); ++t) {
      const io::json::Value& row = rows[t];
      const std::string label = fmt::format("weights[{}]{}", t, json_where(row));
      SB_CHECK(row.is_array(), "[idmap] {}: expected an array of {} weights, got {}", label, ctx.motions,
               io::json::type_name(row.type()));
      SB_CHECK(static_cast<int64_t>(row.size()) == ctx.motions, "[idmap] {}: {} weights for K = {} motions", label,
               row.size(), ctx.motions);
      for (size_t k = 0; k < row.size(); ++k) {
        SB_CHECK(row[k].is_number(), "[idmap] {}: weight {} is {}, not a number", label, k,
                 io::json::type_name(row[k].type()));
        w.push_back(row[k].as_number());
      }
    }
    return weights_map(std::move(w), static_cast<int64_t>(rows.size()), ctx.motions, [&](int64_t t) {
      return fmt::format("weights[{}]{}", t, json_where(rows[static_cast<size_t>(t)]));
    });
  }

  SB_CHECK(segs->is_array(), "[idmap] segments{}: expected an array, got {}", json_where(*segs),
           io::json::type_name(segs->type()));
  std::vector<Item> items;
  for (size_t i = 0; i < segs->size(); ++i) {
    const io::json::Value& s = (*segs)[i];
    Item it;
    it.label = fmt::format("segments[{}]{}", i, json_where(s));
    SB_CHECK(s.is_object(), "[idmap] {}: expected an object, got {}", it.label, io::json::type_name(s.type()));
    const io::json::Value* motion = s.find("motion");
    const io::json::Value* ramp = s.find("ramp");
    const io::json::Value* smooth = s.find("smooth");
    const int kinds = (motion ? 1 : 0) + (ramp ? 1 : 0) + (smooth ? 1 : 0);
    SB_CHECK(kinds == 1, "[idmap] {}: expected exactly one of \"motion\", \"ramp\", \"smooth\"", it.label);
    if (motion) {
      for (const auto& m : s.as_object())
        SB_CHECK(m.first == "motion" || m.first == "frames" || m.first == "seconds",
                 "[idmap] {}: unknown key {} (a segment has \"motion\" and \"frames\" or \"seconds\")", it.label,
                 io::json::quote(m.first));
      if (motion->is_string()) {
        it.motion = resolve_motion(trim(motion->as_string()), ctx, it.label);
      } else {
        SB_CHECK(motion->is_integer(), "[idmap] {}: \"motion\" must be an index or a clip name, got {}", it.label,
                 motion->is_number() ? motion->number_text() : io::json::type_name(motion->type()));
        const int64_t k = motion->as_int();
        SB_CHECK(k >= 0 && k < ctx.motions, "[idmap] {}: motion {} is not trained (the model has K = {} motion{}: {})",
                 it.label, k, ctx.motions, ctx.motions == 1 ? "" : "s", known_motions(ctx));
        it.motion = static_cast<int>(k);
      }
      const io::json::Value* fr = s.find("frames");
      const io::json::Value* sec = s.find("seconds");
      SB_CHECK((fr != nullptr) != (sec != nullptr), "[idmap] {}: give \"frames\" or \"seconds\" (one of them)",
               it.label);
      if (fr) {
        SB_CHECK(fr->is_number(), "[idmap] {}: \"frames\" must be a number, got {}", it.label,
                 io::json::type_name(fr->type()));
        SB_CHECK(fr->as_number() > 0, "[idmap] {}: {} length {}", it.label, fr->as_number() < 0 ? "negative" : "zero",
                 fr->number_text());
        SB_CHECK(fr->as_number() <= static_cast<double>(ctx.max_frames),
                 "[idmap] {}: length {} exceeds the {}-frame limit{}", it.label, fr->number_text(), ctx.max_frames,
                 kLimitWhy);
        SB_CHECK(fr->is_integer(), "[idmap] {}: \"frames\" must be a whole number, got {}", it.label,
                 fr->number_text());
        it.frames = fr->as_int();
      } else {
        SB_CHECK(sec->is_number(), "[idmap] {}: \"seconds\" must be a number, got {}", it.label,
                 io::json::type_name(sec->type()));
        const double v = sec->as_number();
        SB_CHECK(v > 0, "[idmap] {}: {} length {}s", it.label, v < 0 ? "negative" : "zero", sec->number_text());
        SB_CHECK(v * ctx.fps <= static_cast<double>(ctx.max_frames),
                 "[idmap] {}: length {}s exceeds the {}-frame limit{}", it.label, sec->number_text(), ctx.max_frames,
                 kLimitWhy);
        it.frames = static_cast<int64_t>(std::floor(v * ctx.fps + 0.5 + 1e-9));
        SB_CHECK(it.frames > 0, "[idmap] {}: length {}s rounds to 0 frames at {} fps", it.label, sec->number_text(),
                 ctx.fps);
      }
    } else {
      const io::json::Value& r = ramp ? *ramp : *smooth;
      it.transition = true;
      it.kind = ramp ? Transition::ramp : Transition::smooth;
      SB_CHECK(s.size() == 1, "[idmap] {}: a transition object has only its \"{}\" key", it.label,
               transition_name(it.kind));
      if (r.is_string()) {
        it.frames = parse_duration(r.as_string(), ctx, it.label);
      } else {
        SB_CHECK(r.is_number(), "[idmap] {}: the transition length must be frames (a number) or a string like \"0.5s\"",
                 it.label);
        SB_CHECK(r.as_number() > 0, "[idmap] {}: {} length {}", it.label, r.as_number() < 0 ? "negative" : "zero",
                 r.number_text());
        SB_CHECK(r.as_number() <= static_cast<double>(ctx.max_frames),
                 "[idmap] {}: length {} exceeds the {}-frame limit{}", it.label, r.number_text(), ctx.max_frames,
                 kLimitWhy);
        SB_CHECK(r.is_integer(), "[idmap] {}: the transition length must be a whole number of frames, got {}", it.label,
                 r.number_text());
        it.frames = r.as_int();
      }
    }
    items.push_back(std::move(it));
  }
  SB_CHECK(!items.empty(), "[idmap] segments{}: empty map", json_where(*segs));
  return build(items, ctx);
}

IdMap parse_map_json(const std::string& json_text, const MapContext& ctx) {
  io::json::Value doc;
  try {
    doc = io::json::parse(json_text);
  } catch (const sb::Error& e) {
    rethrow_json(e, "JSON map");
  }
  return map_from_json(doc, ctx);
}

IdMap read_map_argument(const std::string& arg, const MapContext& ctx) {
  const std::string t = trim(arg);
  std::error_code ec;
  const bool json_name = t.size() > 5 && lower(t.substr(t.size() - 5)) == ".json";
  // Anything that exists under the name is read as a file, so a FIFO or directory gets the reader's
  // message ("is a FIFO, not a regular file") instead of being parsed as map text.
  if (json_name || (!t.empty() && t[0] != '{' && std::filesystem::exists(std::filesystem::symlink_status(t, ec)))) {
    std::string text;
    try {
      text = io::read_input_file(t, io::kMaxJsonMapBytes, "idmap", "a JSON map");
    } catch (const sb::Error& e) {
      const std::string tag = "[idmap] ";  // "[idmap] PATH: why" -> "[idmap] cannot read the map file PATH: why"
      const std::string m = e.message();
      SB_FAIL("[idmap] cannot read the map file {}", m.compare(0, tag.size(), tag) == 0 ? m.substr(tag.size()) : m);
    }
    // JSON has no byte-order mark (RFC 8259 lets a reader ignore one): skip UTF-8's, name UTF-16's.
    if (io::check_text_encoding(text, t, "idmap") == io::TextStart::utf8_bom) text.erase(0, 3);
    io::json::Value doc;
    try {
      doc = io::json::parse(text);
    } catch (const sb::Error& e) {
      rethrow_json(e, t);
    }
    return map_from_json(doc, ctx);
  }
  if (!t.empty() && t[0] == '{') return parse_map_json(t, ctx);
  return parse_map(arg, ctx);
}

IdMap constant_map(int motion, int64_t frames, int64_t motions) {
  SB_CHECK(motions >= 1 && motion >= 0 && motion < motions, "[idmap] motion {} is not trained (K = {})", motion,
           motions);
  SB_CHECK(frames >= 1, "[idmap] a map needs at least one frame, got {}", frames);
  IdMap m;
  m.motions = motions;
  m.frames = frames;
  m.weights.assign(static_cast<size_t>(frames * motions), 0.0);
  for (int64_t t = 0; t < frames; ++t) m.weights[static_cast<size_t>(t * motions + motion)] = 1.0;
  MapSegment s;
  s.motion = motion;
  s.frames = frames;
  m.segments.push_back(s);
  return m;
}

IdMap map_from_weights(const std::vector<double>& weights, int64_t frames, int64_t motions) {
  return weights_map(weights, frames, motions, [](int64_t t) { return fmt::format("frame {}", t); });
}

std::string clip_name_problem(const std::string& name) {
  if (name.empty()) return "an empty name cannot be written in a map";
  if (is_reserved(name)) return "'" + name + "' is a reserved word of the map grammar (ramp, smooth)";
  if (all_digits(name)) return "'" + name + "' is all digits and would read as a motion index";
  if (name.find(',') != std::string::npos) return "'" + name + "' contains ',', which separates map tokens";
  if (trim(name) != name) return "'" + name + "' starts or ends with white space";
  for (unsigned char c : name)
    if (c < 0x20 || c == 0x7F) return "'" + name + "' contains a control character";
  return "";
}

void check_clip_names(const std::vector<std::string>& names) {
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string why = clip_name_problem(names[i]);
    SB_CHECK(why.empty(), "[idmap] clip {} cannot be named in maps: {}", i, why);
    for (size_t j = 0; j < i; ++j)
      SB_CHECK(names[j] != names[i], "[idmap] clips {} and {} are both named '{}'", j, i, names[i]);
  }
}

// ---- encodings ---------------------------------------------------------------------------------------

IdEncoding parse_id_encoding(const std::string& s) {
  if (s == "auto") return IdEncoding::automatic;
  if (s == "scalar") return IdEncoding::scalar;
  if (s == "onehot") return IdEncoding::onehot;
  SB_FAIL("[idmap] id_encoding must be auto, scalar or onehot, got '{}'", s);
}

const char* id_encoding_name(IdEncoding e) {
  switch (e) {
    case IdEncoding::automatic:
      return "auto";
    case IdEncoding::scalar:
      return "scalar";
    case IdEncoding::onehot:
      return "onehot";
  }
  return "?";
}

IdEncoding resolve_id_encoding(IdEncoding e, int64_t motions) {
  if (e != IdEncoding::automatic) return e;
  return motions <= 2 ? IdEncoding::scalar : IdEncoding::onehot;
}

int64_t onehot_block(int64_t motions) { return std::max<int64_t>(6, motions); }

int64_t map_channels(IdEncoding e, int64_t motions, int64_t entities, int64_t feature_channels) {
  return resolve_id_encoding(e, motions) == IdEncoding::scalar ? feature_channels : onehot_block(motions) * entities;
}

EncodedMap encode_map(const IdMap& map, IdEncoding encoding, int64_t entities, int64_t feature_channels) {
  SB_CHECK(map.motions >= 1 && map.frames >= 1 && static_cast<int64_t>(map.weights.size()) == map.motions * map.frames,
           "[idmap] malformed map: {} weights for {} frames x {} motions", map.weights.size(), map.frames, map.motions);
  SB_CHECK(entities >= 1 && feature_channels >= 1, "[idmap] need entities >= 1 and channels >= 1, got {} and {}",
           entities, feature_channels);
  EncodedMap out;
  out.encoding = resolve_id_encoding(encoding, map.motions);
  out.frames = map.frames;
  out.channels = map_channels(out.encoding, map.motions, entities, feature_channels);
  out.data.assign(static_cast<size_t>(out.channels * out.frames), 0.0f);
  const int64_t T = map.frames, K = map.motions;
  if (out.encoding == IdEncoding::scalar) {
    std::vector<float> v(static_cast<size_t>(T));
    for (int64_t t = 0; t < T; ++t) {
      double s = 0;
      for (int64_t k = 1; k < K; ++k) s += static_cast<double>(k) * map.weight(t, k);
      v[static_cast<size_t>(t)] = static_cast<float>(s);
    }
    for (int64_t c = 0; c < out.channels; ++c) std::copy(v.begin(), v.end(), out.data.begin() + c * T);
  } else {
    const int64_t q = onehot_block(K);
    for (int64_t e = 0; e < entities; ++e)
      for (int64_t k = 0; k < K; ++k) {
        float* row = &out.data[static_cast<size_t>((e * q + k) * T)];
        for (int64_t t = 0; t < T; ++t) row[t] = static_cast<float>(map.weight(t, k));
      }
  }
  return out;
}

}  // namespace sb::model
