#include "viewer/flight.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::EigenNear;

// A camera away from the origin, turned, so that its axes are not the world's.
Rigid3d StartPose() {
  Rigid3d cam_from_world;
  cam_from_world.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  cam_from_world.translation = Eigen::Vector3d(0.3, -1.0, 2.0);
  return cam_from_world;
}

Eigen::Vector3d CentreOf(const Rigid3d& cam_from_world) {
  return -(cam_from_world.rotation.conjugate() * cam_from_world.translation);
}

// The camera's axis `i` (0 right, 1 down, 2 forward) in the world.
Eigen::Vector3d AxisOf(const Rigid3d& cam_from_world, int i) {
  return cam_from_world.rotation.conjugate().toRotationMatrix().col(i);
}

TEST(Flight, MovesByTheStepAlongTheCameraAxesKeepingTheOrientation) {
  const Rigid3d start = StartPose();
  const Eigen::Vector3d centre = CentreOf(start);
  const struct {
    int key;
    int axis;
    double sign;
  } moves[] = {{'w', 2, 1}, {'s', 2, -1}, {'d', 0, 1}, {'a', 0, -1}};
  for (const auto& move : moves) {
    Flight flight(start);
    EXPECT_TRUE(flight.Key(move.key));
    EXPECT_THAT(CentreOf(flight.pose()),
                EigenNear(centre + move.sign * flight.step() * AxisOf(start, move.axis), 1e-12))
        << static_cast<char>(move.key);
    EXPECT_NEAR(flight.pose().rotation.angularDistance(start.rotation), 0, 1e-12);
  }
}

TEST(Flight, TurnsAboutTheDownAxisKeepingTheCentre) {
  const Rigid3d start = StartPose();
  for (const int key : {'q', 'e'}) {
    Flight flight(start);
    EXPECT_TRUE(flight.Key(key));
    EXPECT_THAT(CentreOf(flight.pose()), EigenNear(CentreOf(start), 1e-12));
    EXPECT_THAT(AxisOf(flight.pose(), 1), EigenNear(AxisOf(start, 1), 1e-12));
    EXPECT_NEAR(flight.pose().rotation.angularDistance(start.rotation), Flight::kTurnRadians,
                1e-12);
    EXPECT_NEAR(std::acos(AxisOf(flight.pose(), 2).dot(AxisOf(start, 2))), Flight::kTurnRadians,
                1e-9);
  }
  // q and e turn opposite ways: one undoes the other.
  Flight flight(start);
  flight.Key('q');
  flight.Key('e');
  EXPECT_NEAR(flight.pose().rotation.angularDistance(start.rotation), 0, 1e-12);
  EXPECT_THAT(CentreOf(flight.pose()), EigenNear(CentreOf(start), 1e-12));
}

TEST(Flight, PlusAndMinusScaleTheStep) {
  Flight flight(StartPose());
  const double step = flight.step();
  EXPECT_TRUE(flight.Key('+'));
  EXPECT_DOUBLE_EQ(flight.step(), 1.5 * step);
  EXPECT_TRUE(flight.Key('-'));
  EXPECT_TRUE(flight.Key('-'));
  EXPECT_DOUBLE_EQ(flight.step(), step / 1.5);
  EXPECT_THAT(CentreOf(flight.pose()), EigenNear(CentreOf(StartPose()), 1e-12));
}

TEST(Flight, EscapeEndsAndOtherKeysDoNothing) {
  const Rigid3d start = StartPose();
  Flight flight(start);
  EXPECT_TRUE(flight.Key('x'));
  EXPECT_TRUE(flight.Key(' '));
  EXPECT_THAT(flight.pose().translation, EigenNear(start.translation, 1e-12));
  EXPECT_NEAR(flight.pose().rotation.angularDistance(start.rotation), 0, 1e-12);
  EXPECT_FALSE(flight.Key(Flight::kEscape));
}

TEST(WithOverlay, DrawsOnACopyOfTheFrame) {
  ViewerFrame frame;
  frame.bgr = cv::Mat::zeros(120, 160, CV_8UC3);
  frame.ms = 12.5;
  frame.method = "epipolar";
  frame.texture = {ImageId(1), ImageId(3)};
  const cv::Mat shown = WithOverlay(frame);
  EXPECT_EQ(shown.size(), frame.bgr.size());
  EXPECT_EQ(shown.type(), frame.bgr.type());
  EXPECT_GT(cv::countNonZero(shown.reshape(1)), 0);                    // the text
  EXPECT_EQ(cv::countNonZero(frame.bgr.reshape(1)), 0);                // the frame itself untouched
  EXPECT_EQ(cv::countNonZero(shown.rowRange(60, 120).reshape(1)), 0);  // only the top corner
}

}  // namespace
}  // namespace ibr
