#include "render/renderer.h"

#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "render/metrics.h"
#include "scene/io/synth.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::IsOk;
using ::ibr::testing::StatusIs;
using ::testing::HasSubstr;

// A preset at a small size, its references rendered, and a target's ground truth.
struct Fixture {
  SynthPreset preset;
  std::vector<ReferenceView> all;
  RenderOptions options;

  explicit Fixture(const std::string& name) : preset(*MakeSynthPreset(name, 160, 120)) {
    for (size_t i = 0; i < preset.references.size(); ++i) {
      ReferenceView view{ImageId(static_cast<uint32_t>(i + 1)), preset.references[i].camera, {}};
      view.name = absl::StrFormat("ref_%03d.png", i);
      RenderSynthView(*preset.world, view.camera, 2, &view.bgr, nullptr);
      all.push_back(view);
    }
    options.depth_range = {1.0, 30.0};
  }
  std::vector<ReferenceView> Select(const Camera& target, int k) const {
    std::vector<Camera> cameras;
    for (const ReferenceView& v : all) cameras.push_back(v.camera);
    std::vector<ReferenceView> refs;
    for (size_t i : SelectReferences(target, cameras, k, 6.0)) refs.push_back(all[i]);
    return refs;
  }
  // PSNR over the covered pixels, and the truth's depth.
  double Quality(const Camera& target, RenderMethod method, int k = 3) {
    cv::Mat truth, depth;
    RenderSynthView(*preset.world, target, 2, &truth, &depth);
    RenderOptions o = options;
    o.method = method;
    o.oracle_depth = depth;
    auto result = RenderView(target, Select(target, k), o);
    EXPECT_TRUE(result.ok()) << result.status();
    if (!result.ok()) return 0;
    EXPECT_GT(Coverage(result->coverage), 0.5);
    return Psnr(result->bgr, truth, result->coverage);
  }
};

// A slanted textured plane seen by cameras on a line (all looking along +z):
// references at x = -b, 0, b and a target between them, with a narrower field
// of view so that every reference sees all of it. Ray-cast exactly, 2x2
// supersampled; `distance` is the plane's depth on the optical axis.
struct PlaneScene {
  std::vector<ReferenceView> refs;
  Camera target;
  cv::Mat truth;
  Eigen::Vector3d point, normal;

  PlaneScene(double baseline, double distance)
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
  cv::Mat Render(const Camera& camera) const {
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
        bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(sum.x() / 4),
                                            cv::saturate_cast<uchar>(sum.y() / 4),
                                            cv::saturate_cast<uchar>(sum.z() / 4));
      }
    }
    return bgr;
  }
  absl::StatusOr<RenderResult> Render(RenderMethod method, RenderOptions o = {}) const {
    o.method = method;
    o.depth_range = {2, 30};
    return RenderView(target, refs, o);
  }
  double Quality(const RenderResult& result) const {
    return Psnr(result.bgr, truth, result.coverage);
  }
  // The target's true depth (CV_32FC1).
  cv::Mat TargetDepth() const {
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
};

// The texture mapping itself, with the true depth: conventions right, the
// reprojection is sharp (a half-pixel slip or a wrong pose shows here).
TEST(RenderView, OracleDepthReproducesTheTarget) {
  Fixture f("corridor");
  EXPECT_GT(f.Quality(f.preset.targets[3].camera, RenderMethod::kOracle), 27.0);
}

TEST(RenderView, DepthSearchBeatsTheCheapEnds) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  const double nearest = f.Quality(target, RenderMethod::kNearest);
  const double homography = f.Quality(target, RenderMethod::kHomography);
  const double epipolar = f.Quality(target, RenderMethod::kEpipolar);
  const double sweep = f.Quality(target, RenderMethod::kPlaneSweep);
  EXPECT_GT(epipolar, nearest + 2) << "epipolar " << epipolar << " nearest " << nearest;
  EXPECT_GT(epipolar, homography + 1) << "epipolar " << epipolar << " homography " << homography;
  EXPECT_GT(sweep, homography + 1) << "sweep " << sweep << " homography " << homography;
}

// The references' own true depth maps, warped: as good as the oracle's
// blend, within what the warp's mesh and the occlusion test change; auto
// takes it; without any map `depth` is refused.
TEST(RenderView, DepthWarpsTheReferencesOwnMaps) {
  Fixture f("orbit");
  const Camera& target = f.preset.targets[2].camera;
  for (ReferenceView& ref : f.all) {
    RenderSynthView(*f.preset.world, ref.camera, 2, &ref.bgr, &ref.depth);
    ref.confidence = cv::Mat::ones(ref.depth.size(), CV_32FC1);
  }
  const double oracle = f.Quality(target, RenderMethod::kOracle);
  const double depth = f.Quality(target, RenderMethod::kDepth);
  EXPECT_GT(depth, oracle - 1.0) << "depth " << depth << " oracle " << oracle;
  RenderOptions o = f.options;
  auto chosen = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(chosen.ok()) << chosen.status();
  EXPECT_EQ(chosen->method, RenderMethod::kDepth) << chosen->reason;
  EXPECT_EQ(cv::countNonZero(chosen->depth == 0), 0);  // holes filled, none left
  for (ReferenceView& ref : f.all) ref.depth = ref.confidence = cv::Mat();
  o.method = RenderMethod::kDepth;
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "none of these references has one"));
}

