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

// matrix_to_euler(R, ZYX) written into out[0..2] with the same arithmetic on the five entries it reads (the
// scene reader's per-frame path: no EulerOrder dispatch, no Vector3d); the relative form is the angles of
// P^T R, computing only those entries of the product. Bit-identical to matrix_to_euler(R, ZYX) and to
// matrix_to_euler(P^T R, ZYX) up to the product's rounding (tests/io/test_rotations.cpp).
namespace detail {
constexpr double kDegree = 3.14159265358979323846 / 180.0;
template <class E>
inline void zyx_from(const E& e, double* out) {
  const double r21 = e(2, 1), r22 = e(2, 2);
  const double cb = std::sqrt(r22 * r22 + r21 * r21);
  const double tb = std::atan2(-e(2, 0), cb);
  double ta, tc;
  if (cb > 1e-6) {
    ta = std::atan2(e(1, 0), e(0, 0));
    tc = std::atan2(r21, r22);
  } else {  // gimbal lock: the X angle is folded into Z
    tc = 0.0;
    ta = std::atan2(-e(0, 1), e(1, 1));
  }
  out[0] = ta / kDegree;
  out[1] = tb / kDegree;
  out[2] = tc / kDegree;
}
}  // namespace detail
inline void zyx_euler_of(const Eigen::Matrix3d& R, double* out) {
  detail::zyx_from([&](int r, int c) { return R(r, c); }, out);
}
inline void zyx_euler_of_relative(const Eigen::Matrix3d& P, const Eigen::Matrix3d& R, double* out) {
  detail::zyx_from([&](int r, int c) { return P.col(r).dot(R.col(c)); }, out);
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
