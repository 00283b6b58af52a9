#include "viewer/flight.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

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

FlightOptions Options() {
  FlightOptions options;
  options.speed = 2.0;
  options.look_radians_per_pixel = 0.01;
  return options;
}

TEST(Flight, HeldKeysMoveAtTheSpeedForTheTimeHeldKeepingTheOrientation) {
  const Rigid3d start = StartPose();
  const struct {
    bool FlightInput::*key;
    int axis;
    double sign;
  } moves[] = {{&FlightInput::forward, 2, 1}, {&FlightInput::back, 2, -1},
               {&FlightInput::right, 0, 1},   {&FlightInput::left, 0, -1},
               {&FlightInput::down, 1, 1},    {&FlightInput::up, 1, -1}};
  for (const auto& move : moves) {
    for (const double dt_s : {0.25, 1.0}) {
      Flight flight(start, Options());
      FlightInput input;
      input.*move.key = true;
      flight.Advance(input, dt_s);
      EXPECT_THAT(
          CentreOf(flight.pose()),
          EigenNear(CentreOf(start) + move.sign * 2.0 * dt_s * AxisOf(start, move.axis), 1e-12))
          << move.axis << " " << move.sign << " " << dt_s;
      EXPECT_NEAR(flight.pose().rotation.angularDistance(start.rotation), 0, 1e-12);
    }
  }
}

TEST(Flight, FramesAddUpToTheTimeHeld) {
  // Ten frames of 0.1 s move as far as one of 1 s.
  Flight many(StartPose(), Options()), one(StartPose(), Options());
  FlightInput input;
  input.forward = true;
  for (int i = 0; i < 10; ++i) many.Advance(input, 0.1);
  one.Advance(input, 1.0);
  EXPECT_THAT(CentreOf(many.pose()), EigenNear(CentreOf(one.pose()), 1e-12));
}

TEST(Flight, DiagonalsAreNotFasterAndOppositeKeysCancel) {
  const Rigid3d start = StartPose();
  Flight diagonal(start, Options());
  FlightInput input;
  input.forward = input.right = true;
  diagonal.Advance(input, 1.0);
  EXPECT_NEAR((CentreOf(diagonal.pose()) - CentreOf(start)).norm(), 2.0, 1e-12);

  Flight still(start, Options());
  const Rigid3d before = still.pose();
  FlightInput opposite;
  opposite.forward = opposite.back = true;
  still.Advance(opposite, 1.0);
  still.Advance(FlightInput(), 1.0);
  // Exactly: nothing is added, so frames without a key have the same pose.
  EXPECT_EQ(still.pose().translation, before.translation);
  EXPECT_EQ(still.pose().rotation.coeffs(), before.rotation.coeffs());
}

TEST(Flight, DragRightTurnsRightAboutTheStartDownAxis) {
  const Rigid3d start = StartPose();
  Flight flight(start, Options());
  FlightInput input;
  input.drag_pixels = Eigen::Vector2d(30, 0);
  flight.Advance(input, 0.1);
  EXPECT_NEAR(flight.yaw(), 0.3, 1e-12);
  EXPECT_THAT(CentreOf(flight.pose()), EigenNear(CentreOf(start), 1e-12));
  EXPECT_THAT(AxisOf(flight.pose(), 1), EigenNear(AxisOf(start, 1), 1e-12));
  const Eigen::Vector3d forward = AxisOf(flight.pose(), 2);
  EXPECT_NEAR(forward.dot(AxisOf(start, 0)), std::sin(0.3), 1e-12);  // towards the right
  EXPECT_NEAR(forward.dot(AxisOf(start, 2)), std::cos(0.3), 1e-12);
}

TEST(Flight, DragUpLooksUpWithinTheLimitAndTheHorizonStaysLevel) {
  const Rigid3d start = StartPose();
  Flight flight(start, Options());
  FlightInput input;
  input.drag_pixels = Eigen::Vector2d(20, -40);  // up and to the right
  flight.Advance(input, 0.1);
  EXPECT_NEAR(flight.pitch(), 0.4, 1e-12);
  const Eigen::Vector3d down = AxisOf(start, 1);
  EXPECT_NEAR(AxisOf(flight.pose(), 2).dot(-down), std::sin(0.4), 1e-12);  // looks up
  EXPECT_NEAR(AxisOf(flight.pose(), 0).dot(down), 0, 1e-12);               // no roll

  input.drag_pixels = Eigen::Vector2d(0, -1000);
  flight.Advance(input, 0.1);
  EXPECT_DOUBLE_EQ(flight.pitch(), Options().max_pitch_radians);
  input.drag_pixels = Eigen::Vector2d(0, 2000);
  flight.Advance(input, 0.1);
  EXPECT_DOUBLE_EQ(flight.pitch(), -Options().max_pitch_radians);
}

TEST(Flight, MovesAlongTheTurnedViewButUpAndDownAlongTheStartVertical) {
  const Rigid3d start = StartPose();
  Flight flight(start, Options());
  FlightInput look;
  look.drag_pixels = Eigen::Vector2d(50, -30);
  flight.Advance(look, 0.1);
  const Rigid3d turned = flight.pose();

  FlightInput forward;
  forward.forward = true;
  flight.Advance(forward, 0.5);
  EXPECT_THAT(CentreOf(flight.pose()), EigenNear(CentreOf(start) + 1.0 * AxisOf(turned, 2), 1e-12));
  FlightInput up;
  up.up = true;
  const Eigen::Vector3d before = CentreOf(flight.pose());
  flight.Advance(up, 0.5);
  EXPECT_THAT(CentreOf(flight.pose()), EigenNear(before - 1.0 * AxisOf(start, 1), 1e-12));
}

