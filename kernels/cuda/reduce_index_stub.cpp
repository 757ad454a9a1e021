// For CPU-only builds: the reduction, indexing and small linear-algebra entry points of
// kernels/cuda/kernels.h (implemented in kernels/cuda/reduce_index.cu), each throwing "[op] has no CUDA
// build" so a CUDA tensor fails loudly. Instantiated for the same types as the .cu. Checked by the
// CPU-only link of the suite.
#include "kernels/cuda/stub.h"

namespace sb::kern::gpu {

template <class T>
void sum_rows(int64_t, int64_t, const T*, T*) {
  SB_GPU_STUB("sum_rows");
}
template <class T>
void max_rows(int64_t, int64_t, const T*, T*, int64_t*) {
  SB_GPU_STUB("max_rows");
}
template <class T>
void norm_rows(int64_t, int64_t, const T*, T*) {
  SB_GPU_STUB("norm_rows");
}
template <class T>
void cumsum(int64_t, int64_t, int64_t, bool, const T*, T*) {
  SB_GPU_STUB("cumsum");
}
template <class T>
void index_select(int64_t, int64_t, int64_t, const int64_t*, int64_t, const T*, T*) {
  SB_GPU_STUB("index_select");
}
template <class T>
void index_add(int64_t, int64_t, int64_t, const int64_t*, int64_t, const T*, T*) {
  SB_GPU_STUB("index_add");
}
template <class T>
void cross3(int64_t, int64_t, const T*, const T*, T*) {
  SB_GPU_STUB("cross3");
}
template <class T>
void matmul(int64_t, int64_t, int64_t, int64_t, const T*, const T*, T*) {
  SB_GPU_STUB("matmul");
}

#define SB_INST(T)                                                                                   \
  template void sum_rows<T>(int64_t, int64_t, const T*, T*);                                         \
  template void norm_rows<T>(int64_t, int64_t, const T*, T*);                                        \
  template void max_rows<T>(int64_t, int64_t, const T*, T*, int64_t*);                               \
  template void cumsum<T>(int64_t, int64_t, int64_t, bool, const T*, T*);                            \
  template void index_select<T>(int64_t, int64_t, int64_t, const int64_t*, int64_t, const T*, T*); \
  template void index_add<T>(int64_t, int64_t, int64_t, const int64_t*, int64_t, const T*, T*);    \
  template void cross3<T>(int64_t, int64_t, const T*, const T*, T*);                               \
  template void matmul<T>(int64_t, int64_t, int64_t, int64_t, const T*, const T*, T*);
SB_INST(float)
SB_INST(double)
#undef SB_INST

}  // namespace sb::kern::gpu
