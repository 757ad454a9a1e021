// Structure-aware fuzzing of model files (issue 8): each case takes the tiny model, edits one entry the
// way a crafted file would (numbers to extremes, negatives, NaN or off by one; tensors resized, retyped
// or poisoned; JSON values swapped, removed, duplicated or retyped, arrays lengthened or shortened;
// strings emptied, made huge or not UTF-8; entries dropped), re-seals the CRC-64, and then loads the file,
// resumes a trainer from it and generates / blends / reconstructs with it in process. Every case must
// either work — writing BVH text the strict reader accepts — or throw an sb::Error that names the file;
// anything else (a crash, a sanitizer report, another exception type) fails.
//
// The normal suite runs a seeded, bounded number of cases (seconds). SKELBLEND_FUZZ_CASES and
// SKELBLEND_FUZZ_SEED set the count and the seed: .ci/run uses them for a longer run under ASan + UBSan.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <limits>
#include <random>

#include "support/model_edit.h"

using namespace sb;
using namespace sb::test;
using io::json::Value;

namespace {

uint64_t env_or(const char* name, uint64_t fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtoull(v, nullptr, 10) : fallback;
}

class Fuzzer {
 public:
  explicit Fuzzer(uint64_t seed) : gen_(seed) {}

  size_t pick(size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(gen_); }
  template <class T>
  const T& pick(const std::vector<T>& v) {
    return v[pick(v.size())];
  }
  bool coin(int one_in) { return pick(static_cast<size_t>(one_in)) == 0; }

  // Wrapping arithmetic: v may itself be an extreme, and signed overflow would be the test's own UB.
  static int64_t wrap(uint64_t u) { return static_cast<int64_t>(u); }
  int64_t int_value(int64_t v) {
    const uint64_t u = static_cast<uint64_t>(v);
    const std::vector<int64_t> c{0,
                                 -1,
                                 1,
                                 wrap(u - 1),
                                 wrap(u + 1),
                                 wrap(0 - u),
                                 wrap(2 * u + 1),
                                 1000000000,
                                 -100000000,
                                 5000,
                                 int64_t(1) << 31,
                                 std::numeric_limits<int64_t>::min(),
                                 std::numeric_limits<int64_t>::max()};
    return pick(c);
  }
  double real_value(double v) {
    const std::vector<double> c{std::nan(""),
                                std::numeric_limits<double>::infinity(),
                                -std::numeric_limits<double>::infinity(),
                                0.0,
                                -v,
                                2 * v,
                                v * (1 + 1e-15),
                                1e300,
                                -1e300,
                                1e-300,
                                1e-5,
                                1e9,
                                -1.0};
    return pick(c);
  }
  // Finite JSON numbers only (JSON has no NaN).
  Value json_number(const Value& v) {
    const double d = v.as_number();
    if (v.is_integer() && coin(2)) {
      const uint64_t i = static_cast<uint64_t>(v.as_int());
      return Value(pick(std::vector<int64_t>{wrap(i - 1), wrap(i + 1), wrap(0 - i), -1, 0, 1000000000, -100000000, 5000,
                                             99, std::numeric_limits<int64_t>::max()}));
    }
    return Value(pick(std::vector<double>{-d, 2 * d, 1e300, -1e300, 0.5, 1e-300, 9.3e18, d + 0.25}));
  }

  // Integer tensors are edited as integers (a double round trip of an extreme would be an overflowing
  // conversion: undefined behaviour of the test itself).
  static Tensor make(const std::vector<double>& v, const Shape& shape, DType dt) {
    if (dt != DType::I64) return from_vector(v, shape, dt);
    std::vector<int64_t> w;
    for (double x : v) w.push_back(std::isfinite(x) && std::abs(x) < 9e18 ? static_cast<int64_t>(x) : -1);
    return from_indices(w, shape);
  }
  Tensor tensor_edit(const Tensor& t) {
    std::vector<double> v = t.dtype() == DType::I64 ? std::vector<double>() : t.to_vector();
    std::vector<int64_t> iv = t.dtype() == DType::I64 ? t.to_std<int64_t>() : std::vector<int64_t>();
    if (t.dtype() == DType::I64)
      for (int64_t x : iv) v.push_back(static_cast<double>(x));
    const size_t n = v.size();
    switch (pick(6)) {
      case 0:  // one element to an extreme
        if (n) {
          const size_t i = pick(n);
          if (t.dtype() == DType::I64) {
            iv[i] = int_value(iv[i]);
            return from_indices(iv, t.shape());
          }
          v[i] = real_value(v[i]);
        }
        break;
      case 1: {  // one element fewer or more (flattened)
        std::vector<double> w = v;
        if (!w.empty() && coin(2))
          w.pop_back();
        else
          w.push_back(w.empty() ? 1.0 : w[0]);
        return make(w, {static_cast<int64_t>(w.size())}, t.dtype());
      }
      case 2:  // another dtype
        return make(v, t.shape(),
                    t.dtype() == DType::F32   ? DType::F64
                    : t.dtype() == DType::F64 ? DType::I64
                                              : DType::F32);
      case 3:  // the same elements in another shape
        if (t.dim() == 2) return make(v, {t.size(1), t.size(0)}, t.dtype());
        return make(v, {1, static_cast<int64_t>(n)}, t.dtype());
      case 4:  // empty
        return make({}, {0}, t.dtype());
      default:  // every element scaled hugely (finite)
        if (t.dtype() == DType::I64) {
          for (auto& x : iv) x = wrap(static_cast<uint64_t>(x) * 1000003u);
          return from_indices(iv, t.shape());
        }
        for (auto& x : v) x *= 1e30;
        break;
    }
    return make(v, t.shape(), t.dtype());
  }