// Two textured layers seen along +z: a square of half-side 0.6 at z = 3
// before a wall at z = 6, ray-cast 2x2 per pixel; the depth of the pixel
// centre's ray. Cameras at (x, y, 0) look along +z.
struct TwoLayers {
  static Camera At(double x, double y) {
    Rigid3d pose;
    pose.translation = Eigen::Vector3d(-x, -y, 0);
    return Camera(Intrinsics{100, 100, 64, 48, 128, 96}, pose);
  }
  // The surface a ray meets: its point and whether it is the square.
  static Eigen::Vector3d Hit(const Ray& ray, bool* square) {
    const Eigen::Vector3d front =
        ray.origin + (3 - ray.origin.z()) / ray.direction.z() * ray.direction;
    *square = std::abs(front.x()) <= 0.6 && std::abs(front.y()) <= 0.6;
    return *square ? front : ray.origin + (6 - ray.origin.z()) / ray.direction.z() * ray.direction;
  }
  static ReferenceView Render(const Camera& camera, uint32_t id, cv::Mat* depth) {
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
        view.bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(sum.x() / 4),
                                                 cv::saturate_cast<uchar>(sum.y() / 4),
                                                 cv::saturate_cast<uchar>(sum.z() / 4));
        bool square = false;
        const Ray ray = camera.RayThrough(Eigen::Vector2d(c + 0.5, r + 0.5));
        depth->at<float>(r, c) = static_cast<float>(Hit(ray, &square).z());
      }
    }
    return view;
  }
};

// The depth method on a known two-layer scene: the near square where the
// target sees it, the wall in what the square hides from the best-aligned
// reference (disoccluded: a reference on the other side sees it), and no
// ghost of the square on the wall, which blending every reference at the
// true depth without an occlusion test does leave.
TEST(RenderView, DepthShowsTheNearLayerAndTheDisoccludedFarOneWithoutGhosts) {
  std::vector<ReferenceView> refs;
  uint32_t id = 1;
  for (double x : {0.1, -0.5, 0.7}) {  // best aligned with the target first
    cv::Mat depth;
    refs.push_back(TwoLayers::Render(TwoLayers::At(x, 0), id++, &depth));
    refs.back().depth = depth;
    refs.back().confidence = cv::Mat::ones(depth.size(), CV_32FC1);
  }
  const Camera target = TwoLayers::At(0.2, 0.05);
  cv::Mat true_depth;
  const cv::Mat truth = TwoLayers::Render(target, 9, &true_depth).bgr;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  auto result = RenderView(target, refs, o);
  ASSERT_THAT(result.status(), IsOk());
  // The wall that the square hides from the reference at x = -0.5 (the
  // square's shadow seen from there, cast onto the wall) but the target sees.
  const Camera& hiding = refs[1].camera;
  cv::Mat disoccluded = cv::Mat::zeros(true_depth.size(), CV_8UC1);
  cv::Mat near = true_depth < 4.0f;
  for (int r = 0; r < true_depth.rows; ++r) {
    for (int c = 0; c < true_depth.cols; ++c) {
      if (true_depth.at<float>(r, c) < 4.0f) continue;
      const Eigen::Vector3d wall = target.WorldFromImg(Eigen::Vector2d(c + 0.5, r + 0.5), 6.0);
      bool square = false;
      TwoLayers::Hit({hiding.Center(), (wall - hiding.Center()).normalized()}, &square);
      // Away from the edges, where resampling blurs the two layers.
      if (square && c > 2 && r > 2 && c < true_depth.cols - 3 && r < true_depth.rows - 3) {
        disoccluded.at<uint8_t>(r, c) = 255;
      }
    }
  }
  cv::erode(near, near, cv::Mat::ones(5, 5, CV_8UC1));
  cv::erode(disoccluded, disoccluded, cv::Mat::ones(3, 3, CV_8UC1));
  ASSERT_GT(cv::countNonZero(disoccluded), 100);
  ASSERT_GT(cv::countNonZero(near), 1000);
  // The depth is the right layer's on both.
  int right_layer = 0;
  for (int r = 0; r < true_depth.rows; ++r) {
    for (int c = 0; c < true_depth.cols; ++c) {
      if (!near.at<uint8_t>(r, c) && !disoccluded.at<uint8_t>(r, c)) continue;
      right_layer += std::abs(result->depth.at<float>(r, c) - true_depth.at<float>(r, c)) < 0.01f;
    }
  }
  EXPECT_EQ(right_layer, cv::countNonZero(near) + cv::countNonZero(disoccluded));
  const double on_near = Psnr(result->bgr, truth, near);
  const double on_disoccluded = Psnr(result->bgr, truth, disoccluded);
  EXPECT_GT(on_near, 30) << on_near;
  EXPECT_GT(on_disoccluded, 30) << on_disoccluded;
  // Without the references' own depth to say what each sees, the square's
  // colour ghosts onto the disoccluded wall.
  o.method = RenderMethod::kOracle;
  o.oracle_depth = true_depth;
  std::vector<ReferenceView> plain = refs;
  for (ReferenceView& ref : plain) ref.depth = ref.confidence = cv::Mat();
  auto ghosted = RenderView(target, plain, o);
  ASSERT_THAT(ghosted.status(), IsOk());
  EXPECT_GT(on_disoccluded, Psnr(ghosted->bgr, truth, disoccluded) + 3);
}

