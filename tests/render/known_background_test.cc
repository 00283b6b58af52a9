#include "render/known_background.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/fs.h"
#include "render/scene_depth.h"
#include "render/target_renderer.h"
#include "scene/io/depth_io.h"
#include "scene/io/ground_truth.h"
#include "scene/io/image_io.h"
#include "scene/io/synth.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::TempDir;

constexpr auto kNoSurface = static_cast<uchar>(DepthProvenance::kNoSurface);
constexpr int kWidth = 96, kHeight = 72;

TEST(NoSurfaceDistance, IsTheDistanceToTheNearestOtherPixel) {
  EXPECT_TRUE(NoSurfaceDistance(cv::Mat()).empty());
  cv::Mat provenance(10, 20, CV_8UC1, cv::Scalar(kNoSurface));
  provenance.colRange(10, 20).setTo(static_cast<uchar>(DepthProvenance::kEstimated));
  const cv::Mat distance = NoSurfaceDistance(provenance);
  ASSERT_EQ(distance.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(distance.at<float>(5, 9), 1.0f);
  EXPECT_FLOAT_EQ(distance.at<float>(5, 2), 8.0f);
  EXPECT_FLOAT_EQ(distance.at<float>(5, 12), 0.0f);
  EXPECT_TRUE(NoSurfaceDistance(provenance.colRange(10, 20).clone()).empty());
}

TEST(NoSurfaceColour, IsTheMedianOfTheBackgroundPixels) {
  cv::Mat provenance(4, 4, CV_8UC1, cv::Scalar(kNoSurface));
  provenance.row(0).setTo(static_cast<uchar>(DepthProvenance::kEstimated));
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(250, 240, 230));
  bgr.row(0).setTo(cv::Scalar(0, 0, 255));  // an object, not the background
  bgr.at<cv::Vec3b>(2, 2) = cv::Vec3b(0, 0, 0);
  EXPECT_EQ(NoSurfaceColour(bgr, provenance), cv::Vec3b(250, 240, 230));
}

// A reference that sees background everywhere but in a square proves the
// target rays that miss the square empty, and no ray that meets it.
TEST(FindKnownBackground, ProvesTheRaysThatMeetNothing) {
  const Intrinsics k{40, 40, 20, 15, 40, 30};
  Rigid3d at_origin;
  Rigid3d beside;  // its centre half a unit left of the target's
  beside.translation = Eigen::Vector3d(0.5, 0, 0);
  ReferenceView ref(ImageId(1), Camera(k, beside),
                    cv::Mat(30, 40, CV_8UC3, cv::Scalar::all(200)));
  ref.depth = cv::Mat::zeros(30, 40, CV_32FC1);
  ref.confidence = cv::Mat::zeros(30, 40, CV_32FC1);
  ref.provenance = cv::Mat(30, 40, CV_8UC1, cv::Scalar(kNoSurface));
  const cv::Rect square(15, 10, 10, 10);
  ref.depth(square).setTo(4.0f);
  ref.confidence(square).setTo(1.0f);
  ref.provenance(square).setTo(static_cast<uchar>(DepthProvenance::kEstimated));
  ref.bgr(square).setTo(cv::Scalar(0, 0, 255));
  DeriveMeshDepth(ref);
  EXPECT_EQ(ref.background_bgr, cv::Vec3b(200, 200, 200));
  const Camera target(k, at_origin);
  const cv::Mat holes = cv::Mat::zeros(30, 40, CV_32FC1);
  auto background = FindKnownBackground(target, {ref}, holes, {3, 5});
  ASSERT_TRUE(background.has_value());
  EXPECT_EQ(background->bgr, cv::Vec3b(200, 200, 200));
  EXPECT_EQ(background->pixels, cv::countNonZero(background->mask));
  // Far from the square in the target: proven; at its middle: not (the
  // reference sees a surface along that ray); a pixel with depth: not tried.
  EXPECT_EQ(background->mask.at<uchar>(3, 3), 255);
  EXPECT_EQ(background->mask.at<uchar>(15, 18), 0);
  cv::Mat covered = holes.clone();
  covered.at<float>(3, 3) = 4.0f;
  EXPECT_EQ(FindKnownBackground(target, {ref}, covered, {3, 5})->mask.at<uchar>(3, 3), 0);
  // A ray that the reference does not see is not proven: the right edge of
  // the target, which it sees out of its image.
  EXPECT_EQ(background->mask.at<uchar>(15, 39), 0);
  // Without no-surface pixels there is nothing to prove with.
  ref.provenance.setTo(static_cast<uchar>(DepthProvenance::kNone));
  DeriveMeshDepth(ref);
  EXPECT_FALSE(FindKnownBackground(target, {ref}, holes, {3, 5}).has_value());
}

