// Rotation conventions (SPEC §2, §9): axis matrices as written, Euler <-> matrix for all six orders
// (random and gimbal-locked angles), both 6D layouts, slerp.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <random>

#include "io/rotations.h"

using namespace sb::io;

static const char* kOrders[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};

TEST_CASE("io rotations: axis matrices are SPEC §2's", "[io]") {
  const double t = 0.3, c = std::cos(t), s = std::sin(t);
  Eigen::Matrix3d Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, c, -s, 0, s, c;
  Ry << c, 0, s, 0, 1, 0, -s, 0, c;
  Rz << c, -s, 0, s, c, 0, 0, 0, 1;
  CHECK((axis_rotation(0, t) - Rx).norm() < 1e-15);
  CHECK((axis_rotation(1, t) - Ry).norm() < 1e-15);
  CHECK((axis_rotation(2, t) - Rz).norm() < 1e-15);
  // Channel order is product order: "Zrotation Yrotation Xrotation" means Rz * Ry * Rx.
  const Eigen::Vector3d deg(10, 20, 30);
  const double k = 3.14159265358979323846 / 180;
  CHECK((euler_to_matrix(deg, EulerOrder::parse("ZYX")) -
         axis_rotation(2, 10 * k) * axis_rotation(1, 20 * k) * axis_rotation(0, 30 * k))
            .norm() < 1e-14);
}

TEST_CASE("io rotations: Euler -> matrix -> 6D -> matrix -> Euler, all six orders", "[io]") {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ang(-180, 180), mid(-89.9, 89.9);
  for (const char* name : kOrders) {
    const EulerOrder o = EulerOrder::parse(name);
    CHECK(o.name() == name);
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d e(ang(rng), mid(rng), ang(rng));
      const Eigen::Matrix3d R = euler_to_matrix(e, o);
      for (Rot6d layout : {Rot6d::rows, Rot6d::columns}) {
        const Eigen::Matrix3d R2 = sixd_to_matrix(matrix_to_6d(R, layout), layout);
        REQUIRE((R2 - R).norm() < 1e-12);
        const Eigen::Vector3d e2 = matrix_to_euler(R2, o);
        REQUIRE((euler_to_matrix(e2, o) - R).norm() < 1e-9);
        // away from gimbal lock the angles themselves come back (middle angle within +-90)
        REQUIRE((e2 - e).norm() < 1e-7);
      }
    }
  }
}

TEST_CASE("io rotations: gimbal lock (middle angle +-90 degrees) still gives the same rotation", "[io]") {
  for (const char* name : kOrders) {
    const EulerOrder o = EulerOrder::parse(name);
    for (double b : {90.0, -90.0})
      for (double a : {-170.0, -30.0, 0.0, 45.0, 120.0}) {
        const Eigen::Matrix3d R = euler_to_matrix(Eigen::Vector3d(a, b, 33.0), o);
        const Eigen::Vector3d e = matrix_to_euler(R, o);
        CHECK((euler_to_matrix(e, o) - R).norm() < 1e-6);
      }
  }
}

TEST_CASE("io rotations: 6D layouts and decoding of non-orthonormal input", "[io]") {
  const Eigen::Matrix3d R = euler_to_matrix(Eigen::Vector3d(12, -40, 77), EulerOrder::parse("XYZ"));
  const auto r = matrix_to_6d(R, Rot6d::rows);
  CHECK(r[0] == R(0, 0));
  CHECK(r[2] == R(0, 2));
  CHECK(r[3] == R(1, 0));
  const auto c = matrix_to_6d(R, Rot6d::columns);
  CHECK(c[1] == R(0, 1));
  CHECK(c[2] == R(1, 0));
  CHECK(c[5] == R(2, 1));
  // Scaled and perturbed rows decode to a rotation whose first row is the normalised first input row.
  Eigen::Matrix<double, 6, 1> noisy = 3.0 * r;
  noisy[4] += 0.2;
  const Eigen::Matrix3d D = sixd_to_matrix(noisy, Rot6d::rows);
  CHECK((D * D.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-12);
  CHECK(D.determinant() == Approx(1.0));
  CHECK((D.row(0) - R.row(0)).norm() < 1e-12);
  // zero input does not produce NaN (eps 1e-8)
  const Eigen::Matrix3d Z = sixd_to_matrix(Eigen::Matrix<double, 6, 1>::Zero(), Rot6d::rows);
  CHECK(Z.allFinite());
}

TEST_CASE("io rotations: slerp end points, midpoint and shortest arc", "[io]") {
  const Eigen::Matrix3d A = axis_rotation(1, 0.2), B = axis_rotation(1, 1.0);
  CHECK((slerp_shortest(A, B, 0.0) - A).norm() < 1e-12);
  CHECK((slerp_shortest(A, B, 1.0) - B).norm() < 1e-12);
  CHECK((slerp_shortest(A, B, 0.5) - axis_rotation(1, 0.6)).norm() < 1e-12);
  // 170 deg -> -170 deg about z goes through 180, not through 0
  const double k = 3.14159265358979323846 / 180;
  const Eigen::Matrix3d M = slerp_shortest(axis_rotation(2, 170 * k), axis_rotation(2, -170 * k), 0.5);
  CHECK((M - axis_rotation(2, 180 * k)).norm() < 1e-9);
  CHECK(rotation_angle_deg(A, B) == Approx(0.8 / k));
}

TEST_CASE("io rotations: unknown Euler order is an error", "[io]") {
  CHECK_THROWS_WITH(EulerOrder::parse("XXY"), Catch::Contains("unknown Euler order"));
  CHECK(EulerOrder::parse("zxy").name() == "ZXY");
}

TEST_CASE("io rotations: the ZYX fast path is matrix_to_euler's ZYX, gimbal lock included", "[io]") {
  // zyx_euler_of must give matrix_to_euler(R, ZYX) bit for bit; the relative form the angles of P^T R
  // within 1e-9 degrees (it forms only the entries read, in another summation order: measured 1e-13).
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-180, 180);
  const EulerOrder zyx = EulerOrder::parse("ZYX");
  double worst = 0;
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3d a(u(rng), u(rng) / 2, u(rng)), b(u(rng), u(rng) / 2, u(rng));
    if (i % 10 == 0) a[1] = i % 20 == 0 ? 90 : -90;  // gimbal lock
    const Eigen::Matrix3d R = euler_to_matrix(a, zyx), P = euler_to_matrix(b, zyx);
    double out[3];
    zyx_euler_of(R, out);
    const Eigen::Vector3d ref = matrix_to_euler(R, zyx);
    for (int k = 0; k < 3; ++k) REQUIRE(out[k] == ref[k]);
    zyx_euler_of_relative(P, R, out);
    const Eigen::Vector3d rel = matrix_to_euler(P.transpose() * R, zyx);
    const Eigen::Matrix3d back = euler_to_matrix(Eigen::Vector3d(out[0], out[1], out[2]), zyx);
    // Compared as rotations (near gimbal lock Z and X trade off), and as angles away from it.
    worst = std::max(worst, rotation_angle_deg(back, P.transpose() * R));
    if (std::abs(rel[1]) < 80)
      for (int k = 0; k < 3; ++k) CHECK(std::abs(out[k] - rel[k]) < 1e-9);
  }
  CHECK(worst < 1e-5);  // acos of a cosine near 1: the angle measure itself resolves only ~1e-6 deg
}