  // Every path in a JSON document (keys, array indices as text).
  void paths(const Value& v, std::vector<std::string>& cur, std::vector<std::vector<std::string>>& out) {
    out.push_back(cur);
    if (v.is_object()) {
      for (const auto& [k, x] : v.as_object()) {
        cur.push_back(k);
        paths(x, cur, out);
        cur.pop_back();
      }
    } else if (v.is_array()) {
      // Long arrays: a few indices, not all (the first, the last and some in between).
      const size_t n = v.size();
      for (size_t i = 0; i < n; ++i) {
        if (n > 8 && i != 0 && i + 1 != n && !coin(4)) continue;
        cur.push_back(std::to_string(i));
        paths(v[i], cur, out);
        cur.pop_back();
      }
    }
  }
  static const Value* at(const Value& v, const std::vector<std::string>& p) {
    const Value* x = &v;
    for (const auto& k : p) {
      if (x->is_object())
        x = x->find(k);
      else if (x->is_array())
        x = &(*x)[std::stoul(k)];
      if (!x) return nullptr;
    }
    return x;
  }

  // One edit of a JSON document; a string marked kBadUtf8 is made invalid UTF-8 at the byte level later.
  std::string json_edit(const std::string& text) {
    const Value doc = io::json::parse(text);
    std::vector<std::string> cur;
    std::vector<std::vector<std::string>> all;
    paths(doc, cur, all);
    std::vector<std::string> p = pick(all);
    if (p.empty()) return coin(2) ? "{}" : "[]";
    const Value other = *at(doc, pick(all));  // a value from elsewhere, for swaps
    const JsonEdit f = [&](const Value& v) -> std::optional<Value> {
      switch (pick(7)) {
        case 0:
          return std::nullopt;  // removed
        case 1:
          return other;  // swapped in from elsewhere
        case 2:
          return pick(std::vector<Value>{Value(), Value(true), Value::array(), Value::object(), Value("x"), Value(0)});
        case 3:  // arrays: longer or shorter
          if (v.is_array()) {
            Value::Array a = v.as_array();
            if (!a.empty() && coin(2))
              a.pop_back();
            else
              a.push_back(a.empty() ? Value(0) : a[pick(a.size())]);
            return Value::array(a);
          }
          [[fallthrough]];
        default:
          if (v.is_number()) return json_number(v);
          if (v.is_string()) return string_value(v.as_string());
          if (v.is_bool()) return Value(!v.as_bool());
          return other;
      }
    };
    return io::json::dump(json_edited(doc, p, 0, f));
  }

  Value string_value(const std::string& s) {
    switch (pick(7)) {
      case 0:
        return Value("");
      case 1:
        return Value(std::string(100000, 'x'));
      case 2:
        return Value("ramp");
      case 3:
        return Value(s + "\n{");
      case 4:
        return Value(std::string(kBadUtf8));
      case 5:
        return Value("0");
      default:
        return Value(s + "," + s);
    }
  }
  std::string text_edit(const std::string& text) {
    bool json = false;
    try {
      io::json::parse(text);
      json = true;
    } catch (const sb::Error&) {}
    if (json && !coin(10)) return json_edit(text);
    return string_value(text).as_string();
  }

  // The marker is replaced by the same number of bytes that are not UTF-8, after serialisation.
  static constexpr const char* kBadUtf8 = "@@not-utf8@@";

