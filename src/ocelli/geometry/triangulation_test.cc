#include "ocelli/geometry/triangulation.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// Normalised projection of a world point by a cam_from_world pose.
Eigen::Vector2d Project(const Matrix34d& P, const Eigen::Vector3d& X) {
  const Eigen::Vector3d p = P.leftCols<3>() * X + P.col(3);
  return p.head<2>() / p.z();
}

std::vector<Matrix34d> RingOfCameras(int n, double radius_mm, const Eigen::Vector3d& target) {
  std::vector<Matrix34d> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    const Eigen::Vector3d eye(radius_mm * std::cos(a), radius_mm * std::sin(a), 400.0);
    poses.push_back(LookAt(eye, target, Eigen::Vector3d::UnitZ()).ToMatrix3x4());
  }
  return poses;
}

TEST(TriangulateDlt, ExactWithoutNoise) {
  const Eigen::Vector3d target(10, -20, 30);
  for (int n = 2; n <= 8; ++n) {
    const auto poses = RingOfCameras(n, 1200, target);
    const Eigen::Vector3d X(55.5, -80.25, 120.0);
    std::vector<Eigen::Vector2d> xy;
    for (const auto& P : poses) xy.push_back(Project(P, X));
    const auto r = TriangulateDlt(poses, xy);
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_LT((*r - X).norm(), 1e-8) << "n = " << n;
  }
}

TEST(TriangulateDlt, DegenerateCases) {
  const Eigen::Vector3d target(0, 0, 0);
  auto poses = RingOfCameras(2, 1000, target);
  const Eigen::Vector3d X(0, 0, 0);
  std::vector<Eigen::Vector2d> xy = {Project(poses[0], X)};
  EXPECT_EQ(TriangulateDlt(std::span(poses).first(1), xy).status().code(), StatusCode::kDegenerate);
  // Two cameras side by side looking along the same direction at a point far away: the
  // rays through the same normalised coordinates are parallel.
  const Rigid3d a =
      LookAt(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 1000), -Eigen::Vector3d::UnitY());
  const Rigid3d b =
      LookAt(Eigen::Vector3d(100, 0, 0), Eigen::Vector3d(100, 0, 1000), -Eigen::Vector3d::UnitY());
  std::vector<Matrix34d> par = {a.ToMatrix3x4(), b.ToMatrix3x4()};
  std::vector<Eigen::Vector2d> same = {Eigen::Vector2d(0.1, 0.05), Eigen::Vector2d(0.1, 0.05)};
  EXPECT_EQ(TriangulateDlt(par, same).status().code(), StatusCode::kDegenerate);
  // Rays that meet behind both cameras: b looks right of a's ray but the lines cross at
  // negative depth.
  std::vector<Eigen::Vector2d> behind = {Eigen::Vector2d(0.1, 0.0), Eigen::Vector2d(0.2, 0.0)};
  const auto rb = TriangulateDlt(par, behind);
  EXPECT_EQ(rb.status().code(), StatusCode::kDegenerate) << rb.status().message();
  // Both views from one centre.
  const Rigid3d c =
      LookAt(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1000, 0, 1000), -Eigen::Vector3d::UnitY());
  std::vector<Matrix34d> one_centre = {a.ToMatrix3x4(), c.ToMatrix3x4()};
  const Eigen::Vector3d Y(300, 0, 1000);
  std::vector<Eigen::Vector2d> xy2 = {Project(one_centre[0], Y), Project(one_centre[1], Y)};
  EXPECT_EQ(TriangulateDlt(one_centre, xy2).status().code(), StatusCode::kDegenerate);
}