TEST_CASE("io rotations: atan2_fast is std::atan2 within 2 ulp, signed zeros and quadrants included", "[io]") {
  // The Euler decomposition's atan2 (io/rotations.h): measured at most 2 ulp from glibc's over 6e7 random
  // pairs; here 2e6 of them at scales from 2^-40 to 2^40, the boundaries of its three ranges, and the
  // special values, which must match exactly (signed zeros, +-pi, infinities, NaN).
  const auto ulps = [](double a, double b) {
    int64_t i, j;
    std::memcpy(&i, &a, 8);
    std::memcpy(&j, &b, 8);
    i = i < 0 ? INT64_MIN - i : i;
    j = j < 0 ? INT64_MIN - j : j;
    return i > j ? i - j : j - i;
  };
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int64_t worst = 0;
  for (int i = 0; i < 2000000; ++i) {
    const double y = u(rng) * std::ldexp(1.0, static_cast<int>(rng() % 81) - 40), x = u(rng);
    worst = std::max(worst, ulps(detail::atan2_fast(y, x), std::atan2(y, x)));
  }
  for (double r : {0.66, 2.41421356237309504880, 1.0})
    for (double x : {1.0, -1.0, 3e-200, -7e150})
      for (double d : {-1e-16, 0.0, 1e-16}) {
        const double y = r * x * (1 + d);
        worst = std::max({worst, ulps(detail::atan2_fast(y, x), std::atan2(y, x)),
                          ulps(detail::atan2_fast(-y, x), std::atan2(-y, x))});
      }
  CHECK(worst <= 2);
  const double inf = INFINITY, nan = NAN;
  for (double y : {0.0, -0.0, 1.0, -1.0, 1e-310, inf, -inf})
    for (double x : {0.0, -0.0, 1.0, -1.0, 1e-310, inf, -inf}) {
      const double a = detail::atan2_fast(y, x), b = std::atan2(y, x);
      CHECK(a == b);
      CHECK(std::signbit(a) == std::signbit(b));
    }
  CHECK(std::isnan(detail::atan2_fast(nan, 1.0)));
  CHECK(std::isnan(detail::atan2_fast(1.0, nan)));
}

TEST_CASE("io rotations: matrix_to_euler is the formula with std::atan2 within 1e-13 degrees", "[io]") {
  // The one decomposition (detail::euler_from) with atan2_fast against the same SPEC §9 formula with
  // std::atan2, for all six orders, random and gimbal-locked rotations: the tolerance every caller gets.
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> ang(-180, 180);
  double worst = 0;
  for (const char* name : kOrders) {
    const EulerOrder o = EulerOrder::parse(name);
    const int a = o.axes[0], b = o.axes[1], c = o.axes[2];
    for (int i = 0; i < 20000; ++i) {
      Eigen::Vector3d e(ang(rng), ang(rng) / 2, ang(rng));
      if (i % 16 == 0) e[1] = i % 32 == 0 ? 90 : -90;
      const Eigen::Matrix3d R = euler_to_matrix(e, o);
      const double sg = ((b - a + 3) % 3 == 1) ? 1.0 : -1.0;
      const double cb = std::sqrt(R(a, a) * R(a, a) + R(a, b) * R(a, b));
      Eigen::Vector3d ref(0, std::atan2(sg * R(a, c), cb), 0);
      if (cb > 1e-6) {
        ref[0] = std::atan2(-sg * R(b, c), R(c, c));
        ref[2] = std::atan2(-sg * R(a, b), R(a, a));
      } else {
        ref[0] = std::atan2(sg * R(c, b), R(b, b));
      }
      ref /= detail::kDegree;
      worst = std::max(worst, (matrix_to_euler(R, o) - ref).cwiseAbs().maxCoeff());
    }
  }
  CHECK(worst <= 1e-13);
  CHECK(worst > 0);  // the approximation is not glibc's: some angle differs in its last bits
}
