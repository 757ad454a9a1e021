// Rotations of the motion representation (SPEC §2 and §9): elementary axis rotations, Euler angles of
// all six orders <-> matrices, 6D encodings (rows, the default, and the blending code's columns) and
// quaternion slerp. Checked by tests/io/test_rotations.cpp (random round trips for every order).
#pragma once
#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <string>

namespace sb::io {

// An Euler order as the axes of R = R_a * R_b * R_c (0 = x, 1 = y, 2 = z), i.e. the order in which a BVH
// joint lists its rotation channels. {2, 1, 0} is "ZYX" (CMU files).
struct EulerOrder {
  std::array<int, 3> axes{0, 1, 2};
  std::string name() const;                       // "XYZ", "ZYX", ...
  static EulerOrder parse(const std::string& s);  // case-insensitive "xyz"...; throws sb::Error otherwise
  bool operator==(const EulerOrder& o) const { return axes == o.axes; }
  bool operator!=(const EulerOrder& o) const { return axes != o.axes; }
};

// R_x, R_y, R_z as SPEC §2 writes them (column vectors, child -> parent), angle in radians.
Eigen::Matrix3d axis_rotation(int axis, double radians);

// R = R_a(v0) R_a(v1) R_a(v2) for angles in degrees listed in the order's channel order.
Eigen::Matrix3d euler_to_matrix(const Eigen::Vector3d& degrees, const EulerOrder& order);
// The SPEC §9 decomposition (gimbal-lock branch included); degrees, in the order's channel order.
Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& R, const EulerOrder& order);

// atan2(y, x) within 2 ulp of glibc's (which is correctly rounded): Cephes' rational approximation of atan on
// three ranges of |y| / |x|, with one branch-free path for finite input (non-finite input and (0, 0) go to
// std::atan2). Signed zeros and quadrants as std::atan2. About 2.5x glibc's throughput; the Euler decomposition
// makes three calls per joint and frame, which were a third of a glTF clip's load time. Checked against
// std::atan2 on random, scaled and special inputs by tests/io/test_rotations.cpp.
namespace detail {
__attribute__((always_inline)) inline double atan2_fast(double y, double x) {
  const double ax = std::fabs(x), ay = std::fabs(y);
  constexpr double kMax = 1.7976931348623157e308;
  if (!(ax <= kMax && ay <= kMax) || !(ax > 0 || ay > 0)) return std::atan2(y, x);
  // atan(|y| / |x|) = base + atan(u): u = |y| / |x| up to 0.66, (|y| - |x|) / (|y| + |x|) with base pi/4 up
  // to tan(3 pi / 8), -|x| / |y| with base pi/2 above (Cephes atan.c); then pi - that for x < 0.
  constexpr double kT3P8 = 2.41421356237309504880;
  const bool big = ay > kT3P8 * ax, small = !big && ay <= 0.66 * ax;
  const double u = (big ? -ax : small ? ay : ay - ax) / (big ? ay : small ? ax : ay + ax);
  const double z = u * u;
  const double p =
      (((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z -
       1.228866684490136173410e2) *
          z -
      6.485021904942025371773e1;
  const double q =
      ((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z + 4.328810604912902668951e2) * z +
       4.853903996359136964868e2) *
          z +
      1.945506571482613964425e2;
  const double w = u + u * (z * p / q);
  // base + w (x >= 0) or pi - base - w (x < 0), each constant as a double and the rest of its value.
  static constexpr double kHi[6] = {0.0,
                                    7.85398163397448278999e-01,
                                    1.57079632679489655800e+00,
                                    3.14159265358979311600e+00,
                                    2.35619449019234483700e+00,
                                    1.57079632679489655800e+00};
  static constexpr double kLo[6] = {0.0,
                                    3.06161699786838301793e-17,
                                    6.12323399573676603587e-17,
                                    1.22464679914735320717e-16,
                                    9.18485099360514905380e-17,
                                    6.12323399573676603587e-17};
  const bool neg = std::signbit(x);
  const int k = (big ? 2 : small ? 0 : 1) + (neg ? 3 : 0);
  return std::copysign(kHi[k] + ((neg ? -w : w) + kLo[k]), y);
}

// The SPEC §9 decomposition of the matrix whose entry (r, c) is e(r, c), for axes (a, b, c), into out[0..2]
// (degrees): matrix_to_euler's one formula. The scene reader's per-frame path calls it with ZYX fixed (the
// indices fold at compile time) and, in the relative form, with e the entries of P^T R, computing only the five
// it reads. zyx_euler_of is bit-identical to matrix_to_euler(R, ZYX), the relative form to matrix_to_euler(P^T
// R, ZYX) up to the product's rounding (tests/io/test_rotations.cpp). Its angles are atan2_fast's.
constexpr double kDegree = 3.14159265358979323846 / 180.0;
template <class E>
__attribute__((always_inline)) inline void euler_from(const E& e, int a, int b, int c, double* out) {
  // Cyclic orders (xyz, yzx, zxy) have sign +1, the others -1.
  const double sg = ((b - a + 3) % 3 == 1) ? 1.0 : -1.0;
  const double raa = e(a, a), rab = e(a, b);
  const double cb = std::sqrt(raa * raa + rab * rab);
  const double tb = atan2_fast(sg * e(a, c), cb);
  double ta, tc;
  if (cb > 1e-6) {
    ta = atan2_fast(-sg * e(b, c), e(c, c));
    tc = atan2_fast(-sg * rab, raa);
  } else {  // gimbal lock: the third angle is folded into the first
    tc = 0.0;
    ta = atan2_fast(sg * e(c, b), e(b, b));
  }
  // A product, not a division (three fewer divisions per call; one rounding either way).
  constexpr double kToDegrees = 180.0 / 3.14159265358979323846;
  out[0] = ta * kToDegrees;
  out[1] = tb * kToDegrees;
  out[2] = tc * kToDegrees;
}
}  // namespace detail
inline void zyx_euler_of(const Eigen::Matrix3d& R, double* out) {
  detail::euler_from(
      [&](int r, int c) __attribute__((always_inline)) { return R(r, c); }, 2, 1, 0, out);
}
inline void zyx_euler_of_relative(const Eigen::Matrix3d& P, const Eigen::Matrix3d& R, double* out) {
  detail::euler_from(
      [&](int r, int c) __attribute__((always_inline)) { return P.col(r).dot(R.col(c)); }, 2, 1, 0, out);
}

enum class Rot6d { rows, columns };
// rows: [R00 R01 R02 R10 R11 R12]; columns: [R00 R01 R10 R11 R20 R21].
Eigen::Matrix<double, 6, 1> matrix_to_6d(const Eigen::Matrix3d& R, Rot6d layout = Rot6d::rows);
// Gram-Schmidt decoding (rows: on rows, columns: on columns), eps 1e-8 against zero vectors.
Eigen::Matrix3d sixd_to_matrix(const Eigen::Matrix<double, 6, 1>& r, Rot6d layout = Rot6d::rows);

// Shortest-arc spherical interpolation between two rotations (w in [0, 1]).
Eigen::Quaterniond slerp_shortest(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double w);
Eigen::Matrix3d slerp_shortest(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double w);

// Nearest rotation to an arbitrary 3x3 matrix (SVD projection; used for the mean rest pose).
Eigen::Matrix3d project_to_rotation(const Eigen::Matrix3d& M);

// Angle of R_a^T R_b in degrees (a distance for tests and warnings).
double rotation_angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace sb::io
