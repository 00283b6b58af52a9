#include "viewer/flight.h"

#include <algorithm>

#include <Eigen/Geometry>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace ibr {

bool Flight::Key(int key) {
  if (key == kEscape) return false;
  const Eigen::Matrix3d world_from_cam = pose_.rotation.conjugate().toRotationMatrix();
  Eigen::Vector3d centre = -(pose_.rotation.conjugate() * pose_.translation);
  const Eigen::Vector3d right = world_from_cam.col(0), down = world_from_cam.col(1),
                        forward = world_from_cam.col(2);
  Eigen::Quaterniond rotation = pose_.rotation;
  switch (key) {
    case 'w':
      centre += step_ * forward;
      break;
    case 's':
      centre -= step_ * forward;
      break;
    case 'a':
      centre -= step_ * right;
      break;
    case 'd':
      centre += step_ * right;
      break;
    case 'q':
    case 'e': {
      const double angle = key == 'q' ? -kTurnRadians : kTurnRadians;
      rotation = pose_.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, down));
      break;
    }
    case '+':
      step_ *= 1.5;
      break;
    case '-':
      step_ /= 1.5;
      break;
    default:
      break;
  }
  pose_.rotation = rotation.normalized();
  pose_.translation = -(pose_.rotation * centre);
  return true;
}

cv::Mat WithOverlay(const ViewerFrame& frame) {
  cv::Mat shown = frame.bgr.clone();
  const std::string lines[] = {
      absl::StrFormat("%.1f ms (%.0f fps)  %s", frame.ms, 1000 / std::max(frame.ms, 1e-3),
                      frame.method.substr(0, 40)),
      absl::StrFormat("texture [%s] %s, mean rank %.2f",
                      absl::StrJoin(frame.texture, " ", absl::StreamFormatter()),
                      frame.ideal ? "ideal" : "NOT ideal", frame.mean_rank),
      absl::StrFormat("requests in flight: %d   wasd move, q/e turn, +/- speed, Esc quit",
                      frame.requests_in_flight)};
  for (int i = 0; i < 3; ++i) {
    cv::putText(shown, lines[i], {6, 16 + 16 * i}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
  }
  return shown;
}

bool FlightWindow::Poll() {
  const int key = cv::waitKey(1);
  if (cv::getWindowProperty(kTitle, cv::WND_PROP_VISIBLE) < 1) return false;
  return key < 0 || flight_.Key(key & 0xFF);
}

void FlightWindow::Show(const ViewerFrame& frame) { cv::imshow(kTitle, WithOverlay(frame)); }

}  // namespace ibr