 private:
  std::mt19937_64 gen_;
};

// The file image of `ck` with every kBadUtf8 marker turned into invalid UTF-8 and the CRC-64 re-sealed.
std::vector<uint8_t> sealed(const io::Checkpoint& ck) {
  std::vector<uint8_t> b = ck.to_bytes();
  const std::string m = Fuzzer::kBadUtf8;
  bool changed = false;
  for (size_t i = 0; i + m.size() <= b.size(); ++i)
    if (std::equal(m.begin(), m.end(), b.begin() + static_cast<std::ptrdiff_t>(i))) {
      b[i] = 0xC0, b[i + 1] = 0x80;  // an overlong NUL
      changed = true;
    }
  if (changed) {
    const uint64_t crc = io::crc64(b.data(), b.size() - 8);
    for (int k = 0; k < 8; ++k) b[b.size() - 8 + k] = static_cast<uint8_t>(crc >> (8 * k));
  }
  return b;
}

}  // namespace

TEST_CASE("model fuzz: edited entries with a valid checksum load and run, or fail naming the file", "[model][fuzz]") {
  const TinyModelFile& f = tiny_model_file();
  const io::Checkpoint good = io::Checkpoint::load(f.path);
  // Weights and optimizer moments are most of the entries but few kinds of check: they get a quarter of
  // the cases, the structural entries the rest.
  std::vector<std::string> bulk, structure;
  for (const auto& n : good.names())
    (n.rfind("net.", 0) == 0 || n.rfind("train.adam", 0) == 0 || n.rfind("train.pool", 0) == 0 ? bulk : structure)
        .push_back(n);
  const uint64_t cases = env_or("SKELBLEND_FUZZ_CASES", 20), seed = env_or("SKELBLEND_FUZZ_SEED", 1);
  Fuzzer fz(seed);
  const model::Options o = model::model_options(f.path);
  model::Trainer trainer(tiny_motions(f, o), o);
  const std::string p = f.dir + "/fuzz.skb", out = f.dir + "/fuzz-out.bvh";
  int loaded = 0, refused = 0;
  for (uint64_t c = 0; c < cases; ++c) {
    const std::string name = fz.coin(4) ? fz.pick(bulk) : fz.pick(structure);
    std::string what;
    io::Checkpoint ck = good;
    if (fz.coin(15)) {
      what = "removed";
      ck = with_entry(good, name, [](io::Checkpoint&) {});
    } else {
      switch (good.type(name)) {
        case io::EntryType::I64: {
          const int64_t v = fz.int_value(good.i64(name));
          what = std::to_string(v);
          ck = with_i64(good, name, v);
          break;
        }
        case io::EntryType::F64: {
          const double v = fz.real_value(good.f64(name));
          what = fmt::format("{}", v);
          ck = with_f64(good, name, v);
          break;
        }
        case io::EntryType::Tensor: {
          const Tensor t = fz.tensor_edit(good.tensor(name));
          what = t.describe();
          ck = with_tensor(good, name, t);
          break;
        }
        case io::EntryType::Text: {
          const std::string t = fz.text_edit(good.text(name));
          what = t.size() > 300 ? t.substr(0, 300) + "..." : t;
          ck = with_text(good, name, t);
          break;
        }
      }
    }
    {
      const std::vector<uint8_t> b = sealed(ck);
      std::FILE* fh = std::fopen(p.c_str(), "wb");
      REQUIRE(fh != nullptr);
      REQUIRE(std::fwrite(b.data(), 1, b.size(), fh) == b.size());
      REQUIRE(std::fclose(fh) == 0);
    }
    INFO("case " << c << " (seed " << seed << "): entry '" << name << "' := " << what);
    try {
      model::Model m = model::load_model(p);
      ++loaded;
      // The IK's step count is a valid option up to its maximum; keep the fuzz loop fast.
      if (m.options.i64("foot_fix_iters") > 20) m.options.set("foot_fix_iters", "20");
      try {
        use_model(m, out);
      } catch (const sb::Error& e) {
        // After a successful load, only a numerically unusable output may fail, and it names the output.
        INFO(e.message());
        CHECK((e.message().find(out) != std::string::npos || e.message().find(p) != std::string::npos));
      }
    } catch (const sb::Error& e) {
      ++refused;
      INFO(e.message());
      CHECK(e.message().find(p) != std::string::npos);
    }
    try {
      model::restore_trainer(trainer, p);
    } catch (const sb::Error& e) {
      INFO(e.message());
      CHECK(e.message().find(p) != std::string::npos);
    }
    // inspect through the binary now and then (its printing is not in a library); rc 0 or 1, never a crash.
    if (c % 8 == 0) {
      const CliRun r = run_cli("inspect " + p);
      CHECK((r.rc == 0 || r.rc == 1));
      if (r.rc == 1) CHECK_THAT(r.err, Catch::Contains(p));
    }
  }
  WARN("model fuzz: " << cases << " cases (seed " << seed << "): " << loaded << " loaded, " << refused << " refused");
}
