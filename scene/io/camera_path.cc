#include "scene/io/camera_path.h"

#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/colmap.h"

namespace ibr {
namespace fs = std::filesystem;

absl::StatusOr<std::vector<Rigid3d>> ReadCameraPath(const fs::path& path) {
  std::vector<Rigid3d> poses;
  if (fs::is_directory(path) || path.filename() == "images.txt") {
    const fs::path dir = fs::is_directory(path) ? path : path.parent_path();
    IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(dir));
    for (const ColmapImage& image : model.images) poses.push_back(image.cam_from_world);
  } else {
    IBR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
    int line_number = 0;
    for (absl::string_view line : absl::StrSplit(text, '\n')) {
      ++line_number;
      line = absl::StripAsciiWhitespace(line);
      if (line.empty() || line[0] == '#') continue;
      std::vector<absl::string_view> fields =
          absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
      double v[7];
      if (fields.size() != 7) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s:%d: expected 7 numbers (qw qx qy qz tx ty tz), got %d fields",
                            path.string(), line_number, fields.size()));
      }
      for (int i = 0; i < 7; ++i) {
        if (!absl::SimpleAtod(fields[i], &v[i]) || !std::isfinite(v[i])) {
          return absl::InvalidArgumentError(
              absl::StrFormat("%s:%d: field %d is not a finite number: '%s'", path.string(),
                              line_number, i + 1, fields[i]));
        }
      }
      const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
      if (std::abs(q.norm() - 1) > 1e-3) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s:%d: the quaternion's norm is %g, not 1", path.string(), line_number, q.norm()));
      }
      Rigid3d pose;
      pose.rotation = q.normalized();
      pose.translation = Eigen::Vector3d(v[4], v[5], v[6]);
      poses.push_back(pose);
    }
  }
  if (poses.empty()) return absl::InvalidArgumentError(path.string() + ": no pose in the path");
  return poses;
}

absl::Status WriteCameraPath(const fs::path& path, const std::vector<Rigid3d>& poses) {
  std::string text =
      "# ibr camera path: qw qx qy qz tx ty tz (cam_from_world), one pose per line\n";
  for (const Rigid3d& p : poses) {
    const Eigen::Quaterniond& q = p.rotation;
    absl::StrAppendFormat(&text, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", q.w(), q.x(), q.y(),
                          q.z(), p.translation.x(), p.translation.y(), p.translation.z());
  }
  return WriteFileAtomic(path, text);
}
}  // namespace ibr
