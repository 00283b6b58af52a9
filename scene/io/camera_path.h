#ifndef IBR_SCENE_IO_CAMERA_PATH_H_
#define IBR_SCENE_IO_CAMERA_PATH_H_

#include <filesystem>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "scene/camera.h"

namespace ibr {

// Camera paths. The text format: one pose per line, `qw qx qy qz tx ty tz`
// (cam_from_world, as in COLMAP's images.txt: x_cam = R(q) x_world + t);
// blank lines and lines starting with '#' are skipped. A directory, or a file
// named images.txt, is read as a COLMAP text model (its poses in id order).
absl::StatusOr<std::vector<Rigid3d>> ReadCameraPath(const std::filesystem::path& path);
absl::Status WriteCameraPath(const std::filesystem::path& path, const std::vector<Rigid3d>& poses);

}  // namespace ibr

#endif  // IBR_SCENE_IO_CAMERA_PATH_H_
