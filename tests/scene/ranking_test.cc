#include "scene/ranking.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ibr {
namespace {

using ::testing::ElementsAre;

TEST(Ranking, TiesShareTheBestRank) {
  const Ranking ranking(std::vector<double>{0.5, 2.0, 1.0, 2.0, 0.1});
  EXPECT_THAT(ranking.order(),
              ElementsAre(RefIndex(1), RefIndex(3), RefIndex(2), RefIndex(0), RefIndex(4)));
  EXPECT_EQ(ranking.rank(RefIndex(1)), 1);
  EXPECT_EQ(ranking.rank(RefIndex(3)), 1);
  EXPECT_EQ(ranking.rank(RefIndex(2)), 3);
  EXPECT_EQ(ranking.rank(RefIndex(4)), 5);
  EXPECT_THAT(ranking.Top(2), ElementsAre(RefIndex(1), RefIndex(3)));
  EXPECT_EQ(ranking.Top(9).size(), 5u);  // never more than there are
}

TEST(InverseDistanceWeight, NearerIsHeavierAndCoincidentIsFinite) {
  Viewpoint view;
  view.position = Eigen::Vector3d(0, 0, -1);
  const ReferencePose near{Eigen::Vector3d(0.5, 0, 0), Eigen::Vector3d::UnitZ()};
  const ReferencePose far{Eigen::Vector3d(3, 0, 0), Eigen::Vector3d::UnitZ()};
  EXPECT_GT(InverseDistanceWeight(view, near), InverseDistanceWeight(view, far));
  const ReferencePose same{view.position, Eigen::Vector3d::UnitZ()};
  EXPECT_TRUE(std::isfinite(InverseDistanceWeight(view, same)));
  EXPECT_GT(InverseDistanceWeight(view, same), InverseDistanceWeight(view, near));
}

TEST(AngularWeight, FollowsTheViewingDirection) {
  Viewpoint view;
  view.position = Eigen::Vector3d(0, 0, -1);
  view.focus_depth = 5;
  const ReferencePose left{Eigen::Vector3d(-2, 0, 0), Eigen::Vector3d::UnitZ()};
  const ReferencePose right{Eigen::Vector3d(2, 0, 0), Eigen::Vector3d::UnitZ()};
  EXPECT_DOUBLE_EQ(AngularWeight(view, left), AngularWeight(view, right));
  view.forward = Eigen::Vector3d(0.5, 0, 1).normalized();  // turned right
  EXPECT_GT(AngularWeight(view, right), AngularWeight(view, left));
  const ReferencePose behind{Eigen::Vector3d(0, 0, 10), Eigen::Vector3d::UnitZ()};
  EXPECT_EQ(AngularWeight(view, behind), -2.0);  // the focus point is behind it
}

// A 60-degree camera (80x60 pixels) at `centre`, turned `yaw` about the
// down axis (+y) from looking along +z, then pitched `pitch` about its right
// axis (positive: up).
Camera TurnedCamera(const Eigen::Vector3d& centre, double yaw, double pitch = 0) {
  const double f = 40 / std::tan(M_PI / 6);
  const Intrinsics k{f, f, 40, 30, 80, 60};
  const Eigen::Quaterniond world_from_cam(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()));
  Rigid3d cam_from_world;
  cam_from_world.rotation = world_from_cam.conjugate();
  cam_from_world.translation = -(cam_from_world.rotation * centre);
  return Camera(k, cam_from_world);
}

// A corridor and a side wall: nine references on the line z = 0 looking along
// +z, and five on the line x = -1 from z = 1.5 to 3.5 looking along +x
// (indices 9-13). The camera stands in front of the first line at (0, 0, 1).
class TurnInPlace : public ::testing::Test {
 protected:
  TurnInPlace() {
    for (int i = -4; i <= 4; ++i) {
      references_.push_back(ReferencePoseOf(TurnedCamera(Eigen::Vector3d(0.5 * i, 0, 0), 0)));
    }
    for (int j = 0; j < 5; ++j) {
      references_.push_back(
          ReferencePoseOf(TurnedCamera(Eigen::Vector3d(-1, 0, 1.5 + 0.5 * j), M_PI / 2)));
    }
  }
  static bool LooksAlongX(RefIndex index) { return index.value() >= 9; }

  std::vector<ReferencePose> references_;
  const Eigen::Vector3d centre_{0, 0, 1};
};

