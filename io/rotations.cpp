// Rotation conventions of SPEC §2/§9 written once: every other io/ file goes through these functions.
// Checked by tests/io/test_rotations.cpp (all six Euler orders, 6D layouts, slerp end points, gimbal lock).
#include "io/rotations.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "base/check.h"

namespace sb::io {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
}  // namespace

std::string EulerOrder::name() const {
  std::string s;
  for (int a : axes) s += static_cast<char>('X' + a);
  return s;
}

EulerOrder EulerOrder::parse(const std::string& s) {
  SB_CHECK(s.size() == 3, "[rotation] unknown Euler order '{}' (expected one of XYZ XZY YXZ YZX ZXY ZYX)", s);
  EulerOrder o;
  int seen = 0;
  for (int i = 0; i < 3; ++i) {
    int c = std::toupper(static_cast<unsigned char>(s[i]));
    SB_CHECK(c >= 'X' && c <= 'Z' && !(seen & (1 << (c - 'X'))),
             "[rotation] unknown Euler order '{}' (expected one of XYZ XZY YXZ YZX ZXY ZYX)", s);
    seen |= 1 << (c - 'X');
    o.axes[i] = c - 'X';
  }
  return o;
}

Eigen::Matrix3d axis_rotation(int axis, double t) {
  const double c = std::cos(t), s = std::sin(t);
  Eigen::Matrix3d R;
  switch (axis) {
    case 0:
      R << 1, 0, 0, 0, c, -s, 0, s, c;
      break;
    case 1:
      R << c, 0, s, 0, 1, 0, -s, 0, c;
      break;
    default:
      R << c, -s, 0, s, c, 0, 0, 0, 1;
      break;
  }
  return R;
}

Eigen::Matrix3d euler_to_matrix(const Eigen::Vector3d& deg, const EulerOrder& o) {
  return axis_rotation(o.axes[0], deg[0] * kDeg) * axis_rotation(o.axes[1], deg[1] * kDeg) *
         axis_rotation(o.axes[2], deg[2] * kDeg);
}

Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& R, const EulerOrder& o) {
  Eigen::Vector3d out;
  detail::euler_from([&](int r, int c) { return R(r, c); }, o.axes[0], o.axes[1], o.axes[2], out.data());
  return out;
}

Eigen::Matrix<double, 6, 1> matrix_to_6d(const Eigen::Matrix3d& R, Rot6d layout) {
  Eigen::Matrix<double, 6, 1> r;
  if (layout == Rot6d::rows)
    r << R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2);
  else
    r << R(0, 0), R(0, 1), R(1, 0), R(1, 1), R(2, 0), R(2, 1);
  return r;
}

static Eigen::Vector3d normalised(const Eigen::Vector3d& v) { return v / std::max(v.norm(), 1e-8); }

Eigen::Matrix3d sixd_to_matrix(const Eigen::Matrix<double, 6, 1>& r, Rot6d layout) {
  Eigen::Vector3d a, b;
  if (layout == Rot6d::rows) {
    a << r[0], r[1], r[2];
    b << r[3], r[4], r[5];
  } else {
    a << r[0], r[2], r[4];
    b << r[1], r[3], r[5];
  }
  const Eigen::Vector3d x = normalised(a);
  const Eigen::Vector3d z = normalised(x.cross(b));
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  if (layout == Rot6d::rows) {
    R.row(0) = x.transpose();
    R.row(1) = y.transpose();
    R.row(2) = z.transpose();
  } else {
    R.col(0) = x;
    R.col(1) = y;
    R.col(2) = z;
  }
  return R;
}

Eigen::Quaterniond slerp_shortest(const Eigen::Quaterniond& qa, const Eigen::Quaterniond& qb_in, double w) {
  Eigen::Vector4d a = qa.normalized().coeffs(), b = qb_in.normalized().coeffs();
  double d = a.dot(b);
  if (d < 0) {  // q and -q are the same rotation: take the shorter arc
    b = -b;
    d = -d;
  }
  Eigen::Vector4d out;
  if (d > 1.0 - 1e-10) {  // angle < ~3e-5 rad: normalised lerp (error ~ angle^3) avoids dividing by sin(~0)
    out = (1 - w) * a + w * b;
  } else {
    const double th = std::acos(std::min(1.0, d));
    const double s = std::sin(th);
    out = (std::sin((1 - w) * th) / s) * a + (std::sin(w * th) / s) * b;
  }
  out.normalize();
  return Eigen::Quaterniond(out[3], out[0], out[1], out[2]);
}

Eigen::Matrix3d slerp_shortest(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double w) {
  return slerp_shortest(Eigen::Quaterniond(a), Eigen::Quaterniond(b), w).toRotationMatrix();
}

Eigen::Matrix3d project_to_rotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((U * V.transpose()).determinant() < 0) D(2, 2) = -1;  // a reflection is not a rotation
  return U * D * V.transpose();
}

double rotation_angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) / kDeg;
}

}  // namespace sb::io
