#include "render/epipolar.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <random>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::EigenNear;

Camera At(const Eigen::Vector3d& centre, const Eigen::Matrix3d& world_to_cam, double f = 500) {
  Rigid3d cam_from_world;
  cam_from_world.rotation = Eigen::Quaterniond(world_to_cam);
  cam_from_world.translation = -(world_to_cam * centre);
  return Camera(Intrinsics{f, f, 320, 240, 640, 480}, cam_from_world);
}

double LineDistance(const Eigen::Matrix3d& f, const Eigen::Vector2d& x_virtual,
                    const Eigen::Vector2d& x_ref) {
  const Eigen::Vector3d line = f * x_virtual.homogeneous();
  return std::abs(line.dot(x_ref.homogeneous())) / line.head<2>().norm();
}

TEST(EpipolarGeometry, CorrespondingPointsLieOnTheEpipolarLine) {
  const Camera virtual_camera = At({0, 0, 0}, Eigen::Matrix3d::Identity());
  const Camera reference =
      At({0.7, -0.1, 0.2}, Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix());
  const EpipolarGeometry geometry(virtual_camera, reference);
  ASSERT_FALSE(geometry.centres_coincide());
  const Eigen::Matrix3d f = *geometry.Fundamental();
  for (double depth : {1.0, 3.0, 10.0, 1e6}) {
    const Eigen::Vector2d pixel(100.5, 300.25);
    const Eigen::Vector3d point = virtual_camera.WorldFromImg(pixel, depth);
    const auto expected = reference.ImgFromWorld(point);
    ASSERT_TRUE(expected.has_value());
    EXPECT_LT(LineDistance(f, pixel, *expected), 1e-9) << depth;
    const auto transferred = geometry.Transfer(pixel, depth);
    ASSERT_TRUE(transferred.has_value());
    EXPECT_THAT(*transferred, EigenNear(*expected, 1e-9 * (1 + expected->norm())));
  }
}

TEST(EpipolarGeometry, SegmentStepsLinearlyInInverseDepth) {
  const Camera virtual_camera = At({0, 0, 0}, Eigen::Matrix3d::Identity());
  const Camera reference = At({0.5, 0, 0}, Eigen::Matrix3d::Identity());
  const EpipolarGeometry geometry(virtual_camera, reference);
  const Eigen::Vector2d pixel(200, 100);
  auto segment = geometry.SegmentOf(pixel, 2.0, 8.0);
  ASSERT_TRUE(segment.has_value());
  EXPECT_DOUBLE_EQ(segment->s_min, 1.0 / 8);
  EXPECT_DOUBLE_EQ(segment->s_max, 1.0 / 2);
  // Incremental stepping equals direct transfer at every hypothesis.
  constexpr int kSteps = 16;
  const double ds = (segment->s_max - segment->s_min) / (kSteps - 1);
  Eigen::Vector3d h = segment->At(segment->s_min);
  const Eigen::Vector3d step = ds * segment->b;
  for (int i = 0; i < kSteps; ++i, h += step) {
    const double depth = 1.0 / (segment->s_min + i * ds);
    EXPECT_THAT(h.hnormalized(), EigenNear(*geometry.Transfer(pixel, depth), 1e-9)) << i;
  }
}

TEST(EpipolarGeometry, CoincidentCentresArePureRotation) {
  const Camera virtual_camera = At({1, 2, 3}, Eigen::Matrix3d::Identity());
  const Camera reference =
      At({1, 2, 3}, Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()).toRotationMatrix());
  const EpipolarGeometry geometry(virtual_camera, reference);
  EXPECT_TRUE(geometry.centres_coincide());
  EXPECT_FALSE(geometry.Fundamental().has_value());
  EXPECT_FALSE(geometry.EpipoleInReference().has_value());
  // Every depth maps through the infinite homography.
  const Eigen::Vector2d pixel(50, 60);
  const Eigen::Vector3d mapped = geometry.InfiniteHomography() * pixel.homogeneous();
  for (double depth : {0.5, 5.0}) {
    EXPECT_THAT(*reference.ImgFromWorld(virtual_camera.WorldFromImg(pixel, depth)),
                EigenNear(mapped.hnormalized(), 1e-9));
  }
}

TEST(EpipolarGeometry, EpipoleAtInfinityAndInsideTheImage) {
  const Camera virtual_camera = At({0, 0, 0}, Eigen::Matrix3d::Identity());
  // Side by side, same orientation: the baseline is parallel to the image plane.
  const EpipolarGeometry sideways(virtual_camera, At({1, 0, 0}, Eigen::Matrix3d::Identity()));
  EXPECT_FALSE(sideways.EpipoleInReference().has_value());
  EXPECT_FALSE(sideways.EpipoleInsideReference());
  // One behind the other on the optical axis: the epipole is the principal point.
  const EpipolarGeometry behind(virtual_camera, At({0, 0, -2}, Eigen::Matrix3d::Identity()));
  ASSERT_TRUE(behind.EpipoleInReference().has_value());
  EXPECT_THAT(*behind.EpipoleInReference(), EigenNear(Eigen::Vector2d(320, 240), 1e-9));
  EXPECT_TRUE(behind.EpipoleInsideReference());
}

