// The arithmetic of one frame of the fused contact loss (kernels/contact_loss.h), compiled for the host
// and, under nvcc, for the device: kernels/cpu/contact_loss.cpp and kernels/cuda/contact_loss.cu both
// evaluate a frame with these functions, so the backends differ only where the device's exp rounds
// differently from the host's. The formulas follow the composite of model/net/kinematics.cpp step by
// step: Gram-Schmidt with x / max(||x||, 1e-8), the sigmoid of kernels/elementwise_formulas.h, the
// gradient of a zero norm taken as 0. Checked through the kernels' tests (tests/kernels/test_contact_loss.cpp).
#pragma once
#include <cmath>
#include <cstdint>

#include "kernels/contact_loss.h"
#include "kernels/elementwise_formulas.h"
#include "kernels/host_device.h"

namespace sb::kern::contact {

// Features of one segment: channel ch of frame t at f[ch * L + t].
template <class T>
struct Frame {
  const T* f;
  int64_t L, t;
  SB_HOST_DEVICE T at(int64_t ch) const { return f[ch * L + t]; }
};

template <class T>
SB_HOST_DEVICE inline void cross3(const T* a, const T* b, T* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
template <class T>
SB_HOST_DEVICE inline T dot3(const T* a, const T* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
template <class T>
SB_HOST_DEVICE inline T eps_of() {
  return static_cast<T>(1e-8);
}

// The two 3-vectors a, b of joint j's 6D rotation (rows: the first two rows of R; columns: its first two
// columns).
template <class T>
SB_HOST_DEVICE inline void rot6d_inputs(const Frame<T>& fr, int64_t j, bool rows, T* a, T* b) {
  const int64_t c0 = 6 * j;
  for (int i = 0; i < 3; ++i) {
    a[i] = fr.at(c0 + (rows ? i : 2 * i));
    b[i] = fr.at(c0 + (rows ? 3 + i : 2 * i + 1));
  }
}

// R (row-major 3x3) from a, b: x = a / max(||a||, eps), z = n(x × b), y = z × x; x, y, z are R's rows
// (rows layout) or columns.
template <class T>
SB_HOST_DEVICE inline void rot6d_matrix(const T* a, const T* b, bool rows, T* R) {
  const T eps = eps_of<T>();
  const T na = std::sqrt(dot3(a, a));
  const T ma = na > eps ? na : eps;
  T x[3], w[3], y[3], z[3];
  for (int i = 0; i < 3; ++i) x[i] = a[i] / ma;
  cross3(x, b, w);
  const T nw = std::sqrt(dot3(w, w));
  const T mw = nw > eps ? nw : eps;
  for (int i = 0; i < 3; ++i) z[i] = w[i] / mw;
  cross3(z, x, y);
  for (int i = 0; i < 3; ++i) {
    R[rows ? i : 3 * i] = x[i];
    R[rows ? 3 + i : 3 * i + 1] = y[i];
    R[rows ? 6 + i : 3 * i + 2] = z[i];
  }
}

// The gradient of <gR, R(a, b)> with respect to a and b (R as rot6d_matrix computes it).
template <class T>
SB_HOST_DEVICE inline void rot6d_backward(const T* a, const T* b, bool rows, const T* gR, T* ga, T* gb) {
  const T eps = eps_of<T>();
  const T na = std::sqrt(dot3(a, a));
  const T ma = na > eps ? na : eps;
  T x[3], w[3], z[3], gx[3], gy[3], gz[3], t1[3], t2[3];
  for (int i = 0; i < 3; ++i) x[i] = a[i] / ma;
  cross3(x, b, w);
  const T nw = std::sqrt(dot3(w, w));
  const T mw = nw > eps ? nw : eps;
  for (int i = 0; i < 3; ++i) z[i] = w[i] / mw;
  for (int i = 0; i < 3; ++i) {
    gx[i] = gR[rows ? i : 3 * i];
    gy[i] = gR[rows ? 3 + i : 3 * i + 1];
    gz[i] = gR[rows ? 6 + i : 3 * i + 2];
  }
  // y = z × x: d/dz = x × gy, d/dx = gy × z.
  cross3(x, gy, t1);
  cross3(gy, z, t2);
  for (int i = 0; i < 3; ++i) gz[i] += t1[i], gx[i] += t2[i];
  // z = w / max(||w||, eps): the quotient's two terms, the second only where the clamp passes ||w||.
  T gw[3];
  const T cw = nw > eps ? dot3(gz, w) / (mw * mw) / nw : T(0);
  for (int i = 0; i < 3; ++i) gw[i] = gz[i] / mw - cw * w[i];
  // w = x × b: d/dx = b × gw, d/db = gw × x.
  cross3(b, gw, t1);
  cross3(gw, x, gb);
  for (int i = 0; i < 3; ++i) gx[i] += t1[i];
  const T ca = na > eps ? dot3(gx, a) / (ma * ma) / na : T(0);
  for (int i = 0; i < 3; ++i) ga[i] = gx[i] / ma - ca * a[i];
}

template <class T>
SB_HOST_DEVICE inline void rotation_of(const ContactChains& g, const Frame<T>& fr, int64_t j, T* R) {
  T a[3], b[3];
  rot6d_inputs(fr, j, g.rows_layout, a, b);
  rot6d_matrix(a, b, g.rows_layout, R);
}

// Contact c's position relative to the root at this frame: with the chain 0 = j_0, ..., j_m,
// l = R_0 u_1, u_i = o_i + R_i u_{i+1}, u_m = o_m (o_i: joint j_i's offset, off: the segment's (J, 3)).
template <class T>
SB_HOST_DEVICE inline void contact_local(const ContactChains& g, int c, const Frame<T>& fr, const T* off, T* l) {
  const int m = g.path_len[c] - 1;
  if (m == 0) {
    l[0] = l[1] = l[2] = T(0);
    return;
  }
  T u[3], R[9], v[3];
  const int jm = g.path[c][m];
  for (int d = 0; d < 3; ++d) u[d] = off[3 * jm + d];
  for (int i = m - 1; i >= 0; --i) {
    const int j = g.path[c][i];
    rotation_of(g, fr, j, R);
    for (int r = 0; r < 3; ++r) v[r] = R[3 * r] * u[0] + R[3 * r + 1] * u[1] + R[3 * r + 2] * u[2];
    for (int d = 0; d < 3; ++d) u[d] = i > 0 ? off[3 * j + d] + v[d] : v[d];
  }
  for (int d = 0; d < 3; ++d) l[d] = u[d];
}

// The weight of a contact label and its derivative.
template <class T>
SB_HOST_DEVICE inline T weight_arg(bool paper, T label) {
  return paper ? label : (label + T(-0.5)) * T(12);
}
template <class T>
SB_HOST_DEVICE inline T contact_weight(bool paper, T label) {
  return apply_unary(UnaryOp::Sigmoid, weight_arg(paper, label), T(0));
}
template <class T>
SB_HOST_DEVICE inline T contact_weight_grad(bool paper, T label) {
  const T s = contact_weight(paper, label);
  const T d = s * (T(1) - s);
  return paper ? d : d * T(12);
}

// d_{c,t} = p_c(t) - p_c(t-1) for t >= 1: the root's step (dx_t, h_t - h_{t-1}, dz_t) plus the change of the
// contact's position relative to the root (loc: the segment's local positions, frame-major nc x 3).
template <class T>
SB_HOST_DEVICE inline void contact_step(const ContactChains& g, int c, const Frame<T>& fr, const T* loc, T* d) {
  const int64_t rb = 6 * (g.joints + g.contacts), t = fr.t, nc = g.contacts;
  const T* lt = loc + (t * nc + c) * 3;
  const T* lp = loc + ((t - 1) * nc + c) * 3;
  d[0] = fr.at(rb) + (lt[0] - lp[0]);
  d[1] = (fr.at(rb + 1) - fr.f[(rb + 1) * fr.L + t - 1]) + (lt[1] - lp[1]);
  d[2] = fr.at(rb + 2) + (lt[2] - lp[2]);
}

// The loss terms of frame t >= 1, summed over the contacts in order (not yet divided by L nc).
template <class T>
SB_HOST_DEVICE inline T frame_term(const ContactChains& g, const Frame<T>& fr, const T* loc) {
  T e = T(0);
  for (int c = 0; c < g.contacts; ++c) {
    T d[3];
    contact_step(g, c, fr, loc, d);
    const T v = std::sqrt(dot3(d, d));
    const T w = contact_weight(g.paper_form, fr.at(6 * (g.joints + c)));
    e += (g.paper_form ? v * v : v) * w;
  }
  return e;
}

// kappa * d(g(v) w)/d d_{c,t} at frame t >= 1 (0 for a zero step in the every_stage form).
template <class T>
SB_HOST_DEVICE inline void step_grad(const ContactChains& g, int c, const Frame<T>& fr, const T* loc, T kappa, T* a) {
  T d[3];
  contact_step(g, c, fr, loc, d);
  const T w = contact_weight(g.paper_form, fr.at(6 * (g.joints + c)));
  if (g.paper_form) {
    const T k2 = kappa * w * T(2);
    for (int i = 0; i < 3; ++i) a[i] = d[i] * k2;
    return;
  }
  const T v = std::sqrt(dot3(d, d));
  const T k1 = v != T(0) ? kappa * w / v : T(0);
  for (int i = 0; i < 3; ++i) a[i] = d[i] * k1;
}

// Writes the gradient of kappa * sum_{t>=1} sum_c g(v) w into frame t's C channels of gf (segment base, the
// layout of f): every channel of the frame, 0 where nothing depends on it. u holds a chain's u_i.
template <class T>
SB_HOST_DEVICE inline void frame_backward(const ContactChains& g, const Frame<T>& fr, const T* off, const T* loc,
                                          T kappa, T* gf) {
  const int64_t C = g.channels(), L = fr.L, t = fr.t, rb = 6 * (g.joints + g.contacts);
  for (int64_t ch = 0; ch < C; ++ch) gf[ch * L + t] = T(0);
  for (int c = 0; c < g.contacts; ++c) {
    T at[3] = {T(0), T(0), T(0)}, an[3] = {T(0), T(0), T(0)}, q[3];
    if (t >= 1) step_grad(g, c, fr, loc, kappa, at);
    if (t + 1 < L) step_grad(g, c, Frame<T>{fr.f, L, t + 1}, loc, kappa, an);
    for (int i = 0; i < 3; ++i) q[i] = at[i] - an[i];
    const int64_t lc = 6 * (g.joints + c);
    if (t >= 1) {
      T d[3];
      contact_step(g, c, fr, loc, d);
      const T v = std::sqrt(dot3(d, d));
      gf[lc * L + t] += kappa * (g.paper_form ? v * v : v) * contact_weight_grad(g.paper_form, fr.at(lc));
      // x_t and z_t enter d_{c,t} alone; the height enters d_{c,t} and, with a minus, d_{c,t+1}.
      gf[rb * L + t] += at[0];
      gf[(rb + 2) * L + t] += at[2];
    }
    gf[(rb + 1) * L + t] += q[1];
    // The chain: l = R_0 u_1, u_i = o_i + R_i u_{i+1}. dL/dR_i = r_i u_{i+1}^T, r_0 = q, r_{i+1} = R_i^T r_i.
    const int m = g.path_len[c] - 1;
    if (m == 0) continue;
    T u[kContactMaxPath][3], R[9], r[3], nr[3], gR[9], a[3], b[3], ga[3], gb[3];
    for (int d = 0; d < 3; ++d) u[m][d] = off[3 * g.path[c][m] + d];
    for (int i = m - 1; i >= 1; --i) {
      const int j = g.path[c][i];
      rotation_of(g, fr, j, R);
      for (int k = 0; k < 3; ++k)
        u[i][k] = off[3 * j + k] + (R[3 * k] * u[i + 1][0] + R[3 * k + 1] * u[i + 1][1] + R[3 * k + 2] * u[i + 1][2]);
    }
    for (int d = 0; d < 3; ++d) r[d] = q[d];
    for (int i = 0; i < m; ++i) {
      const int j = g.path[c][i];
      rot6d_inputs(fr, j, g.rows_layout, a, b);
      rot6d_matrix(a, b, g.rows_layout, R);
      for (int p = 0; p < 3; ++p)
        for (int k = 0; k < 3; ++k) gR[3 * p + k] = r[p] * u[i + 1][k];
      rot6d_backward(a, b, g.rows_layout, gR, ga, gb);
      const int64_t c0 = 6 * static_cast<int64_t>(j);
      for (int k = 0; k < 3; ++k) {
        gf[(c0 + (g.rows_layout ? k : 2 * k)) * L + t] += ga[k];
        gf[(c0 + (g.rows_layout ? 3 + k : 2 * k + 1)) * L + t] += gb[k];
      }
      for (int k = 0; k < 3; ++k) nr[k] = R[k] * r[0] + R[3 + k] * r[1] + R[6 + k] * r[2];
      for (int k = 0; k < 3; ++k) r[k] = nr[k];
    }
  }
}

// The fixed sum tree of a segment: lane partials p[0..n) (n = kContactThreads, a power of two) folded
// in place, p[i] += p[i + h] for h = n/2, ..., 1. The CUDA kernel folds its shared array the same way.
template <class T>
SB_HOST_DEVICE inline void fold_step(T* p, int lane, int h) {
  if (lane < h) p[lane] += p[lane + h];
}

}  // namespace sb::kern::contact