TEST(Flight, WheelScalesTheSpeedAndResetRestoresEverything) {
  const Rigid3d start = StartPose();
  Flight flight(start, Options());
  FlightInput input;
  input.wheel_notches = 2;
  input.forward = true;
  input.drag_pixels = Eigen::Vector2d(10, 10);
  flight.Advance(input, 1.0);
  EXPECT_DOUBLE_EQ(flight.speed(), 2.0 * 1.25 * 1.25);
  input.wheel_notches = -1;
  flight.Advance(input, 0);
  EXPECT_DOUBLE_EQ(flight.speed(), 2.0 * 1.25);

  flight.Reset();
  EXPECT_DOUBLE_EQ(flight.speed(), 2.0);
  EXPECT_EQ(flight.yaw(), 0);
  EXPECT_EQ(flight.pitch(), 0);
  EXPECT_THAT(CentreOf(flight.pose()), EigenNear(CentreOf(start), 1e-12));
  EXPECT_NEAR(flight.pose().rotation.angularDistance(start.rotation), 0, 1e-12);
}

SceneManifest CamerasAt(const std::vector<Eigen::Vector3d>& centres) {
  SceneManifest manifest;
  for (const Eigen::Vector3d& centre : centres) {
    ReferenceImage image;
    image.cam_from_world.translation = -centre;  // identity rotation
    manifest.images.push_back(image);
  }
  return manifest;
}

TEST(CameraSpacing, IsTheMedianNearestNeighbourDistance) {
  // Spacings 0.3, 0.3, 0.5 and a far camera: nearest distances 0.3 0.3 0.3 0.5 4.
  EXPECT_NEAR(
      CameraSpacing(CamerasAt({{0, 0, 0}, {0.3, 0, 0}, {0.6, 0, 0}, {1.1, 0, 0}, {5.1, 0, 0}})),
      0.3, 1e-12);
}

TEST(CameraSpacing, IsOneWithoutTwoDistinctCentres) {
  EXPECT_EQ(CameraSpacing(CamerasAt({})), 1);
  EXPECT_EQ(CameraSpacing(CamerasAt({{1, 2, 3}})), 1);
  EXPECT_EQ(CameraSpacing(CamerasAt({{1, 2, 3}, {1, 2, 3}})), 1);
}

// The pixel (continuous coordinates) where `cam_from_world` sees `point`.
Eigen::Vector2d PixelOf(const Intrinsics& intrinsics, const Rigid3d& cam_from_world,
                        const Eigen::Vector3d& point) {
  return (intrinsics.K() * (cam_from_world * point)).hnormalized();
}

constexpr Intrinsics kIntrinsics{200, 210, 160, 118, 320, 240};

TEST(ReprojectionHomography, IsTheIdentityAtTheFramesPose) {
  const Eigen::Matrix3d h = ReprojectionHomography(kIntrinsics, StartPose(), StartPose(), 3);
  EXPECT_THAT(h / h(2, 2), EigenNear(Eigen::Matrix3d::Identity(), 1e-12));
}

TEST(ReprojectionHomography, CarriesEveryPointExactlyForATurnInPlace) {
  const Rigid3d frame = StartPose();
  Flight flight(frame, Options());
  FlightInput turn;
  turn.drag_pixels = Eigen::Vector2d(12, -5);  // right and up
  flight.Advance(turn, 0);
  const Eigen::Matrix3d h = ReprojectionHomography(kIntrinsics, frame, flight.pose(), 3);
  // Points at any depth: a turn has no parallax.
  for (const Eigen::Vector3d& in_frame :
       {Eigen::Vector3d(0.2, -0.1, 1), Eigen::Vector3d(-1, 2, 9)}) {
    const Eigen::Vector3d point = frame.Inverse() * in_frame;
    const Eigen::Vector2d before = PixelOf(kIntrinsics, frame, point);
    EXPECT_THAT((h * before.homogeneous()).hnormalized(),
                EigenNear(PixelOf(kIntrinsics, flight.pose(), point), 1e-9));
  }
}

TEST(ReprojectionHomography, CarriesThePlaneAtTheDepthExactlyAfterAMove) {
  const Rigid3d frame = StartPose();
  Flight flight(frame, Options());
  FlightInput move;
  move.forward = move.right = true;
  move.drag_pixels = Eigen::Vector2d(-7, 3);
  flight.Advance(move, 0.25);
  const double depth = 4;
  const Eigen::Matrix3d h = ReprojectionHomography(kIntrinsics, frame, flight.pose(), depth);
  const Eigen::Vector3d on_plane = frame.Inverse() * Eigen::Vector3d(0.5, -0.3, depth);
  EXPECT_THAT((h * PixelOf(kIntrinsics, frame, on_plane).homogeneous()).hnormalized(),
              EigenNear(PixelOf(kIntrinsics, flight.pose(), on_plane), 1e-9));
  // Off the plane, the parallax the next frame corrects.
  const Eigen::Vector3d nearer = frame.Inverse() * Eigen::Vector3d(0.5, -0.3, depth / 2);
  EXPECT_GT(((h * PixelOf(kIntrinsics, frame, nearer).homogeneous()).hnormalized() -
             PixelOf(kIntrinsics, flight.pose(), nearer))
                .norm(),
            1);
}

}  // namespace
}  // namespace ibr
