#include "tests/scene/io/colmap_fixture.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "scene/io/colmap.h"

namespace ibr::testing {

ColmapFixture MakeColmapFixture(ColmapCameraModel second_model) {
  ColmapFixture f;
  f.model.cameras.push_back(
      {CameraId(1), ColmapCameraModel::kSimplePinhole, 64, 48, {50, 32.3, 23.7}});
  std::vector<double> params = {55, 52, 31.5, 24.5};
  if (second_model == ColmapCameraModel::kOpenCv) {
    params.insert(params.end(), {-0.12, 0.03, 0.002, -0.001});
  }
  f.model.cameras.push_back({CameraId(3), second_model, 64, 48, params});
  f.pinhole[CameraId(1)] = Intrinsics{50, 50, 32.3, 23.7, 64, 48};
  f.pinhole[CameraId(3)] = Intrinsics{55, 52, 31.5, 24.5, 64, 48};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int64_t id = 0; id < 40; ++id) {
    f.model.points3d[id + 100] = {Eigen::Vector3d(unit(rng), unit(rng), 5 + 2 * unit(rng))};
  }
  f.model.has_points3d = true;
  for (int i = 0; i < 4; ++i) {
    ColmapImage image;
    image.id = ImageId(static_cast<uint32_t>(10 + 2 * i));  // sparse ids, as COLMAP has
    image.camera_id = CameraId(i % 2 ? 3 : 1);
    image.name = "views/im" + std::to_string(i) + (i % 2 ? ".png" : ".jpg");
    image.cam_from_world.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d(0.2, 1, 0.1).normalized()));
    image.cam_from_world.translation = Eigen::Vector3d(-0.3 * i, 0.1, 0.05 * i);
    const ColmapCamera& camera = *f.model.FindCamera(image.camera_id);
    const Camera pinhole(f.pinhole[image.camera_id], image.cam_from_world);
    for (const auto& [id, point] : f.model.points3d) {
      const Eigen::Vector3d in_cam = image.cam_from_world * point.xyz;
      // Observations are where COLMAP's model (with its distortion) puts them.
      const Eigen::Vector2d distorted = ColmapDistortNormalized(camera, in_cam.hnormalized());
      const Intrinsics& k = f.pinhole[image.camera_id];
      image.points2d.push_back(
          {Eigen::Vector2d(k.fx * distorted.x() + k.cx, k.fy * distorted.y() + k.cy), id});
      EXPECT_TRUE(pinhole.ImgFromWorld(point.xyz).has_value());
    }
    image.points2d.push_back({Eigen::Vector2d(1, 2), kNoPoint3D});
    f.model.images.push_back(image);
  }
  return f;
}

void ExpectSameColmapModel(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    EXPECT_EQ(a.cameras[i].id, b.cameras[i].id);
    EXPECT_EQ(a.cameras[i].model, b.cameras[i].model);
    EXPECT_EQ(a.cameras[i].width, b.cameras[i].width);
    EXPECT_EQ(a.cameras[i].height, b.cameras[i].height);
    EXPECT_EQ(a.cameras[i].params, b.cameras[i].params);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (size_t i = 0; i < a.images.size(); ++i) {
    const ColmapImage& x = a.images[i];
    const ColmapImage& y = b.images[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.camera_id, y.camera_id);
    EXPECT_EQ(x.cam_from_world.rotation.coeffs(), y.cam_from_world.rotation.coeffs());
    EXPECT_EQ(x.cam_from_world.translation, y.cam_from_world.translation);
    ASSERT_EQ(x.points2d.size(), y.points2d.size());
    for (size_t k = 0; k < x.points2d.size(); ++k) {
      EXPECT_EQ(x.points2d[k].xy, y.points2d[k].xy);
      EXPECT_EQ(x.points2d[k].point3d_id, y.points2d[k].point3d_id);
    }
  }
  ASSERT_EQ(a.points3d.size(), b.points3d.size());
  for (const auto& [id, point] : a.points3d) {
    ASSERT_TRUE(b.points3d.count(id)) << id;
    EXPECT_EQ(point.xyz, b.points3d.at(id).xyz);
  }
  EXPECT_EQ(a.has_points3d, b.has_points3d);
}

}  // namespace ibr::testing
