#include "render/reference_depth.h"

#include <glog/logging.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

// A texture of smooth random blobs on a surface's 2D coordinates: value noise
// on a lattice of `cell` units, two octaves.
double Texture(double u, double v, double cell) {
  auto lattice = [](int x, int y) {
    uint32_t h = static_cast<uint32_t>(x) * 0x85EBCA6Bu ^ static_cast<uint32_t>(y) * 0xC2B2AE35u;
    h ^= h >> 15;
    h *= 0x2C1B3C6Du;
    h ^= h >> 12;
    return (h & 0xFFFF) / 65535.0;
  };
  auto noise = [&](double x, double y) {
    const double fx = std::floor(x), fy = std::floor(y);
    const double tx = x - fx, ty = y - fy;
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
    const double a = lattice(ix, iy), b = lattice(ix + 1, iy);
    const double c = lattice(ix, iy + 1), d = lattice(ix + 1, iy + 1);
    return (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
  };
  return 40 +
         150 * (0.65 * noise(u / cell, v / cell) + 0.35 * noise(2.7 * u / cell, 2.7 * v / cell));
}

// What a ray meets: its depth along the camera's axis is filled in by the
// caller; `grey` is the surface's colour there.
struct Surface {
  double t = 0;  // along the unit ray
  double grey = 0;
};
using World = std::function<std::optional<Surface>(const Ray&)>;

// Ray-casts a view; where no surface is met the view sees `background` and
// has depth 0 (depth is that of the ray through the pixel centre).
DepthView Render(const World& world, const Camera& camera, double background,
                 const DepthRange& range, cv::Mat* depth) {
  DepthView view{camera, cv::Mat(camera.height(), camera.width(), CV_32FC1), range};
  depth->create(camera.height(), camera.width(), CV_32FC1);
  for (int r = 0; r < camera.height(); ++r) {
    for (int c = 0; c < camera.width(); ++c) {
      // 3x3 rays per pixel, as a lens and sensor average the light.
      double grey = 0;
      for (int sy = 0; sy < 3; ++sy) {
        for (int sx = 0; sx < 3; ++sx) {
          const std::optional<Surface> s =
              world(camera.RayThrough(Eigen::Vector2d(c + (sx + 0.5) / 3, r + (sy + 0.5) / 3)));
          grey += (s ? s->grey : background) / 9;
        }
      }
      view.grey.at<float>(r, c) = static_cast<float>(grey);
      const Ray ray = camera.RayThrough(Eigen::Vector2d(c + 0.5, r + 0.5));
      const std::optional<Surface> hit = world(ray);
      depth->at<float>(r, c) =
          hit ? static_cast<float>(
                    (camera.cam_from_world() * (ray.origin + hit->t * ray.direction)).z())
              : 0.0f;
    }
  }
  return view;
}

// Cameras on the x axis, `spacing` apart, looking along +z.
std::vector<Camera> CamerasOnALine(int count, double spacing) {
  const Intrinsics k{150, 150, 80, 60, 160, 120};
  std::vector<Camera> cameras;
  for (int i = 0; i < count; ++i) {
    Rigid3d pose;
    pose.translation = Eigen::Vector3d(-(i - (count - 1) / 2.0) * spacing, 0, 0);
    cameras.emplace_back(k, pose);
  }
  return cameras;
}

// The share of pixels of `mask` (CV_8UC1) where `depth` is within `relative`
// of `truth`.
double ShareWithin(const cv::Mat& depth, const cv::Mat& truth, const cv::Mat& mask,
                   double relative) {
  int inside = 0, total = 0;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      if (!mask.at<uint8_t>(r, c)) continue;
      ++total;
      const float t = truth.at<float>(r, c);
      inside += std::abs(depth.at<float>(r, c) - t) <= relative * t;
    }
  }
  return total > 0 ? static_cast<double>(inside) / total : 0;
}

struct Estimated {
  std::vector<DepthView> views;
  std::vector<cv::Mat> truth;
  std::vector<ReferenceDepth> maps;
};

// Every view's map of `world` seen by 5 cameras on a line 0.5 apart (depth
// range 2 to 12, the default options), and the views' true depth.
Estimated EstimateOnALine(const World& world, double background) {
  const ReferenceDepthOptions options;
  const std::vector<Camera> cameras = CamerasOnALine(5, 0.5);
  Estimated out;
  for (const Camera& camera : cameras) {
    cv::Mat depth;
    out.views.push_back(Render(world, camera, background, {2.0, 12.0}, &depth));
    out.truth.push_back(depth);
  }
  for (int i = 0; i < static_cast<int>(cameras.size()); ++i) {
    auto map = EstimateReferenceDepth(
        out.views, i, SelectDepthNeighbours(out.views, i, options.neighbours), options);
    CHECK(map.ok()) << map.status();
    out.maps.push_back(*std::move(map));
  }
  ApplyGeometricConsistency(out.views, out.maps, options);
  return out;
}

