// Checkpoint: the generic container behind skelblend model files — an ordered list of named entries
// (tensors with dtype, shape and exact bits; UTF-8 text such as JSON options; int64 and double scalars)
// with a versioned, checksummed, deterministic binary form (byte layout: docs/checkpoint-format.md).
// The trainer decides which entries a model holds; this layer only guarantees that what was put comes back
// bit for bit, and that a truncated, corrupted, foreign or newer file is an sb::Error naming the file
// ("[checkpoint] FILE: ..."), never a crash or a huge allocation: every length read from a file is checked
// against the bytes that remain before anything is allocated. Tests: tests/io/test_checkpoint.cpp.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "engine/tensor.h"

namespace sb::io {

// The file's first 8 bytes and the newest layout this build writes (and reads, with every older one).
inline constexpr char kCheckpointMagic[8] = {'S', 'K', 'B', 'L', 'E', 'N', 'D', '\0'};
inline constexpr uint32_t kCheckpointFormatVersion = 1;

// Type tags as stored in the file (fixed numbers: the format does not depend on enum order).
enum class EntryType : uint8_t { Tensor = 1, Text = 2, I64 = 3, F64 = 4 };
const char* entry_type_name(EntryType t);

// CRC-64/XZ (ECMA-182 polynomial, reflected, init and xorout all ones): the checksum of the format.
// Chainable: crc64(b, nb, crc64(a, na)) == crc64 of a followed by b.
uint64_t crc64(const void* data, size_t size, uint64_t crc = 0);

class Checkpoint {
 public:
  // `kind` says what the file is for ("model"); 1-64 characters of [a-z0-9_.-].
  explicit Checkpoint(std::string kind = "model");

  const std::string& kind() const { return kind_; }
  // Throws "[checkpoint] FILE: holds a 'x', expected a 'model'" unless kind() == kind.
  void require_kind(const std::string& kind) const;
  // Where this came from, for messages: the path given to load() or the `source` of from_bytes(); empty
  // for a checkpoint built in memory. Never stored in the bytes.
  const std::string& source() const { return source_; }
  // The CRC-64 stored in the file this was read from (a content id: identical runs give identical
  // files), 0 for a checkpoint that was not read.
  uint64_t file_checksum() const { return file_checksum_; }

  // Adding entries: names are 1-1024 bytes of UTF-8 without NUL; a name already present is an error.
  // put_tensor copies the tensor's current values (any device, any strides) right away, so the caller
  // may keep training it; text must be valid UTF-8.
  void put_tensor(const std::string& name, const Tensor& t);
  void put_text(const std::string& name, std::string text);
  void put_i64(const std::string& name, int64_t v);
  void put_f64(const std::string& name, double v);

  bool has(const std::string& name) const { return index_.count(name) != 0; }
  size_t size() const { return entries_.size(); }
  std::vector<std::string> names() const;  // in insertion (file) order
  EntryType type(const std::string& name) const;

  // Getters throw "[checkpoint] FILE: no entry 'name'" or "... entry 'name' is a text, not a tensor".
  // tensor() returns a fresh contiguous CPU tensor with the stored dtype, shape and bits.
  Tensor tensor(const std::string& name) const;
  DType tensor_dtype(const std::string& name) const;
  const Shape& tensor_shape(const std::string& name) const;
  const std::string& text(const std::string& name) const;
  int64_t i64(const std::string& name) const;
  double f64(const std::string& name) const;

  // The file image: the same entries in the same order give the same bytes.
  std::vector<uint8_t> to_bytes() const;
  // Parses and verifies a file image; `source` names it in errors.
  static Checkpoint from_bytes(const uint8_t* data, size_t size, const std::string& source = "<memory>");
  static Checkpoint from_bytes(const std::vector<uint8_t>& bytes, const std::string& source = "<memory>");

  // save() writes atomically (io/atomic_file.h) and replaces an existing file: --force is the CLI's check.
  void save(const std::string& path) const;
  static Checkpoint load(const std::string& path);

 private:
  struct Entry {
    std::string name;
    EntryType type = EntryType::Text;
    DType dtype = DType::F32;    // tensors
    Shape shape;                 // tensors
    std::vector<uint8_t> bytes;  // tensors: little-endian elements, row-major
    std::string text;            // text
    int64_t i64 = 0;             // i64
    double f64 = 0.0;            // f64 (bit-exact, NaN payloads included)
  };
  const Entry& find(const std::string& name, EntryType want) const;
  void add(Entry e);

  std::string kind_;
  std::string source_;
  uint64_t file_checksum_ = 0;
  std::vector<Entry> entries_;
  std::unordered_map<std::string, size_t> index_;
};

}  // namespace sb::io
