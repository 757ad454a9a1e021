// Id-map modulation out = N(h) (.) (one_plus ? 1 + gamma : gamma) + beta (SPEC §6, contract in
// kernels/modulate.h), forward and backward, on ragged segments. gamma and beta are full tensors laid out
// like h (they come from the per-frame Gamma/B stacks).
// Numerics: statistics are two-pass (mean, then mean of squared deviations) with double accumulators in a
// fixed frame order, rounded to T once; the normalised value is xhat = (h - mean) * rstd in T from those
// rounded statistics, in forward and backward alike, so the saved stats reproduce the forward exactly.
// Parallelism: Instance works per (segment, channel) row, Batch per channel (one thread owns a channel's
// whole sum over segments and frames), None per row; no reductions across threads, so results are
// bit-identical for any thread count.
// Checked by tests/kernels/test_modulate.cpp (naive loops, central finite differences, thread counts).
#include "kernels/modulate.h"

#include <cmath>

#include "base/check.h"
#include "kernels/parallel.h"

namespace sb::kern {
namespace {

constexpr int64_t kMinParallel = 4;

template <class T>
inline T scale_of(bool one_plus, T g) {
  return one_plus ? T(1) + g : g;
}

// Mean and rstd over the frames of the rows [first, first + n) visited by `for_each_row`: a two-pass
// biased variance in double, in the order the rows are visited.
template <class T, class Rows>
void row_stats(Rows&& for_each_row, int64_t n, double eps, T& mean_out, T& rstd_out) {
  double sum = 0.0;
  for_each_row([&](const T* row, int64_t L) {
    for (int64_t t = 0; t < L; ++t) sum += static_cast<double>(row[t]);
  });
  const double mean = sum / static_cast<double>(n);
  double ss = 0.0;
  for_each_row([&](const T* row, int64_t L) {
    for (int64_t t = 0; t < L; ++t) {
      const double dev = static_cast<double>(row[t]) - mean;
      ss += dev * dev;
    }
  });
  const double var = ss / static_cast<double>(n);
  mean_out = static_cast<T>(mean);
  rstd_out = static_cast<T>(1.0 / std::sqrt(var + eps));
}

// out = xhat * scale + beta over one row, xhat = (h - mean) * rstd (or h itself without a norm).
template <class T>
void apply_row(const ModulateDesc& d, bool normed, T mean, T rstd, const T* h, const T* g, const T* b, T* o,
               int64_t L) {
  for (int64_t t = 0; t < L; ++t) {
    const T xhat = normed ? (h[t] - mean) * rstd : h[t];
    o[t] = xhat * scale_of(d.one_plus, g[t]) + b[t];
  }
}

// Backward of one normalisation group given its rows. With computed statistics this is the standard
// batch-norm gradient gh = rstd (dxhat - mean(dxhat) - xhat mean(dxhat xhat)), exact including eps (the
// forward's variance is the biased one of the same group); with given statistics gh = rstd dxhat.
template <class T, class Rows>
void backward_group(const ModulateDesc& d, Rows&& for_each_row, int64_t n, bool normed, T mean, T rstd, bool want_gh) {
  const bool need_sums = normed && !d.use_given_stats && want_gh;
  double s_dx = 0.0, s_dxx = 0.0;
  // Pass 1: the elementwise gradients, and the group sums the normalisation backward needs.
  for_each_row([&](const T* h, const T* g, const T* go, T* gh, T* gg, T* gb, int64_t L) {
    for (int64_t t = 0; t < L; ++t) {
      const T xhat = normed ? (h[t] - mean) * rstd : h[t];
      if (gg) gg[t] = go[t] * xhat;
      if (gb) gb[t] = go[t];
      const T dxhat = go[t] * scale_of(d.one_plus, g[t]);
      if (gh) {
        if (!normed) {
          gh[t] = dxhat;
        } else if (d.use_given_stats) {
          gh[t] = dxhat * rstd;
        }
      }
      if (need_sums) {
        s_dx += static_cast<double>(dxhat);
        s_dxx += static_cast<double>(dxhat) * static_cast<double>(xhat);
      }
    }
  });
  if (!need_sums) return;
  // Pass 2: gh from the group means, in double, rounded once.
  const double m_dx = s_dx / static_cast<double>(n), m_dxx = s_dxx / static_cast<double>(n);
  const double r = static_cast<double>(rstd);
  for_each_row([&](const T* h, const T* g, const T* go, T* gh, T*, T*, int64_t L) {
    for (int64_t t = 0; t < L; ++t) {
      const T xhat = (h[t] - mean) * rstd;
      const T dxhat = go[t] * scale_of(d.one_plus, g[t]);
      gh[t] = static_cast<T>(r * (static_cast<double>(dxhat) - m_dx - static_cast<double>(xhat) * m_dxx));
    }
  });
}

template <class T>
inline T* offset_or_null(T* p, int64_t off) {
  return p ? p + off : nullptr;
}

}  // namespace

void check_modulate_args(const char* op, const ModulateDesc& d, const Segments& s) {
  SB_CHECK(d.channels >= 0, "[{}] expected a non-negative channel count, got {}", op, d.channels);
  SB_CHECK(d.norm == NormKind::None || d.norm == NormKind::Instance || d.norm == NormKind::Batch,
           "[{}] expected norm None, Instance or Batch, got {}", op, static_cast<int>(d.norm));
  SB_CHECK(d.eps >= 0.0, "[{}] expected eps >= 0, got {}", op, d.eps);
  for (int64_t k = 0; k < s.count; ++k)
    SB_CHECK(s.len[k] >= 1, "[{}] expected segment lengths >= 1, got {} for segment {}", op, s.len[k], k);
}

template <class T>
void modulate_forward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* beta, T* out,
                      T* mean, T* rstd) {
  check_modulate_args("modulate", d, s);
  const int64_t C = d.channels;
  const bool normed = d.norm != NormKind::None;
  if (normed && d.use_given_stats)
    SB_CHECK(mean != nullptr && rstd != nullptr, "[modulate] expected given mean and rstd, got null");
  auto row_off = [&](int64_t k, int64_t c) { return C * s.start[k] + c * s.len[k]; };

  if (d.norm == NormKind::Batch) {
    if (s.count == 0) return;  // no frames: the statistics are undefined and nothing is written
    parallel_for(
        C,
        [&](int64_t c) {
          T mu, rs;
          if (d.use_given_stats) {
            mu = mean[c];
            rs = rstd[c];
          } else {
            auto rows = [&](auto&& f) {
              for (int64_t k = 0; k < s.count; ++k) f(h + row_off(k, c), s.len[k]);
            };
            row_stats<T>(rows, s.total, d.eps, mu, rs);
            if (mean) mean[c] = mu;
            if (rstd) rstd[c] = rs;
          }
          for (int64_t k = 0; k < s.count; ++k) {
            const int64_t o = row_off(k, c);
            apply_row(d, true, mu, rs, h + o, gamma + o, beta + o, out + o, s.len[k]);
          }
        },
        kMinParallel);
    return;
  }

  // None and Instance: one row (segment k, channel c) is one normalisation group.
  parallel_for(
      s.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C, L = s.len[k], o = row_off(k, c);
        T mu = T(0), rs = T(1);
        if (normed) {
          if (d.use_given_stats) {
            mu = mean[r];
            rs = rstd[r];
          } else {
            auto rows = [&](auto&& f) { f(h + o, L); };
            row_stats<T>(rows, L, d.eps, mu, rs);
            if (mean) mean[r] = mu;  // (count x C): index k * C + c = r
            if (rstd) rstd[r] = rs;
          }
        }
        apply_row(d, normed, mu, rs, h + o, gamma + o, beta + o, out + o, L);
      },
      kMinParallel);
}