// A textured plane, slanted about the vertical axis, 3.5 to 6 units deep.
std::optional<Surface> SlantedPlane(const Ray& ray) {
  const Eigen::Vector3d normal = Eigen::Vector3d(0.45, 0.1, -1).normalized();
  const Eigen::Vector3d point(0, 0, 4.5);
  const double denominator = normal.dot(ray.direction);
  if (std::abs(denominator) < 1e-9) return std::nullopt;
  const double t = normal.dot(point - ray.origin) / denominator;
  if (!(t > 0)) return std::nullopt;
  const Eigen::Vector3d p = ray.origin + t * ray.direction;
  return Surface{t, Texture(p.x() * 1.1 + p.z(), p.y(), 0.12)};
}

// Where confident, depth is within 0.5% of the truth for nearly all pixels of
// a plane (the rest within 1%); the spread is unbiased (medians under 0.05%),
// the sub-plane parabola's error at one pixel of parallax per plane.
TEST(EstimateReferenceDepth, SlantedPlaneWithin0_5PercentWhereConfident) {
  const Estimated e = EstimateOnALine(SlantedPlane, 128);
  for (int i : {1, 2, 3}) {
    SCOPED_TRACE(i);
    const cv::Mat confident = e.maps[i].confidence > 0;
    EXPECT_GT(cv::countNonZero(confident), 0.6 * confident.total());
    EXPECT_GT(ShareWithin(e.maps[i].depth, e.truth[i], confident, 0.005), 0.85);
    EXPECT_GT(ShareWithin(e.maps[i].depth, e.truth[i], confident, 0.01), 0.98);
  }
}

// A textured sphere in front of a uniform background.
std::optional<Surface> SphereBeforeNothing(const Ray& ray) {
  const Eigen::Vector3d centre(0, 0, 5);
  constexpr double kRadius = 1.2;
  const Eigen::Vector3d oc = ray.origin - centre;
  const double b = oc.dot(ray.direction);
  const double disc = b * b - (oc.squaredNorm() - kRadius * kRadius);
  if (disc < 0) return std::nullopt;
  const double t = -b - std::sqrt(disc);
  if (!(t > 0)) return std::nullopt;
  const Eigen::Vector3d n = (ray.origin + t * ray.direction - centre) / kRadius;
  return Surface{t, Texture(std::atan2(n.z(), n.x()) * kRadius, std::acos(n.y()) * kRadius, 0.1)};
}

TEST(EstimateReferenceDepth, SphereWithin0_5PercentAndTheBackgroundNeverConfident) {
  const ReferenceDepthOptions options;
  const Estimated e = EstimateOnALine(SphereBeforeNothing, 200);
  for (int i : {1, 2, 3}) {
    SCOPED_TRACE(i);
    const cv::Mat confident = e.maps[i].confidence > 0;
    const cv::Mat sphere = e.truth[i] > 0;
    EXPECT_GT(cv::countNonZero(confident & sphere), 0.6 * cv::countNonZero(sphere));
    // A sphere curves under the fronto-parallel window, most near its limb:
    // less is within 0.5% than on the plane.
    EXPECT_GT(ShareWithin(e.maps[i].depth, e.truth[i], confident & sphere, 0.005), 0.55);
    EXPECT_GT(ShareWithin(e.maps[i].depth, e.truth[i], confident & sphere, 0.01), 0.75);
    // The background beyond the matching window's reach of the sphere: no
    // confident depth at all, though it matches at every depth.
    cv::Mat near_sphere;
    cv::dilate(sphere, near_sphere, cv::Mat::ones(options.window + 2, options.window + 2, CV_8UC1));
    EXPECT_EQ(cv::countNonZero(confident & ~near_sphere), 0);
  }
}