TEST(EpipolarGeometry, HypothesesBehindTheReferenceAreClippedOrRefused) {
  // The reference stands 5 units in front of the virtual camera, facing it.
  const Camera virtual_camera = At({0, 0, 0}, Eigen::Matrix3d::Identity());
  const Camera reference =
      At({0, 0, 5}, Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix());
  const EpipolarGeometry geometry(virtual_camera, reference);
  const Eigen::Vector2d centre(320, 240);
  // Depths 1..4 are in front of the reference, 6..9 behind it.
  auto front = geometry.SegmentOf(centre, 1, 4);
  ASSERT_TRUE(front.has_value());
  EXPECT_DOUBLE_EQ(front->s_max, 1.0);
  EXPECT_FALSE(geometry.SegmentOf(centre, 6, 9).has_value());
  auto clipped = geometry.SegmentOf(centre, 1, 9);
  ASSERT_TRUE(clipped.has_value());
  EXPECT_NEAR(1.0 / clipped->s_min, 5.0, 1e-6);  // cut at the reference's centre plane
  EXPECT_FALSE(geometry.Transfer(centre, 7).has_value());
}

// 100k random pairs, near-degenerate ones included: baselines 1e-9..1e3,
// focal lengths 10..1e5 px, rotations near 0 and 180 degrees, points out to
// 1e12 baselines away, principal points off the image.
//
// Bound: a point's distance from its epipolar line is at most
//   2e-9 px * (1 + |x_ref| / f) * (1 + (|C_virtual| + |C_ref|) / baseline),
// i.e. relative to the pixel scale, and worse as the baseline gets small
// against the centres' distance from the origin (the relative translation
// then loses digits to cancellation).
// F is rank 2 (s3 <= 1e-12 s1), every pair with coincident centres (one in a
// hundred) is reported as such, and nothing is NaN or Inf.
TEST(EpipolarGeometry, RandomNearDegeneratePairsStayWithinTheErrorBound) {
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> unit(0, 1);
  auto log_uniform = [&](double lo, double hi) {
    return std::exp(std::log(lo) + unit(rng) * (std::log(hi) - std::log(lo)));
  };
  auto random_direction = [&] {
    return Eigen::Vector3d(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5).normalized();
  };
  auto random_rotation = [&](int kind) {
    double angle = kind == 0   ? log_uniform(1e-12, 1e-3)
                   : kind == 1 ? M_PI - log_uniform(1e-12, 1e-3)
                               : unit(rng) * M_PI;
    return Eigen::AngleAxisd(angle, random_direction()).toRotationMatrix();
  };
  auto random_intrinsics = [&] {
    const double f = log_uniform(10, 1e5);
    return Intrinsics{
        f, f * log_uniform(0.5, 2), (unit(rng) * 3 - 1) * 640, (unit(rng) * 3 - 1) * 480, 640, 480};
  };
  int checked = 0, coincident = 0;
  double worst = 0;
  for (int trial = 0; trial < 100000; ++trial) {
    const Eigen::Vector3d c_virtual = log_uniform(1e-3, 1e3) * random_direction();
    const bool same_centre = trial % 100 == 0;
    const double baseline = same_centre ? 0.0 : log_uniform(1e-9, 1e3);
    const Eigen::Vector3d c_ref = c_virtual + baseline * random_direction();
    const Eigen::Matrix3d r_virtual = random_rotation(2);
    const Eigen::Matrix3d r_ref = random_rotation(trial % 3) * r_virtual;
    const Intrinsics k_virtual = random_intrinsics(), k_ref = random_intrinsics();
    Rigid3d pose_v, pose_r;
    pose_v.rotation = Eigen::Quaterniond(r_virtual);
    pose_v.translation = -(r_virtual * c_virtual);
    pose_r.rotation = Eigen::Quaterniond(r_ref);
    pose_r.translation = -(r_ref * c_ref);
    const Camera virtual_camera(k_virtual, pose_v), reference(k_ref, pose_r);
    const EpipolarGeometry geometry(virtual_camera, reference);
    const double scale = c_virtual.norm() + c_ref.norm();

    // Nothing non-finite on any path, whatever the case.
    const Eigen::Vector2d pixel(unit(rng) * 640, unit(rng) * 480);
    ASSERT_EQ(geometry.centres_coincide(), same_centre) << trial;
    if (auto segment = geometry.SegmentOf(pixel, same_centre ? 1e-3 : 1e-3 * baseline, INFINITY)) {
      for (double s : {segment->s_min, segment->s_max, 0.5 * (segment->s_min + segment->s_max)}) {
        ASSERT_TRUE(segment->At(s).allFinite()) << trial;
      }
    }
    ASSERT_TRUE(geometry.InfiniteHomography().allFinite()) << trial;

    if (geometry.centres_coincide()) {
      ++coincident;
      continue;
    }
    const auto f = geometry.Fundamental();
    ASSERT_TRUE(f.has_value());
    ASSERT_TRUE(f->allFinite()) << trial;
    const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3d>(*f).singularValues();
    ASSERT_LE(s(2), 1e-12 * s(0)) << trial;

    // A point in front of both cameras, out to 1e12 baselines.
    const double depth = baseline * log_uniform(1e-1, 1e12);
    const Eigen::Vector3d point = virtual_camera.WorldFromImg(pixel, depth);
    const auto x_ref = reference.ImgFromWorld(point);
    if (!x_ref || !x_ref->allFinite() || x_ref->norm() > 1e12) continue;
    const double bound = 2e-9 * (1 + x_ref->norm() / k_ref.fx) * (1 + scale / baseline);
    const double distance = LineDistance(*f, pixel, *x_ref);
    worst = std::max(worst, distance / bound);
    ASSERT_LE(distance, bound) << "trial " << trial << " baseline " << baseline << " f " << k_ref.fx
                               << " depth " << depth;
    ++checked;
  }
  EXPECT_GT(checked, 50000);
  EXPECT_EQ(coincident, 1000);
  RecordProperty("worst_residual_over_bound", std::to_string(worst));
  RecordProperty("coincident", coincident);
}

}  // namespace
}  // namespace ibr