// Two used references left of a target and a spare one right of it, with
// their true depth: the right of the target's view is outside the used ones,
// and the spare one sees part of it.
struct SpareOnTheRight {
  std::vector<ReferenceView> refs;
  Camera target;
  SpareOnTheRight() {
    uint32_t id = 1;
    for (double x : {-0.4, -0.6, 0.9}) {
      cv::Mat depth;
      refs.push_back(TwoLayers::Render(TwoLayers::At(x, 0), id++, &depth));
      refs.back().depth = depth;
      refs.back().confidence = cv::Mat::ones(depth.size(), CV_32FC1);
    }
    Rigid3d pose;  // at x = 0.3, turned a little to the right
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-0.25, Eigen::Vector3d::UnitY()));
    pose.translation = -(pose.rotation * Eigen::Vector3d(0.3, 0, 0));
    target = Camera(Intrinsics{100, 100, 64, 48, 128, 96}, pose);
  }
};

// What the references used do not see comes from the spare references given
// after them, and what none sees takes the colour around it: no black pixel,
// no pixel without depth.
TEST(RenderView, DepthLeavesNoHoleBlack) {
  const SpareOnTheRight scene;
  const std::vector<ReferenceView>& refs = scene.refs;
  const Camera& target = scene.target;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  o.refs = 2;
  auto used_only = RenderView(target, {refs[0], refs[1]}, o);
  auto with_spare = RenderView(target, refs, o);
  ASSERT_THAT(used_only.status(), IsOk());
  ASSERT_THAT(with_spare.status(), IsOk());
  // The spare reference covers what the used ones miss.
  EXPECT_GT(cv::countNonZero(with_spare->coverage), cv::countNonZero(used_only->coverage) + 200);
  for (const RenderResult* result : {&*used_only, &*with_spare}) {
    EXPECT_LT(cv::countNonZero(result->coverage), static_cast<int>(result->coverage.total()));
    EXPECT_EQ(cv::countNonZero(result->depth <= 0), 0);
    cv::Mat grey;
    cv::cvtColor(result->bgr, grey, cv::COLOR_BGR2GRAY);
    EXPECT_EQ(cv::countNonZero(grey == 0), 0);
  }
}

// The spare references' pass blends only where the used ones see nothing (a
// mask of the view); there too the row-wise default blend (on a CPU with
// AVX2, its sums 8 columns at a time) gives what the per-pixel one gives.
TEST(RenderView, DepthSparePassBlendsAsThePerPixelOne) {
  const SpareOnTheRight scene;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  o.refs = 2;
  auto by_row = RenderView(scene.target, scene.refs, o);
  o.blend_nearest = 100;  // every reference the same weights, per pixel
  auto by_pixel = RenderView(scene.target, scene.refs, o);
  auto used_only = RenderView(scene.target, {scene.refs[0], scene.refs[1]}, o);
  ASSERT_THAT(by_row.status(), IsOk());
  ASSERT_THAT(by_pixel.status(), IsOk());
  ASSERT_THAT(used_only.status(), IsOk());
  EXPECT_GT(cv::countNonZero(by_pixel->coverage), cv::countNonZero(used_only->coverage) + 200);
  EXPECT_EQ(cv::countNonZero(by_row->coverage != by_pixel->coverage), 0);
  cv::Mat difference;
  cv::absdiff(by_row->bgr, by_pixel->bgr, difference);
  double worst = 0;
  cv::minMaxLoc(difference.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 1);  // float rounding of one sample's weight, nothing more
}

