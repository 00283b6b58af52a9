#include "scene/camera.h"

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::EigenNear;

Camera TestCamera() {
  Rigid3d cam_from_world;
  cam_from_world.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  cam_from_world.translation = Eigen::Vector3d(0.5, -1, 2);
  return Camera(Intrinsics{500, 480, 320, 240, 640, 480}, cam_from_world);
}

TEST(Camera, UnprojectedPixelProjectsBackToItself) {
  const Camera camera = TestCamera();
  const Eigen::Vector2d pixel(123.25, 401.5);
  const Eigen::Vector3d point = camera.WorldFromImg(pixel, 7.5);
  EXPECT_NEAR((camera.cam_from_world() * point).z(), 7.5, 1e-12);
  auto projected = camera.ImgFromWorld(point);
  ASSERT_TRUE(projected.has_value());
  EXPECT_THAT(*projected, EigenNear(pixel, 1e-9));
}

// A point seen at pixel p of the image is seen at p scaled by the size ratio
// in the image resized, each axis by its own ratio.
TEST(Camera, ResizedSeesEachPointAtItsPixelScaled) {
  const Camera camera = TestCamera();
  const Camera resized = camera.Resized(213, 160);
  EXPECT_EQ(resized.width(), 213);
  EXPECT_EQ(resized.height(), 160);
  EXPECT_THAT(resized.Center(), EigenNear(camera.Center(), 1e-12));
  const Eigen::Vector3d point = camera.WorldFromImg(Eigen::Vector2d(123.25, 401.5), 7.5);
  auto at = resized.ImgFromWorld(point);
  ASSERT_TRUE(at.has_value());
  EXPECT_THAT(*at, EigenNear(Eigen::Vector2d(123.25 * 213 / 640, 401.5 * 160 / 480), 1e-9));
}

TEST(Camera, PrincipalPointIsWherePixelCentresSayItIs) {
  // The optical axis projects to (cx, cy); pixel (col, row) has its centre at
  // (col + 0.5, row + 0.5). With cx = 320 the axis lies on the border between
  // columns 319 and 320 of a 640-wide image, i.e. at its exact middle.
  const Camera camera(Intrinsics{500, 500, 320, 240, 640, 480}, Rigid3d());
  auto axis = camera.ImgFromWorld(Eigen::Vector3d(0, 0, 3));
  ASSERT_TRUE(axis.has_value());
  EXPECT_THAT(*axis, EigenNear(Eigen::Vector2d(320, 240), 1e-12));
  EXPECT_TRUE(camera.InImage({0, 0}));
  EXPECT_TRUE(camera.InImage({640, 480}));
  EXPECT_FALSE(camera.InImage({640.01, 10}));
  EXPECT_FALSE(camera.InImage({10, -0.01}));
}

TEST(Camera, PointBehindOrOnTheCentrePlaneHasNoImage) {
  const Camera camera = TestCamera();
  EXPECT_FALSE(camera.ImgFromCam(Eigen::Vector3d(0, 0, -1)).has_value());
  EXPECT_FALSE(camera.ImgFromCam(Eigen::Vector3d(1, 1, 0)).has_value());
  EXPECT_FALSE(camera.ImgFromWorld(camera.Center()).has_value());
}

TEST(Camera, CentreIsTheNullSpaceOfTheProjectionMatrix) {
  const Camera camera = TestCamera();
  const Eigen::Vector4d centre = camera.Center().homogeneous();
  EXPECT_LT((camera.ProjectionMatrix() * centre).norm(), 1e-12);
}

TEST(Camera, RayPassesThroughTheUnprojectedPoint) {
  const Camera camera = TestCamera();
  const Eigen::Vector2d pixel(10.5, 20.5);
  const Ray ray = camera.RayThrough(pixel);
  EXPECT_NEAR(ray.direction.norm(), 1.0, 1e-15);
  const Eigen::Vector3d point = camera.WorldFromImg(pixel, 4.0);
  const Eigen::Vector3d offset = point - ray.origin;
  EXPECT_NEAR(offset.normalized().dot(ray.direction), 1.0, 1e-12);
}

TEST(Rigid3d, InverseAndComposition) {
  const Rigid3d a = TestCamera().cam_from_world();
  Rigid3d b;
  b.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitY()));
  b.translation = Eigen::Vector3d(3, 2, 1);
  const Eigen::Vector3d x(0.1, 0.2, 0.3);
  EXPECT_THAT(a.Inverse() * (a * x), EigenNear(x, 1e-12));
  EXPECT_THAT((a * b) * x, EigenNear(a * (b * x), 1e-12));
}

}  // namespace
}  // namespace ibr