TEST_F(TurnInPlace, LookingAheadRanksTheLineByDistance) {
  const Ranking ranking(ViewOf(TurnedCamera(centre_, 0), 5), references_, ViewCoverageWeight);
  // The reference straight ahead, then its neighbours, symmetric ones tied.
  EXPECT_EQ(ranking.order()[0], RefIndex(4));
  EXPECT_EQ(ranking.rank(RefIndex(3)), 2);
  EXPECT_EQ(ranking.rank(RefIndex(5)), 2);
  EXPECT_LT(ranking.rank(RefIndex(3)), ranking.rank(RefIndex(2)));
  EXPECT_LT(ranking.rank(RefIndex(2)), ranking.rank(RefIndex(1)));
  for (RefIndex index : ranking.Top(5)) EXPECT_FALSE(LooksAlongX(index)) << index.value();
}

TEST_F(TurnInPlace, TurnedNinetyDegreesRanksFirstTheReferencesLookingThatWay) {
  const Viewpoint turned = ViewOf(TurnedCamera(centre_, M_PI / 2), 5);
  const Ranking ranking(turned, references_, ViewCoverageWeight);
  for (RefIndex index : ranking.Top(5)) EXPECT_TRUE(LooksAlongX(index)) << index.value();
  // The one nearest the camera's axis sees all of the view, nearly head on.
  EXPECT_EQ(ranking.order()[0], RefIndex(9));
  EXPECT_NEAR(ranking.weight(RefIndex(9)), 1.0, 0.02);
  // The first line sees nothing of it: the view's points are outside its images.
  for (int i = 0; i < 9; ++i) EXPECT_EQ(ranking.weight(RefIndex(i)), 0.0) << i;
  // One focus point is not enough: to AngularWeight the far end of the first
  // line, which has the point 77 degrees off its axis, is second best.
  const Ranking angular(turned, references_, AngularWeight);
  EXPECT_EQ(angular.order()[0], RefIndex(9));
  EXPECT_EQ(angular.order()[1], RefIndex(0));
}

TEST_F(TurnInPlace, PitchedUpRanksTheReferencesLookingUp) {
  references_.push_back(ReferencePoseOf(TurnedCamera(Eigen::Vector3d(0, 0.5, 1), 0, M_PI / 2)));
  const Ranking level(ViewOf(TurnedCamera(centre_, 0), 5), references_, ViewCoverageWeight);
  EXPECT_EQ(level.weight(RefIndex(14)), 0.0);
  const Ranking pitched(ViewOf(TurnedCamera(centre_, 0, M_PI / 2), 5), references_,
                        ViewCoverageWeight);
  EXPECT_EQ(pitched.order()[0], RefIndex(14));
  // Pitched up 30 degrees, the line ahead still sees the lower part of the view.
  const Ranking partly(ViewOf(TurnedCamera(centre_, 0, M_PI / 6), 5), references_,
                       ViewCoverageWeight);
  EXPECT_EQ(partly.order()[0], RefIndex(4));
  EXPECT_GT(partly.weight(RefIndex(4)), 0.3);
  EXPECT_LT(partly.weight(RefIndex(4)), 0.5);
}

TEST(ViewCoverageWeight, WithoutFieldsOfViewIsTheCosineAtTheFocusPoint) {
  Viewpoint view;
  view.position = Eigen::Vector3d(0, 0, -1);
  view.focus_depth = 5;
  const ReferencePose left{Eigen::Vector3d(-2, 0, 0), Eigen::Vector3d::UnitZ()};
  EXPECT_NEAR(ViewCoverageWeight(view, left), AngularWeight(view, left), 1e-12);
  const ReferencePose behind{Eigen::Vector3d(0, 0, 10), Eigen::Vector3d::UnitZ()};
  EXPECT_EQ(ViewCoverageWeight(view, behind), 0.0);
}

TEST(FieldOfViewOf, IsTheImageRectangleAtUnitDepth) {
  const FieldOfView fov = FieldOfViewOf(Intrinsics{100, 50, 40, 30, 100, 60});
  EXPECT_DOUBLE_EQ(fov.left, -0.4);
  EXPECT_DOUBLE_EQ(fov.right, 0.6);
  EXPECT_DOUBLE_EQ(fov.top, -0.6);
  EXPECT_DOUBLE_EQ(fov.bottom, 0.6);
  EXPECT_FALSE(FieldOfViewOf(Intrinsics{}).known());
}

}  // namespace
}  // namespace ibr
