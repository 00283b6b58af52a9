#include "tests/render/scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_format.h"
#include "render/metrics.h"

namespace ibr::testing {

SmallPreset::SmallPreset(const std::string& name) : preset(*MakeSynthPreset(name, 160, 120)) {
  for (size_t i = 0; i < preset.references.size(); ++i) {
    ReferenceView view{ImageId(static_cast<uint32_t>(i + 1)), preset.references[i].camera, {}};
    view.name = absl::StrFormat("ref_%03d.png", i);
    RenderSynthView(*preset.world, view.camera, 2, &view.bgr, nullptr);
    all.push_back(view);
  }
  options.depth_range = {1.0, 30.0};
}

std::vector<ReferenceView> SmallPreset::Select(const Camera& target, int k) const {
  std::vector<Camera> cameras;
  for (const ReferenceView& v : all) cameras.push_back(v.camera);
  std::vector<ReferenceView> refs;
  for (size_t i : SelectReferences(target, cameras, k, 6.0)) refs.push_back(all[i]);
  return refs;
}

double SmallPreset::Quality(const Camera& target, RenderMethod method, int k) const {
  cv::Mat truth, depth;
  RenderSynthView(*preset.world, target, 2, &truth, &depth);
  RenderOptions o = OptionsFor(method);
  o.oracle_depth = depth;
  auto result = RenderView(target, Select(target, k), o);
  EXPECT_TRUE(result.ok()) << result.status();
  if (!result.ok()) return 0;
  EXPECT_GT(Coverage(result->coverage), 0.5);
  return Psnr(result->bgr, truth, result->coverage);
}

PlaneScene::PlaneScene(double baseline, double distance)
    : point(0, 0, distance), normal(Eigen::Vector3d(0.3, -0.2, -1).normalized()) {
  const Intrinsics wide{120, 120, 80, 60, 160, 120}, narrow{200, 200, 80, 60, 160, 120};
  auto at = [](double x, double y, const Intrinsics& k) {
    Rigid3d cam_from_world;
    cam_from_world.translation = -Eigen::Vector3d(x, y, 0);
    return Camera(k, cam_from_world);
  };
  uint32_t id = 1;
  for (double x : {-baseline, 0.0, baseline}) {
    refs.push_back({ImageId(id++), at(x, 0, wide), Render(at(x, 0, wide))});
  }
  target = at(0.45 * baseline, 0.2 * baseline, narrow);
  truth = Render(target);
}

cv::Mat PlaneScene::Render(const Camera& camera) const {
  cv::Mat bgr(camera.height(), camera.width(), CV_8UC3);
  const Eigen::Vector3d u = normal.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d v = normal.cross(u);
  for (int r = 0; r < bgr.rows; ++r) {
    for (int c = 0; c < bgr.cols; ++c) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (double dy : {0.25, 0.75}) {
        for (double dx : {0.25, 0.75}) {
          const Ray ray = camera.RayThrough(Eigen::Vector2d(c + dx, r + dy));
          const double t = (point - ray.origin).dot(normal) / ray.direction.dot(normal);
          const Eigen::Vector3d q = ray.origin + t * ray.direction - point;
          const double a = 2 * q.dot(u), b = 2 * q.dot(v);  // wavelengths 8-30 px
          const double g = 40 * std::sin(7.1 * a + 2 * std::sin(3.3 * b)) +
                           30 * std::sin(5.3 * b + 1.7 * std::sin(4.1 * a)) +
                           20 * std::sin(13 * a + 11 * b);
          sum += Eigen::Vector3d(128 + g, 128 + 0.8 * g + 20 * std::sin(2 * a), 128 - 0.6 * g);
        }
      }
      bgr.at<cv::Vec3b>(r, c) =
          cv::Vec3b(cv::saturate_cast<uchar>(sum.x() / 4), cv::saturate_cast<uchar>(sum.y() / 4),
                    cv::saturate_cast<uchar>(sum.z() / 4));
    }
  }
  return bgr;
}

absl::StatusOr<RenderResult> PlaneScene::Render(RenderMethod method, RenderOptions o) const {
  o.method = method;
  o.depth_range = {2, 30};
  return RenderView(target, refs, o);
}

double PlaneScene::Quality(const RenderResult& result) const {
  return Psnr(result.bgr, truth, result.coverage);
}

RenderOptions SmallPreset::OptionsFor(RenderMethod method) const {
  RenderOptions o = options;
  o.method = method;
  return o;
}

cv::Mat SmallPreset::Truth(const Camera& target) const {
  cv::Mat truth;
  RenderSynthView(*preset.world, target, 2, &truth, nullptr);
  return truth;
}

