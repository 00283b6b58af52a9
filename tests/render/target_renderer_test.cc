#include "render/target_renderer.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "scene/scene.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;

// The references decoded stay within the bound, the least recently used
// dropped, and a dropped one decoded again renders the same view.
TEST(TargetRenderer, KeepsTheReferencesInUseAndNoMore) {
  TempDir dir;
  const SceneManifest manifest = WriteTinyScene(dir.path(), 8);
  auto scene = LoadScene(dir.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  const auto view_at = [&](size_t i) { return manifest.CameraOf(manifest.images[i]); };
  RenderOptions nearest;
  nearest.method = RenderMethod::kNearest;
  nearest.refs = 1;
  TargetRenderer bounded(*scene, 6, 3, /*kept=*/2);
  auto first = bounded.Render(view_at(0), nearest);
  ASSERT_TRUE(first.ok()) << first.status();
  for (size_t i = 1; i < manifest.images.size(); ++i) {
    ASSERT_TRUE(bounded.Render(view_at(i), nearest).ok());
    EXPECT_LE(bounded.decoded(), 2u) << i;
  }
  auto again = bounded.Render(view_at(0), nearest);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(cv::norm(first->result.bgr, again->result.bgr, cv::NORM_INF), 0);

  // By default: twice the references a view may use (here 2 x (6 + 3)).
  TargetRenderer unbounded(*scene, 6, 3);
  for (size_t i = 0; i < manifest.images.size(); ++i) {
    ASSERT_TRUE(unbounded.Render(view_at(i), nearest).ok());
  }
  EXPECT_EQ(unbounded.decoded(), manifest.images.size());
}

}  // namespace
}  // namespace ibr