TEST(RefinePointLm, ConvergesToTruthAndGivesInformation) {
  const auto poses = RingOfCameras(4, 1200, Eigen::Vector3d::Zero());
  const Eigen::Vector3d X(30, 40, -50);
  std::vector<Eigen::Vector2d> xy;
  for (const auto& P : poses) xy.push_back(Project(P, X));
  auto residual = [&](int i, const Eigen::Vector3d& x, Eigen::Vector2d* r, Matrix23d* J) {
    const Eigen::Vector3d p = poses[i].leftCols<3>() * x + poses[i].col(3);
    if (p.z() <= 0) return false;
    *r = p.head<2>() / p.z() - xy[i];
    Matrix23d d;
    d << 1 / p.z(), 0, -p.x() / (p.z() * p.z()), 0, 1 / p.z(), -p.y() / (p.z() * p.z());
    *J = d * poses[i].leftCols<3>();
    return true;
  };
  Eigen::Vector3d x0 = X + Eigen::Vector3d(20, -15, 10);
  PointLmSummary summary;
  ASSERT_TRUE(RefinePointLm(4, residual, PointLmOptions{}, &x0, &summary));
  EXPECT_LT((x0 - X).norm(), 1e-7);
  EXPECT_LT(summary.final_cost, 1e-20);
  EXPECT_GT(summary.initial_cost, 1e-6);
  const auto cov = PointCovarianceFromInformation(summary.information, 1.0);
  ASSERT_TRUE(cov.has_value());
  EXPECT_TRUE(cov->isApprox(cov->transpose()));
  EXPECT_GT(cov->eigenvalues().real().minCoeff(), 0.0);
  EXPECT_FALSE(PointCovarianceFromInformation(Eigen::Matrix3d::Zero(), 1.0).has_value());
}

// Against Eigen's LDLT on random symmetric positive definite matrices of condition up to
// 1e6 (damped normal matrices are far better); a singular one gives a non-finite x.
TEST(SolveSymmetric3, AgreesWithLdlt) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Matrix3d Q =
        Eigen::Quaterniond(DrawVector4(u, rng)).normalized().toRotationMatrix();
    const Eigen::Vector2d e = DrawVector2(u, rng);
    const Eigen::Vector3d ev(1.0, std::pow(10.0, 3 * (e.x() + 1)), std::pow(10.0, 3 * (e.y() + 1)));
    const Eigen::Matrix3d A = Q * ev.asDiagonal() * Q.transpose();
    const Eigen::Vector3d b = DrawVector3(u, rng);
    const Eigen::Vector3d x = SolveSymmetric3(A, b);
    const Eigen::Vector3d ref = A.ldlt().solve(b);
    // Backward stable: the error is of the order of cond(A) * eps * |A^-1| |b|, where
    // |A^-1| = 1 (the smallest eigenvalue is 1).
    EXPECT_LT((x - ref).norm(), 1e-9 * b.norm()) << k;
  }
  Eigen::Matrix3d singular = Eigen::Matrix3d::Identity();
  singular(2, 2) = 0;
  EXPECT_FALSE(SolveSymmetric3(singular, Eigen::Vector3d(1, 2, 3)).allFinite());
}

TEST(Rays, ClosestPointsAndDistance) {
  Ray3d a{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitX()};
  Ray3d b{Eigen::Vector3d(5, -3, 2), Eigen::Vector3d::UnitY()};
  const auto c = ClosestPointsOfRays(a, b);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->distance, 2.0, 1e-12);
  EXPECT_TRUE(c->midpoint.isApprox(Eigen::Vector3d(5, 0, 1)));
  EXPECT_NEAR(c->s, 5.0, 1e-12);
  EXPECT_NEAR(c->t, 3.0, 1e-12);
  // Parallel, and crossing behind b's origin.
  EXPECT_FALSE(RayPairMidpoint(a, Ray3d{Eigen::Vector3d(0, 1, 0), Eigen::Vector3d::UnitX()}));
  EXPECT_FALSE(RayPairMidpoint(a, Ray3d{Eigen::Vector3d(5, 3, 2), Eigen::Vector3d::UnitY()}));
  EXPECT_NEAR(RayPointDistance(a, Eigen::Vector3d(7, 3, 4)), 5.0, 1e-12);
  EXPECT_NEAR(RayPointDistance(a, Eigen::Vector3d(-3, 0, 4)), 5.0, 1e-12);  // behind: to origin
}

}  // namespace
}  // namespace ocelli