// The oracle given more references than it blends does as the depth method
// does with them: the true depth, the first `refs` blended with each one's
// occlusion test by its own depth, the spare ones only where those see
// nothing, the rest the colour around it: the floor of the depth method's
// own blend.
TEST(RenderView, OracleWithSpareReferencesBlendsAsTheDepthMethodDoes) {
  const SpareOnTheRight scene;
  const std::vector<ReferenceView>& refs = scene.refs;
  const Camera& target = scene.target;
  cv::Mat true_depth;
  const cv::Mat truth = TwoLayers::Render(target, 9, &true_depth).bgr;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.refs = 2;
  o.method = RenderMethod::kOracle;
  o.oracle_depth = true_depth;
  auto used_only = RenderView(target, {refs[0], refs[1]}, o);
  auto oracle = RenderView(target, refs, o);
  o.refs = 3;  // all three blended everywhere
  auto all = RenderView(target, refs, o);
  ASSERT_THAT(used_only.status(), IsOk());
  ASSERT_THAT(oracle.status(), IsOk());
  ASSERT_THAT(all.status(), IsOk());
  // The spare reference covers what the used ones miss, and no pixel that
  // none sees is left black.
  EXPECT_GT(cv::countNonZero(oracle->coverage), cv::countNonZero(used_only->coverage) + 200);
  cv::Mat grey;
  cv::cvtColor(oracle->bgr, grey, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(grey == 0), 0);
  cv::Mat covered = oracle->coverage.clone();
  cv::erode(covered, covered, cv::Mat::ones(5, 5, CV_8UC1));
  EXPECT_GT(Psnr(oracle->bgr, truth, covered), 28);
  // Blending all three everywhere is another blend.
  EXPECT_GT(cv::norm(all->bgr, oracle->bgr, cv::NORM_L1), 0);
}

TEST(RenderView, AutoReturnsACoincidentReferenceAsItIs) {
  Fixture f("corridor");
  const NamedCamera& target = f.preset.targets.back();  // coincides with reference 8
  auto result = RenderView(target.camera, f.Select(target.camera, 3), f.options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kNearest);
  // Named as the user knows it: by its file, not its manifest id.
  EXPECT_THAT(result->reason, HasSubstr("coincides with reference ref_008.png"));
  cv::Mat truth;
  RenderSynthView(*f.preset.world, target.camera, 2, &truth, nullptr);
  EXPECT_TRUE(std::isinf(Psnr(result->bgr, truth)));  // costs no accuracy: it is exact
}

// A pure-rotation set takes the homography, no depth search, and loses
// nothing to the oracle by it.
TEST(RenderView, AutoTakesTheHomographyForPureRotation) {
  Fixture f("rotation");
  const Camera& target = f.preset.targets[2].camera;
  RenderOptions o = f.options;
  auto result = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kHomography);
  EXPECT_THAT(result->reason, HasSubstr("pure rotation"));
  const double homography = f.Quality(target, RenderMethod::kHomography);
  const double oracle = f.Quality(target, RenderMethod::kOracle);
  EXPECT_NEAR(homography, oracle, 0.5);
}

// A view of one plane takes the plane's homography, no dense search, and loses
// nothing by it; the mesh itself never splits a cell on a plane.
TEST(RenderView, AutoTakesThePlaneForASinglePlane) {
  const PlaneScene scene(0.5, 6.0);
  auto automatic = scene.Render(RenderMethod::kAuto);
  auto epipolar = scene.Render(RenderMethod::kEpipolar);
  ASSERT_TRUE(automatic.ok() && epipolar.ok());
  EXPECT_EQ(automatic->method, RenderMethod::kHomography);
  EXPECT_THAT(automatic->reason, HasSubstr("one plane"));
  EXPECT_EQ(epipolar->mesh.refined, 0);
  EXPECT_GE(scene.Quality(*automatic), scene.Quality(*epipolar) - 0.1);
  EXPECT_GT(scene.Quality(*automatic), 30.0);
  // The fronto-parallel plane at the mean depth is not that plane.
  auto fronto = scene.Render(RenderMethod::kHomography);
  ASSERT_TRUE(fronto.ok());
  EXPECT_GT(scene.Quality(*automatic), scene.Quality(*fronto) + 5);
}

// A scene far beyond the baseline: depth moves nothing by half a pixel, so the
// homography is exact and the search is skipped.
TEST(RenderView, AutoTakesTheHomographyBeyondTheBaseline) {
  const PlaneScene scene(0.0005, 6.0);
  auto automatic = scene.Render(RenderMethod::kAuto);
  auto epipolar = scene.Render(RenderMethod::kEpipolar);
  ASSERT_TRUE(automatic.ok() && epipolar.ok());
  EXPECT_EQ(automatic->method, RenderMethod::kHomography);
  EXPECT_THAT(automatic->reason, HasSubstr("half a pixel"));
  EXPECT_GE(scene.Quality(*automatic), scene.Quality(*epipolar) - 0.1);
  EXPECT_GT(scene.Quality(*automatic), 30.0);
}

// A scene of many depths is not mistaken for a plane.
TEST(RenderView, AutoSearchesDepthWhereTheSceneHasMany) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  auto result = RenderView(target, f.Select(target, 3), f.options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kEpipolar);
  EXPECT_GT(result->mesh.coarse, 0);
}

