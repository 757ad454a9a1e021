// For CPU-only builds: the elementwise, copy and conversion entry points of kernels/cuda/kernels.h
// (implemented in kernels/cuda/elementwise.cu), each throwing "[op] has no CUDA build" so a CUDA tensor
// fails loudly. Instantiated for the same types as the .cu. Checked by the CPU-only link of the suite.
#include "kernels/cuda/stub.h"

namespace sb::kern::gpu {

template <class T>
void unary(UnaryOp, int64_t, const T*, T*, double) {
  SB_GPU_STUB("unary");
}
template <class T>
void binary(BinaryOp, int, const int64_t*, const T*, const int64_t*, const T*, const int64_t*, T*) {
  SB_GPU_STUB("binary");
}
template <class T>
void where(int, const int64_t*, const T*, const int64_t*, const T*, const int64_t*, const T*, const int64_t*, T*) {
  SB_GPU_STUB("where");
}
template <class T>
void copy_strided(int, const int64_t*, const T*, const int64_t*, T*) {
  SB_GPU_STUB("copy_strided");
}
template <class T>
void copy_into_axis(int64_t, int64_t, int64_t, const T*, int64_t, int64_t, T*) {
  SB_GPU_STUB("copy_into_axis");
}
template <class S, class D>
void convert(int64_t, const S*, D*) {
  SB_GPU_STUB("convert");
}
template <class T>
void fill(int64_t, T*, double) {
  SB_GPU_STUB("fill");
}
void add_to_counter(int64_t*, int64_t) { SB_GPU_STUB("add_to_counter"); }
template <class T>
int64_t count_nonfinite(int64_t, const T*) {
  SB_GPU_STUB("count_nonfinite");
}

#define SB_INST(T)                                                                                            \
  template void unary<T>(UnaryOp, int64_t, const T*, T*, double);                                             \
  template void binary<T>(BinaryOp, int, const int64_t*, const T*, const int64_t*, const T*, const int64_t*, T*); \
  template void where<T>(int, const int64_t*, const T*, const int64_t*, const T*, const int64_t*, const T*,    \
                         const int64_t*, T*);                                                                 \
  template int64_t count_nonfinite<T>(int64_t, const T*);
SB_INST(float)
SB_INST(double)
#undef SB_INST
#define SB_INST_COPY(T)                                                                       \
  template void copy_strided<T>(int, const int64_t*, const T*, const int64_t*, T*);           \
  template void copy_into_axis<T>(int64_t, int64_t, int64_t, const T*, int64_t, int64_t, T*); \
  template void fill<T>(int64_t, T*, double);
SB_INST_COPY(float)
SB_INST_COPY(double)
SB_INST_COPY(int64_t)
#undef SB_INST_COPY
template void convert<float, double>(int64_t, const float*, double*);
template void convert<double, float>(int64_t, const double*, float*);

}  // namespace sb::kern::gpu
