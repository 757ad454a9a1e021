// Element types and device tags of engine tensors.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

namespace sb {

// float32 for training, float64 for gradient checks, int64 for indices and counters (RNG offsets).
enum class DType : uint8_t { F32, F64, I64 };
enum class Device : uint8_t { CPU, CUDA };

inline size_t dtype_size(DType d) { return d == DType::F32 ? 4 : 8; }
inline const char* dtype_name(DType d) { return d == DType::F32 ? "float32" : d == DType::F64 ? "float64" : "int64"; }
inline const char* device_name(Device d) { return d == Device::CPU ? "cpu" : "cuda"; }

template <class T>
struct dtype_of;
template <>
struct dtype_of<float> {
  static constexpr DType value = DType::F32;
};
template <>
struct dtype_of<double> {
  static constexpr DType value = DType::F64;
};
template <>
struct dtype_of<int64_t> {
  static constexpr DType value = DType::I64;
};

}  // namespace sb