template <class T>
void modulate_backward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* gout,
                       const T* mean, const T* rstd, T* gh, T* ggamma, T* gbeta) {
  check_modulate_args("modulate_backward", d, s);
  const int64_t C = d.channels;
  const bool normed = d.norm != NormKind::None;
  if (normed)
    SB_CHECK(mean != nullptr && rstd != nullptr, "[modulate_backward] expected saved mean and rstd, got null");
  auto row_off = [&](int64_t k, int64_t c) { return C * s.start[k] + c * s.len[k]; };

  if (d.norm == NormKind::Batch) {
    if (s.count == 0) return;
    parallel_for(
        C,
        [&](int64_t c) {
          auto rows = [&](auto&& f) {
            for (int64_t k = 0; k < s.count; ++k) {
              const int64_t o = row_off(k, c);
              f(h + o, gamma + o, gout + o, offset_or_null(gh, o), offset_or_null(ggamma, o), offset_or_null(gbeta, o),
                s.len[k]);
            }
          };
          backward_group<T>(d, rows, s.total, true, mean[c], rstd[c], gh != nullptr);
        },
        kMinParallel);
    return;
  }

  parallel_for(
      s.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C, L = s.len[k], o = row_off(k, c);
        auto rows = [&](auto&& f) {
          f(h + o, gamma + o, gout + o, offset_or_null(gh, o), offset_or_null(ggamma, o), offset_or_null(gbeta, o), L);
        };
        const T mu = normed ? mean[r] : T(0), rs = normed ? rstd[r] : T(1);
        backward_group<T>(d, rows, L, normed, mu, rs, gh != nullptr);
      },
      kMinParallel);
}

SB_INSTANTIATE_CPU_KERNELS(SB_MODULATE_KERNELS)

}  // namespace sb::kern