// Textureless vertices take their depth from their neighbours, unsearched, at
// no cost in accuracy.
TEST(RenderView, TexturelessVerticesSkipTheSearchAtNoCost) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth;
  RenderSynthView(*f.preset.world, target, 2, &truth, nullptr);
  RenderOptions o = f.options;
  o.method = RenderMethod::kEpipolar;
  auto skipping = RenderView(target, f.Select(target, 3), o);
  o.textureless_std = 0;
  auto searching = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(skipping.ok() && searching.ok());
  EXPECT_GT(skipping->mesh.textureless, 0);
  EXPECT_EQ(searching->mesh.textureless, 0);
  EXPECT_GE(Psnr(skipping->bgr, truth, skipping->coverage),
            Psnr(searching->bgr, truth, searching->coverage) - 0.2);
}

// Refining only where depth jumps searches a fraction of the vertices of the
// uniform fine mesh and matches its accuracy.
TEST(RenderView, RefinementWhereDepthJumpsMatchesTheUniformMesh) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth;
  RenderSynthView(*f.preset.world, target, 2, &truth, nullptr);
  RenderOptions o = f.options;
  o.method = RenderMethod::kEpipolar;
  o.mesh_step = 16;
  o.min_step = 4;
  auto adaptive = RenderView(target, f.Select(target, 3), o);
  o.mesh_step = 4;
  auto uniform = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(adaptive.ok() && uniform.ok());
  EXPECT_GT(adaptive->mesh.refined, 0);
  EXPECT_GT(adaptive->mesh.interpolated, 0);
  EXPECT_EQ(uniform->mesh.refined + uniform->mesh.interpolated, 0);
  EXPECT_LT(adaptive->mesh.coarse + adaptive->mesh.refined, uniform->mesh.coarse);
  EXPECT_GE(Psnr(adaptive->bgr, truth, adaptive->coverage),
            Psnr(uniform->bgr, truth, uniform->coverage) - 0.3);
}

// With the true depth, the occlusion test drops the references that do not see
// a pixel: fewer pixels covered, and the ghosts gone from those that are.
TEST(BlendWithDepth, OcclusionTestRemovesGhosts) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[2].camera;  // sees past the left wall's end
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  const std::vector<ReferenceView> refs = f.Select(target, 3);
  cv::Mat plain, plain_coverage, tested, tested_coverage;
  RenderOptions o;
  o.consistency = 0;  // its own test below
  BlendWithDepth(target, refs, depth, o, &plain, &plain_coverage);
  o.occlusion = true;
  BlendWithDepth(target, refs, depth, o, &tested, &tested_coverage);
  EXPECT_LE(Coverage(tested_coverage), Coverage(plain_coverage));
  EXPECT_GT(Psnr(tested, truth, tested_coverage), Psnr(plain, truth, plain_coverage) + 1);
}

// A reference that disagrees with the best-aligned one loses its weight: here
// one whose colours are inverted, which a plain blend lets through.
TEST(BlendWithDepth, ConsistencyWeightingSuppressesADisagreeingReference) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  std::vector<ReferenceView> refs = f.Select(target, 3);
  refs.back().bgr = cv::Scalar(255, 255, 255) - refs.back().bgr;
  RenderOptions o;
  o.compensate_exposure = false;  // an inverted image has no gain to compensate
  auto quality = [&](double consistency) {
    o.consistency = consistency;
    cv::Mat bgr, coverage;
    BlendWithDepth(target, refs, depth, o, &bgr, &coverage);
    return Psnr(bgr, truth, coverage);
  };
  EXPECT_GT(quality(10), quality(0) + 3);
}

// References past the eighth count like the first ones: eight that see
// nothing of what the target sees, then two that do, blend as the two alone,
// with the occlusion test and the consistency weighting too.
// RenderOptions::blend_nearest: where more references see a point than the
// k best, the others get no weight. The reference farthest from the target
// (at -b; the target is at 0.45 b) is never among the 2 best, so with k = 2
// inverting its colours changes nothing, while the default blend shows it.
TEST(BlendWithDepth, BlendNearestGivesTheReferencesPastTheKBestNoWeight) {
  PlaneScene scene(0.3, 4);
  const cv::Mat depth = scene.TargetDepth();
  std::vector<ReferenceView> inverted = scene.refs;
  cv::bitwise_not(scene.refs[0].bgr, inverted[0].bgr);
  auto blend = [&](const std::vector<ReferenceView>& refs, int k, cv::Mat* coverage) {
    RenderOptions o;
    o.blend_nearest = k;
    cv::Mat bgr;
    BlendWithDepth(scene.target, refs, depth, o, &bgr, coverage);
    return bgr;
  };
  cv::Mat coverage, ignored;
  const cv::Mat plain = blend(scene.refs, 2, &coverage);
  EXPECT_GT(Coverage(coverage), 0.9);
  EXPECT_GT(Psnr(plain, scene.truth, coverage), 30);
  EXPECT_GT(Psnr(blend(inverted, 2, &ignored), plain, coverage), 45);
  EXPECT_LT(Psnr(blend(inverted, 0, &ignored), plain, coverage), 40);
}

