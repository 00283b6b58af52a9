#include "scene/ranking.h"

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

}  // namespace
}  // namespace ibr