TEST(ApplyGeometricConsistency, DepthTheNeighboursContradictLosesItsConfidence) {
  ReferenceDepthOptions options;
  std::vector<DepthView> views;
  std::vector<ReferenceDepth> maps;
  std::vector<Camera> cameras = CamerasOnALine(3, 0.3);
  for (size_t i = 0; i < cameras.size(); ++i) {
    cv::Mat depth;
    views.push_back(Render(SlantedPlane, cameras[i], 128, {2.0, 12.0}, &depth));
    // The true depth, fully confident, matched against the other two.
    ReferenceDepth map;
    map.depth = depth;
    map.confidence = cv::Mat::ones(depth.size(), CV_32FC1);
    for (size_t j = 0; j < cameras.size(); ++j) {
      if (j != i) map.neighbours.push_back(static_cast<int>(j));
    }
    maps.push_back(map);
  }
  // Reference 1's top-left block 3% too deep: no neighbour agrees there.
  const cv::Rect wrong(10, 10, 30, 30);
  maps[1].depth(wrong) *= 1.03;
  ApplyGeometricConsistency(views, maps, options);
  EXPECT_EQ(cv::countNonZero(maps[1].confidence(wrong) > 0), 0);
  // Elsewhere the centre view agrees with both (where they see it).
  const cv::Rect right(80, 40, 40, 40);
  EXPECT_EQ(cv::countNonZero(maps[1].confidence(right) > 0), right.area());
  options.min_consistent = 0;
  maps[1].confidence.setTo(1.0f);
  ApplyGeometricConsistency(views, maps, options);
  EXPECT_EQ(cv::countNonZero(maps[1].confidence > 0), static_cast<int>(maps[1].depth.total()));
}

TEST(SelectDepthNeighbours, PrefersATwelveDegreeAngleAndSkipsTheSameCentre) {
  std::vector<Camera> cameras = CamerasOnALine(7, 0.25);
  cameras.push_back(cameras[3]);  // a second camera at reference 3's centre
  std::vector<DepthView> views;
  for (const Camera& camera : cameras) views.push_back({camera, cv::Mat(), {2.0, 12.0}});
  // At the focus depth sqrt(2 * 12) = 4.9, 12 degrees is about 1.0 units of
  // baseline: references 3 +- 4 do not exist, so 3 +- 3 (0.75) come first.
  const std::vector<int> best = SelectDepthNeighbours(views, 3, 4);
  ASSERT_EQ(best.size(), 4u);
  EXPECT_THAT(std::vector<int>(best.begin(), best.begin() + 2),
              ::testing::UnorderedElementsAre(0, 6));
  EXPECT_THAT(best, ::testing::Not(::testing::Contains(7)));
}

TEST(ReferenceDepthOptionsValidate, RefusesEveryBrokenRuleNamingTheField) {
  const auto refused = [](auto change, const char* field) {
    ReferenceDepthOptions options;
    change(options);
    EXPECT_THAT(options.Validate(), StatusIs(absl::StatusCode::kInvalidArgument,
                                             std::string("ReferenceDepthOptions.") + field + ":"));
  };
  EXPECT_TRUE(ReferenceDepthOptions().Validate().ok());
  refused([](auto& o) { o.neighbours = 0; }, "neighbours");
  refused([](auto& o) { o.best_of = 5; }, "best_of");
  refused([](auto& o) { o.min_planes = 1; }, "min_planes");
  refused([](auto& o) { o.max_planes = 8; }, "max_planes");
  refused([](auto& o) { o.plane_step_px = 0; }, "plane_step_px");
  refused([](auto& o) { o.window = 4; }, "window");
  refused([](auto& o) { o.min_texture = -1; }, "min_texture");
  refused([](auto& o) { o.min_zncc = 1; }, "min_zncc");
  refused([](auto& o) { o.p1 = -0.1; }, "p1");
  refused([](auto& o) { o.p2 = 0.01; }, "p2");
  refused([](auto& o) { o.consistency_depth = 0; }, "consistency_depth");
  refused([](auto& o) { o.consistency_px = -1; }, "consistency_px");
  refused([](auto& o) { o.min_consistent = 5; }, "min_consistent");
  refused([](auto& o) { o.coarse_levels = -1; }, "coarse_levels");
  refused([](auto& o) { o.coarse_levels = 5; }, "coarse_levels");
  refused([](auto& o) { o.refine_steps = 0; }, "refine_steps");
  refused([](auto& o) { o.refine_steps = 9; }, "refine_steps");
}

TEST(EstimateReferenceDepth, RefusesAReferenceWithoutNeighbours) {
  std::vector<DepthView> one = {{CamerasOnALine(1, 1)[0], cv::Mat(120, 160, CV_32FC1), {1, 2}}};
  EXPECT_THAT(EstimateReferenceDepth(one, 0, {}, ReferenceDepthOptions()).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no neighbour"));
}

}  // namespace
}  // namespace ibr