// The default blend runs row by row, reference-major (no per-pixel
// gathering); blend_nearest above the number of references gives every
// reference the same weights through the per-pixel path. The two agree at
// every pixel, with the references' own depth (confidence-weighted, occluded
// samples dropped) and exposure gains. On a CPU with AVX2 the row path sums 8
// columns at a time, so this also checks those sums against the per-pixel
// ones (DepthSparePassBlendsAsThePerPixelOne: with a mask of where to blend).
TEST(BlendWithDepth, TheRowWiseDefaultBlendIsThePerPixelOne) {
  Fixture f("orbit");
  const Camera target = f.preset.targets[0].camera;
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  depth.setTo(static_cast<float>(f.options.depth_range.far), depth == 0);
  std::vector<ReferenceView> refs = f.Select(target, 5);
  for (size_t i = 0; i < refs.size(); ++i) {
    RenderSynthView(*f.preset.world, refs[i].camera, 2, &refs[i].bgr, &refs[i].depth);
    refs[i].confidence = cv::Mat(refs[i].depth.size(), CV_32FC1, cv::Scalar(0.25 * (i % 4 + 1)));
    refs[i].bgr.convertTo(refs[i].bgr, -1, 1.0 + 0.1 * static_cast<double>(i));  // exposures differ
  }
  auto blend = [&](int nearest, cv::Mat* coverage) {
    RenderOptions o = f.options;
    o.blend_nearest = nearest;
    cv::Mat bgr;
    BlendWithDepth(target, refs, depth, o, &bgr, coverage);
    return bgr;
  };
  cv::Mat row_coverage, pixel_coverage;
  const cv::Mat by_row = blend(0, &row_coverage), by_pixel = blend(100, &pixel_coverage);
  EXPECT_GT(Coverage(row_coverage), 0.9);
  EXPECT_EQ(cv::countNonZero(row_coverage != pixel_coverage), 0);
  cv::Mat difference;
  cv::absdiff(by_row, by_pixel, difference);
  double worst = 0;
  cv::minMaxLoc(difference.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 1);  // float rounding of one sample's weight, nothing more
  EXPECT_GT(Psnr(by_row, truth, row_coverage), 20);
}

// RenderOptions::compensate_exposure: references shot at exposures 0.85, 1
// and 1 / 0.85 (their mean, in the log, 1) blend as if shot alike, where a
// plain blend is as bright as the weights happen to make it; with gains all 1
// it changes nothing.
TEST(BlendWithDepth, ExposureCompensationBlendsReferencesShotAtDifferentExposures) {
  PlaneScene scene(0.3, 4);
  const cv::Mat depth = scene.TargetDepth();
  auto blend = [&](const std::vector<ReferenceView>& refs, bool compensate, cv::Mat* coverage) {
    RenderOptions o;
    o.compensate_exposure = compensate;
    cv::Mat bgr;
    BlendWithDepth(scene.target, refs, depth, o, &bgr, coverage);
    return bgr;
  };
  std::vector<ReferenceView> exposed = scene.refs;
  const double gains[] = {0.85, 1.0, 1 / 0.85};
  for (size_t i = 0; i < exposed.size(); ++i) {
    cv::Mat shot;  // not in place: the copy shares the scene's pixels
    scene.refs[i].bgr.convertTo(shot, CV_8UC3, gains[i]);
    exposed[i].bgr = shot;
  }
  cv::Mat coverage, ignored;
  const cv::Mat alike = blend(scene.refs, false, &coverage);
  EXPECT_GT(Coverage(coverage), 0.9);
  const double plain = Psnr(blend(exposed, false, &ignored), scene.truth, coverage);
  const double compensated = Psnr(blend(exposed, true, &ignored), scene.truth, coverage);
  EXPECT_GT(compensated, 30);
  EXPECT_GT(compensated, plain + 3) << "plain " << plain;
  EXPECT_GT(Psnr(blend(scene.refs, true, &ignored), alike, coverage), 45);
}

TEST(BlendWithDepth, UsesReferencesPastTheEighth) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  const std::vector<ReferenceView> seeing = f.Select(target, 2);
  Rigid3d ahead;  // 1 km ahead of the reference: every point the target sees is behind it
  ahead.translation = Eigen::Vector3d(0, 0, -1e3);
  std::vector<ReferenceView> refs(8, seeing[0]);
  for (ReferenceView& blind : refs) {
    blind.camera = Camera(blind.camera.intrinsics(), ahead * blind.camera.cam_from_world());
  }
  refs.insert(refs.end(), seeing.begin(), seeing.end());
  RenderOptions plain, occluding, consistent;
  occluding.occlusion = true;
  consistent.consistency = 10;
  for (const RenderOptions& o : {plain, occluding, consistent}) {
    cv::Mat ten, ten_coverage, two, two_coverage;
    BlendWithDepth(target, refs, depth, o, &ten, &ten_coverage);
    BlendWithDepth(target, seeing, depth, o, &two, &two_coverage);
    EXPECT_GT(Coverage(two_coverage), 0.5);
    EXPECT_EQ(cv::norm(ten, two, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(ten_coverage, two_coverage, cv::NORM_INF), 0);
  }
}

