// The formulas of the elementwise ops (kernels/elementwise.h), one definition compiled for the host and,
// under nvcc, for the device: kernels/cpu/elementwise.cpp and kernels/cuda/elementwise.cu both map with
// these, so the backends compute every element by the same expression (std:: math resolves to the
// device's functions of the operand's precision under nvcc). Checked by the engine's elementwise tests and
// tests/parity/parity_table.cpp.
#pragma once
#include <cmath>

#include "kernels/elementwise.h"
#include "kernels/host_device.h"

namespace sb::kern {

template <class T>
SB_HOST_DEVICE inline T apply_unary(UnaryOp op, T x, T p) {
  switch (op) {
    case UnaryOp::Neg:
      return -x;
    case UnaryOp::Abs:
      return std::abs(x);
    case UnaryOp::Exp:
      return std::exp(x);
    case UnaryOp::Log:
      return std::log(x);
    case UnaryOp::Sqrt:
      return std::sqrt(x);
    case UnaryOp::Sigmoid:
      return x >= T(0) ? T(1) / (T(1) + std::exp(-x)) : std::exp(x) / (T(1) + std::exp(x));
    case UnaryOp::Tanh:
      return std::tanh(x);
    case UnaryOp::Square:
      return x * x;
    case UnaryOp::LeakyRelu:
      return x > T(0) ? x : x * p;
    case UnaryOp::LeakyMask:
      return x > T(0) ? T(1) : p;
    case UnaryOp::PowScalar:
      return p == T(2) ? x * x : std::pow(x, p);
    case UnaryOp::AddScalar:
      return x + p;
    case UnaryOp::MulScalar:
      return x * p;
    case UnaryOp::RsubScalar:
      return p - x;
    case UnaryOp::ClampMin:
      return x > p ? x : p;
    case UnaryOp::StepGt:
      return x > p ? T(1) : T(0);
    case UnaryOp::ReciprocalOrZero:
      return x != T(0) ? T(1) / x : T(0);
    case UnaryOp::Sign:
      return x > T(0) ? T(1) : (x < T(0) ? T(-1) : T(0));
  }
  return x;
}

template <class T>
SB_HOST_DEVICE inline T apply_binary(BinaryOp op, T a, T b) {
  switch (op) {
    case BinaryOp::Add:
      return a + b;
    case BinaryOp::Sub:
      return a - b;
    case BinaryOp::Mul:
      return a * b;
    case BinaryOp::Div:
      return a / b;
  }
  return a;
}

}  // namespace sb::kern
