// CPU Adam update (kernels/adam.h). Elementwise, so thread-count independent.
#include "kernels/adam.h"

#include <cmath>

#include "kernels/parallel.h"

namespace sb::kern {

template <class T>
void adam_update(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, const AdamHyper& h) {
  const double t = static_cast<double>(*step);
  const T bc1 = static_cast<T>(1.0 - std::pow(h.beta1, t));
  const T bc2_sqrt = static_cast<T>(std::sqrt(1.0 - std::pow(h.beta2, t)));
  const T lr = static_cast<T>(h.lr), b1 = static_cast<T>(h.beta1), b2 = static_cast<T>(h.beta2),
          eps = static_cast<T>(h.eps);
  const T step_size = lr / bc1;
  const int64_t grain = 1 << 14;
  parallel_for((n + grain - 1) / grain, [&](int64_t c) {
    const int64_t b = c * grain, e = std::min(n, b + grain);
    for (int64_t i = b; i < e; ++i) {
      const T gi = g[i];
      m[i] = b1 * m[i] + (T(1) - b1) * gi;
      v[i] = b2 * v[i] + (T(1) - b2) * gi * gi;
      const T denom = std::sqrt(v[i]) / bc2_sqrt + eps;
      p[i] = p[i] - step_size * (m[i] / denom);
    }
  });
}

SB_INSTANTIATE_CPU_KERNELS(SB_ADAM_KERNELS)

}  // namespace sb::kern