// Every matching cost finds depth better than the cheap ends; the ones that
// need a patch refuse a single tap.
TEST(RenderView, EveryMatchingCostWorks) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  const double nearest = f.Quality(target, RenderMethod::kNearest);
  for (auto cost : {RenderOptions::MatchCost::kSad, RenderOptions::MatchCost::kZncc,
                    RenderOptions::MatchCost::kCensus}) {
    f.options.match_cost = cost;
    EXPECT_GT(f.Quality(target, RenderMethod::kEpipolar), nearest + 2) << MatchCostName(cost);
    f.options.patch_radius = 0;
    f.options.method = RenderMethod::kEpipolar;
    if (cost != RenderOptions::MatchCost::kSad) {
      EXPECT_THAT(RenderView(target, f.Select(target, 3), f.options).status(),
                  StatusIs(absl::StatusCode::kInvalidArgument, "RenderOptions.patch_radius"));
    }
    f.options = Fixture("corridor").options;
  }
}

TEST(RenderView, NoOverlapIsAClearError) {
  Fixture f("corridor");
  // Turned around: every reference is behind the target.
  Camera away = f.preset.targets[3].camera;
  Rigid3d turn;
  turn.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()));
  away = Camera(away.intrinsics(), turn * away.cam_from_world());
  RenderOptions o = f.options;
  for (RenderMethod method : {RenderMethod::kEpipolar, RenderMethod::kPlaneSweep,
                              RenderMethod::kHomography}) {
    o.method = method;
    EXPECT_THAT(RenderView(away, f.Select(away, 3), o).status(),
                StatusIs(absl::StatusCode::kFailedPrecondition, "no reference sees"))
        << RenderMethodName(method);
  }
}

TEST(RenderView, RejectsBadInput) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  RenderOptions o = f.options;
  o.method = RenderMethod::kEpipolar;
  EXPECT_THAT(RenderView(target, f.Select(target, 1), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs at least 2"));
  EXPECT_THAT(RenderView(target, {}, o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no reference"));
  o.depth_range = {5, 1};
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "RenderOptions.depth_range"));
  o = f.options;
  o.method = RenderMethod::kOracle;
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "RenderOptions.oracle_depth"));
  o.oracle_depth = cv::Mat(60, 80, CV_32FC1, cv::Scalar(5));
  EXPECT_THAT(
      RenderView(target, f.Select(target, 3), o).status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               "RenderOptions.oracle_depth: must be the target's size, 160x120 (got 80x60)"));
  std::vector<ReferenceView> refs = f.Select(target, 3);
  refs[2].mesh_depth = cv::Mat(60, 80, CV_32FC1, cv::Scalar(5));
  EXPECT_THAT(RenderView(target, refs, f.options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "depth map, confidence or mesh depth is not a CV_32FC1 image of its size"));
  refs[2].mesh_depth = cv::Mat();
  refs[1].bgr = refs[1].bgr(cv::Rect(0, 0, 80, 60)).clone();
  o = f.options;
  EXPECT_THAT(
      RenderView(target, refs, o).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, "not a CV_8UC3 image of its camera's size"));
}

TEST(RenderOptionsValidate, TheDefaultsAndEveryRulesBoundaryAreValid) {
  EXPECT_THAT(RenderOptions().Validate(), IsOk());
  RenderOptions o;
  o.refs = 1;
  o.mesh_step = o.min_step = 1;
  o.depth_samples = o.refine_samples = 2;
  o.jump_px = 0;
  o.patch_radius = 0;
  o.textureless_std = 0;
  o.smoothness = 0;
  o.planes = 2;
  o.window = 1;
  o.consistency = 0;
  o.plane_depth = 0;
  EXPECT_THAT(o.Validate(), IsOk());
  for (int radius : {1, 3}) {
    for (auto cost : {RenderOptions::MatchCost::kZncc, RenderOptions::MatchCost::kCensus}) {
      o.patch_radius = radius;
      o.match_cost = cost;
      EXPECT_THAT(o.Validate(), IsOk()) << MatchCostName(cost) << " radius " << radius;
    }
  }
  o = RenderOptions();
  o.method = RenderMethod::kOracle;
  o.oracle_depth = cv::Mat(2, 2, CV_32FC1, cv::Scalar(1));
  EXPECT_THAT(o.Validate(), IsOk());
}