// The object preset, small, through `ibr scene depth` and the depth method,
// with and without the masks the built-in scene writes: without, the
// background near the object takes the object's texture (fusion and
// completion give it a depth); with, the view's background (the truth's
// depth 0) is the background's colour, untextured, and counts as seen.
class ObjectOnABackground : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    SynthOptions synth;
    synth.preset = "object";
    synth.width = kWidth;
    synth.height = kHeight;
    synth.supersample = 1;
    synth.out = *dir_ / "masked";
    ASSERT_TRUE(WriteSynthScene(synth).ok());
    ASSERT_TRUE(CopyTree(*dir_ / "masked", *dir_ / "unmasked"));
    auto unmasked = LoadScene(*dir_ / "unmasked");
    ASSERT_TRUE(unmasked.ok()) << unmasked.status();
    for (ReferenceImage& image : unmasked->manifest.images) image.mask.reset();
    ASSERT_TRUE(WriteManifest(*dir_ / "unmasked", unmasked->manifest).ok());
    for (const char* name : {"masked", "unmasked"}) {
      auto report = ComputeSceneDepth(*dir_ / name, {});
      ASSERT_TRUE(report.ok()) << report.status();
    }
  }
  static void TearDownTestSuite() { delete dir_; }

  static bool CopyTree(const fs::path& from, const fs::path& to) {
    std::error_code ec;
    fs::copy(from, to, fs::copy_options::recursive, ec);
    return !ec;
  }

  struct Rendered {
    RenderResult result;
    cv::Mat truth_background;  // 255 where the target's ray meets no surface
  };
  static Rendered Render(const char* name, size_t target) {
    Rendered out;
    auto scene = LoadScene(*dir_ / name);
    EXPECT_TRUE(scene.ok()) << scene.status();
    const absl::StatusOr<SynthPreset> preset = MakeSynthPreset("object", kWidth, kHeight);
    EXPECT_TRUE(preset.ok()) << preset.status();
    const NamedCamera& view = preset->targets[target];
    auto truth = ReadGroundTruthDepth(*dir_ / name / "targets" / "depth" /
                                      GroundTruthDepthName(view.name));
    EXPECT_TRUE(truth.ok()) << truth.status();
    out.truth_background = *truth == 0;
    TargetRenderer renderer(*scene, 6, 3);
    RenderOptions options;
    options.method = RenderMethod::kDepth;
    options.depth_range = scene->manifest.depth_range;
    auto rendered = renderer.Render(view.camera, options);
    EXPECT_TRUE(rendered.ok()) << rendered.status();
    out.result = rendered->result;
    return out;
  }

  // The share of the truth's background pixels whose colour is within 6
  // grey levels of `colour` in every channel.
  static double ShareOf(const Rendered& view, const cv::Vec3b& colour) {
    cv::Mat difference;
    cv::absdiff(view.result.bgr, cv::Scalar(colour[0], colour[1], colour[2]), difference);
    std::vector<cv::Mat> channels;
    cv::split(difference, channels);
    const cv::Mat near = (channels[0] <= 6) & (channels[1] <= 6) & (channels[2] <= 6);
    return cv::countNonZero(near & view.truth_background) /
           static_cast<double>(cv::countNonZero(view.truth_background));
  }

  static TempDir* dir_;
};
TempDir* ObjectOnABackground::dir_ = nullptr;

TEST_F(ObjectOnABackground, MasksGiveTheBackgroundNoDepth) {
  auto scene = LoadScene(*dir_ / "masked");
  ASSERT_TRUE(scene.ok()) << scene.status();
  const ReferenceImage& image = scene->manifest.images[7];
  auto map = LoadDepthMap(*scene, image);
  ASSERT_TRUE(map.ok()) << map.status();
  auto truth = ReadGroundTruthDepth(*dir_ / "masked" / "truth" / "depth" /
                                    GroundTruthDepthName(image.name));
  ASSERT_TRUE(truth.ok()) << truth.status();
  EXPECT_EQ(cv::countNonZero((map->provenance == kNoSurface) != (*truth == 0)), 0);
  EXPECT_EQ(cv::countNonZero((map->depth > 0) & (*truth == 0)), 0);
}

TEST_F(ObjectOnABackground, TheBackgroundIsTheBackgroundColourNotTextured) {
  for (size_t target : {1u, 4u}) {
    const Rendered masked = Render("masked", target);
    ASSERT_FALSE(masked.result.background.empty()) << "target " << target;
    const cv::Mat drawn = masked.result.background;
    // Only where the truth sees no surface, but for pixels on its silhouette
    // (the masks say what the pixel centres' rays meet) and a stray pixel or
    // two (the proof is sampled along the ray), and nearly all of it.
    cv::Mat near_background;
    cv::dilate(masked.truth_background, near_background, cv::Mat::ones(3, 3, CV_8UC1));
    EXPECT_LE(cv::countNonZero(drawn & ~near_background), 2) << "target " << target;
    EXPECT_GT(cv::countNonZero(drawn), 0.9 * cv::countNonZero(masked.truth_background))
        << "target " << target;
    cv::Vec3b colour = masked.result.bgr.at<cv::Vec3b>(0, 0);
    for (int r = 0; r < drawn.rows; ++r) {
      for (int c = 0; c < drawn.cols; ++c) {
        if (drawn.at<uchar>(r, c)) colour = masked.result.bgr.at<cv::Vec3b>(r, c);
      }
    }
    EXPECT_GE(ShareOf(masked, colour), 0.95) << "target " << target;
    EXPECT_LT(masked.result.filled, 0.1) << "target " << target;
    // Without the masks, the same background is textured in places.
    const Rendered unmasked = Render("unmasked", target);
    EXPECT_TRUE(unmasked.result.background.empty()) << "target " << target;
    EXPECT_LT(ShareOf(unmasked, colour), ShareOf(masked, colour) - 0.03)
        << "target " << target << ": " << ShareOf(unmasked, colour) << " without masks, "
        << ShareOf(masked, colour) << " with";
  }
}

}  // namespace
}  // namespace ibr