cv::Mat PlaneScene::Blend(const std::vector<ReferenceView>& refs, const RenderOptions& options,
                          cv::Mat* coverage) const {
  cv::Mat bgr;
  BlendWithDepth(target, refs, TargetDepth(), options, &bgr, coverage);
  return bgr;
}

cv::Mat PlaneScene::TargetDepth() const {
  cv::Mat depth(target.height(), target.width(), CV_32FC1);
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const Ray ray = target.RayThrough(Eigen::Vector2d(c + 0.5, r + 0.5));
      const double t = (point - ray.origin).dot(normal) / ray.direction.dot(normal);
      const Eigen::Vector3d world = ray.origin + t * ray.direction;
      const Eigen::Vector3d cam =
          target.cam_from_world().rotation * world + target.cam_from_world().translation;
      depth.at<float>(r, c) = static_cast<float>(cam.z());
    }
  }
  return depth;
}

Camera TwoLayers::At(double x, double y) {
  Rigid3d pose;
  pose.translation = Eigen::Vector3d(-x, -y, 0);
  return Camera(Intrinsics{100, 100, 64, 48, 128, 96}, pose);
}

Eigen::Vector3d TwoLayers::Hit(const Ray& ray, bool* square) {
  const Eigen::Vector3d front =
      ray.origin + (3 - ray.origin.z()) / ray.direction.z() * ray.direction;
  *square = std::abs(front.x()) <= 0.6 && std::abs(front.y()) <= 0.6;
  return *square ? front : ray.origin + (6 - ray.origin.z()) / ray.direction.z() * ray.direction;
}

ReferenceView TwoLayers::Render(const Camera& camera, uint32_t id, cv::Mat* depth) {
  ReferenceView view{ImageId(id), camera, cv::Mat(camera.height(), camera.width(), CV_8UC3)};
  depth->create(camera.height(), camera.width(), CV_32FC1);
  for (int r = 0; r < camera.height(); ++r) {
    for (int c = 0; c < camera.width(); ++c) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (double dy : {0.25, 0.75}) {
        for (double dx : {0.25, 0.75}) {
          bool square = false;
          const Eigen::Vector3d p =
              Hit(camera.RayThrough(Eigen::Vector2d(c + dx, r + dy)), &square);
          // The square reddish with fine stripes, the wall greenish with blobs.
          const double g = square ? 60 * std::sin(19 * p.x() + 7 * p.y())
                                  : 50 * std::sin(9 * p.x()) * std::cos(8 * p.y());
          sum += square ? Eigen::Vector3d(60 + 0.5 * g, 80 + g, 200 + 0.5 * g)
                        : Eigen::Vector3d(90 + g, 170 + 0.6 * g, 70 - 0.4 * g);
        }
      }
      view.bgr.at<cv::Vec3b>(r, c) =
          cv::Vec3b(cv::saturate_cast<uchar>(sum.x() / 4), cv::saturate_cast<uchar>(sum.y() / 4),
                    cv::saturate_cast<uchar>(sum.z() / 4));
      bool square = false;
      const Ray ray = camera.RayThrough(Eigen::Vector2d(c + 0.5, r + 0.5));
      depth->at<float>(r, c) = static_cast<float>(Hit(ray, &square).z());
    }
  }
  return view;
}

cv::Mat TwoLayers::Depth(const Camera& camera) {
  cv::Mat depth(camera.height(), camera.width(), CV_32FC1);
  const double z0 = -camera.cam_from_world().translation.z();
  for (int r = 0; r < camera.height(); ++r) {
    for (int c = 0; c < camera.width(); ++c) {
      const Eigen::Vector3d front = camera.WorldFromImg(Eigen::Vector2d(c + 0.5, r + 0.5), 3 - z0);
      const bool on_square = std::abs(front.x()) <= 0.6 && std::abs(front.y()) <= 0.6;
      depth.at<float>(r, c) = static_cast<float>((on_square ? 3 : 6) - z0);
    }
  }
  return depth;
}

DepthMapView TwoLayers::Map(double x, double y, cv::Mat confidence) {
  const Camera camera = At(x, y);
  return {camera, Depth(camera), std::move(confidence)};
}

TwoLayers::Counts TwoLayers::Agreement(const cv::Mat& depth, const cv::Mat& truth) {
  Counts n;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float z = depth.at<float>(r, c);
      if (z == 0) continue;
      ++n.covered;
      n.right += std::abs(z - truth.at<float>(r, c)) <= 1e-4 * truth.at<float>(r, c);
      n.between += z > 3.05f && z < 5.95f;
    }
  }
  return n;
}

}  // namespace ibr::testing