// Each rule broken alone is refused, the message naming the field, the rule
// and the value.
TEST(RenderOptionsValidate, RefusesEveryBrokenRuleNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::pair<std::function<void(RenderOptions&)>, std::string>> cases = {
      {[](RenderOptions& o) { o.refs = 0; }, "RenderOptions.refs: must be >= 1 (got 0)"},
      {[](RenderOptions& o) {
         o.depth_range = {0, 10};
       },
       "RenderOptions.depth_range: must be 0 < near < far < infinity (got near 0, far 10)"},
      {[](RenderOptions& o) {
         o.depth_range = {5, 1};
       },
       "RenderOptions.depth_range: must be 0 < near < far < infinity (got near 5, far 1)"},
      {[](RenderOptions& o) {
         o.depth_range = {5, 5};
       },
       "RenderOptions.depth_range"},
      {[&](RenderOptions& o) {
         o.depth_range = {1, inf};
       },
       "RenderOptions.depth_range"},
      {[&](RenderOptions& o) {
         o.depth_range = {nan, 10};
       },
       "RenderOptions.depth_range"},
      {[](RenderOptions& o) { o.min_step = 0; }, "RenderOptions.min_step: must be >= 1 (got 0)"},
      {[](RenderOptions& o) { o.mesh_step = 2; },
       "RenderOptions.mesh_step: must be >= RenderOptions.min_step (got 2 < 4)"},
      {[](RenderOptions& o) { o.depth_samples = 1; },
       "RenderOptions.depth_samples: must be >= 2 (got 1)"},
      {[](RenderOptions& o) { o.refine_samples = 1; },
       "RenderOptions.refine_samples: must be >= 2 (got 1)"},
      {[](RenderOptions& o) { o.jump_px = -1; }, "RenderOptions.jump_px: must be >= 0 (got -1)"},
      {[&](RenderOptions& o) { o.jump_px = nan; }, "RenderOptions.jump_px: must be >= 0 (got nan)"},
      {[](RenderOptions& o) { o.patch_radius = -1; },
       "RenderOptions.patch_radius: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.match_cost = RenderOptions::MatchCost::kZncc, o.patch_radius = 0; },
       "RenderOptions.patch_radius: must be 1 to 3 with RenderOptions.match_cost zncc or census"},
      {[](RenderOptions& o) {
         o.match_cost = RenderOptions::MatchCost::kCensus, o.patch_radius = 4;
       },
       "RenderOptions.patch_radius: must be 1 to 3 with RenderOptions.match_cost zncc or census "
       "(a census holds 64 taps) (got 4)"},
      {[](RenderOptions& o) { o.truncation = 0; },
       "RenderOptions.truncation: must be > 0 and finite (got 0)"},
      {[&](RenderOptions& o) { o.truncation = inf; },
       "RenderOptions.truncation: must be > 0 and finite (got inf)"},
      {[](RenderOptions& o) { o.textureless_std = -1; },
       "RenderOptions.textureless_std: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.smoothness = -0.5; },
       "RenderOptions.smoothness: must be >= 0 and finite (got -0.5)"},
      {[&](RenderOptions& o) { o.smoothness = inf; },
       "RenderOptions.smoothness: must be >= 0 and finite (got inf)"},
      {[](RenderOptions& o) { o.planes = 1; }, "RenderOptions.planes: must be >= 2 (got 1)"},
      {[](RenderOptions& o) { o.window = 4; },
       "RenderOptions.window: must be odd and >= 1 (got 4)"},
      {[](RenderOptions& o) { o.window = -1; },
       "RenderOptions.window: must be odd and >= 1 (got -1)"},
      {[](RenderOptions& o) { o.consistency = -1; },
       "RenderOptions.consistency: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.blend_nearest = -1; },
       "RenderOptions.blend_nearest: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.plane_depth = -1; },
       "RenderOptions.plane_depth: must be >= 0 and finite (got -1)"},
      {[](RenderOptions& o) { o.method = RenderMethod::kOracle; },
       "RenderOptions.oracle_depth: must be a CV_32FC1 depth map for the oracle method (got "
       "none)"},
      {[](RenderOptions& o) {
         o.method = RenderMethod::kOracle;
         o.oracle_depth = cv::Mat(2, 2, CV_8UC1, cv::Scalar(1));
       },
       "RenderOptions.oracle_depth: must be a CV_32FC1 depth map for the oracle method (got "
       "another type)"},
  };
  for (const auto& [change, message] : cases) {
    RenderOptions o;
    change(o);
    EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, message));
  }
}

TEST(SelectReferences, PrefersTheReferencesLookingAtWhatTheTargetSees) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;  // behind reference 7 (x = -0.25)
  std::vector<Camera> cameras;
  for (const ReferenceView& v : f.all) cameras.push_back(v.camera);
  const auto chosen = SelectReferences(target, cameras, 3, 6.0);
  ASSERT_EQ(chosen.size(), 3u);
  EXPECT_EQ(chosen[0], 7u);
  for (size_t i : chosen) EXPECT_LE(std::abs(static_cast<int>(i) - 7), 1);
}

}  // namespace
}  // namespace ibr
