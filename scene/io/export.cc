#include "scene/io/export.h"

#include <algorithm>
#include <bit>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/output_dir.h"
#include "common/status.h"
#include "scene/io/colmap.h"
#include "scene/io/depth_io.h"
#include "scene/io/export_sidecar.h"
#include "scene/io/llff.h"
#include "scene/io/nerf.h"
#include "scene/io/npy.h"
#include "scene/scene.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

// Copies an image file into `dir` under `name`.
absl::Status CopyImage(const fs::path& from, const fs::path& dir, const std::string& name) {
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(from));
  IBR_RETURN_IF_ERROR(CreateDirectories((dir / name).parent_path()));
  return WriteFileAtomic(dir / name, bytes);
}

// The depth maps the scene ships, in the two formats other tools read:
// COLMAP's dense depth maps (OUT/stereo/depth_maps/<name>.geometric.bin: the
// text header "width&height&1&", then float32 depth along the optical axis,
// little-endian, row by row; 0 where there is none) and nerfstudio's
// (OUT/<dir>/<stem>.png: 16-bit depth in millimetres of scene units, its
// default depth_unit_scale_factor 1e-3; 0 where there is none or the depth
// passes 65.535 units). Returns each image's nerfstudio file, by id.
absl::StatusOr<std::map<ImageId, std::string>> WriteNativeDepth(const Scene& scene,
                                                                const fs::path& out, bool colmap,
                                                                const std::string& png_dir) {
  std::map<ImageId, std::string> files;
  for (const ReferenceImage& image : scene.manifest.images) {
    if (!image.depth.has_value()) continue;
    IBR_ASSIGN_OR_RETURN(DepthMap map, LoadDepthMap(scene, image));
    if (colmap) {
      static_assert(std::endian::native == std::endian::little, "COLMAP's maps are little-endian");
      std::string bytes = absl::StrFormat("%d&%d&1&", map.depth.cols, map.depth.rows);
      for (int r = 0; r < map.depth.rows; ++r) {
        bytes.append(reinterpret_cast<const char*>(map.depth.ptr<float>(r)),
                     map.depth.cols * sizeof(float));
      }
      const fs::path path = out / "stereo" / "depth_maps" / (image.name + ".geometric.bin");
      IBR_RETURN_IF_ERROR(CreateDirectories(path.parent_path()));
      IBR_RETURN_IF_ERROR(WriteFileAtomic(path, bytes));
    } else {
      cv::Mat millimetres;
      map.depth.convertTo(millimetres, CV_16U, 1000.0);
      millimetres.setTo(0, map.depth * 1000.0 > 65535.0);
      std::vector<uchar> png;
      if (!cv::imencode(".png", millimetres, png)) {
        return absl::InternalError("cannot encode the depth of " + image.name);
      }
      const std::string file =
          (fs::path(png_dir) / fs::path(image.name).replace_extension(".png")).string();
      IBR_RETURN_IF_ERROR(CreateDirectories((out / file).parent_path()));
      IBR_RETURN_IF_ERROR(WriteFileAtomic(out / file, std::string(png.begin(), png.end())));
      files[image.id] = file;
    }
  }
  return files;
}

absl::Status WriteLlff(const Scene& scene, const fs::path& out, std::vector<ExportedFile>& files) {
  std::vector<const ReferenceImage*> images;
  for (const ReferenceImage& image : scene.manifest.images) images.push_back(&image);
  // LLFF's rows are in image name order.
  std::sort(images.begin(), images.end(),
            [](const ReferenceImage* a, const ReferenceImage* b) { return a->name < b->name; });
  NpyMatrix poses{images.size(), kLlffColumns, {}};
  for (const ReferenceImage* image : images) {
    const Camera camera = scene.manifest.CameraOf(*image);
    const Intrinsics& k = camera.intrinsics();
    if (k.fx != k.fy || k.cx != k.width / 2.0 || k.cy != k.height / 2.0 ||
        image->name.find('/') != std::string::npos) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "image %d '%s': LLFF holds one focal length, the principal point at the image centre "
          "and file names without folders (fx %g fy %g cx %g cy %g, %dx%d)",
          image->id.value(), image->name, k.fx, k.fy, k.cx, k.cy, k.width, k.height));
    }
    const auto row = LlffRowFromCamera(camera, image->depth_range);
    poses.values.insert(poses.values.end(), row.begin(), row.end());
    IBR_RETURN_IF_ERROR(
        CopyImage(scene.dir / kImagesDirName / image->name, out / kImagesDirName, image->name));
    files.push_back({(fs::path(kImagesDirName) / image->name).string(), image->id, ""});
  }
  return WriteNpyMatrix(out / "poses_bounds.npy", poses);
}

nlohmann::json NerfFrames(const std::vector<std::pair<std::string, Camera>>& cameras,
                          const std::string& split,
                          const std::vector<std::string>& depth_files = {}) {
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& [name, camera] : cameras) {
    const Eigen::Matrix4d m = NerfTransformFromCamera(camera);
    nlohmann::json matrix = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) matrix.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    const Intrinsics& k = camera.intrinsics();
    frames.push_back({{"file_path", absl::StrCat("./", split, "/", name)},
                      {"fl_x", k.fx},
                      {"fl_y", k.fy},
                      {"cx", k.cx},
                      {"cy", k.cy},
                      {"w", k.width},
                      {"h", k.height},
                      {"transform_matrix", matrix}});
    const size_t i = frames.size() - 1;
    if (i < depth_files.size() && !depth_files[i].empty()) {
      frames.back()["depth_file_path"] = "./" + depth_files[i];
    }
  }
  return frames;
}

absl::StatusOr<int> WriteNerf(const Scene& scene, const fs::path& out,
                              std::vector<ExportedFile>& files) {
  IBR_ASSIGN_OR_RETURN(const auto depth_files, WriteNativeDepth(scene, out, false, "depth"));
  std::vector<std::pair<std::string, Camera>> references;
  for (const ReferenceImage& image : scene.manifest.images) {
    references.emplace_back(image.name, scene.manifest.CameraOf(image));
    IBR_RETURN_IF_ERROR(
        CopyImage(scene.dir / kImagesDirName / image.name, out / "train", image.name));
    files.push_back({(fs::path("train") / image.name).string(), image.id, ""});
  }
  std::vector<std::pair<std::string, Camera>> targets;
  std::error_code ec;
  const fs::path targets_dir = scene.dir / "targets";
  if (fs::is_directory(targets_dir / "sparse", ec)) {
    IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(targets_dir / "sparse"));
    IBR_ASSIGN_OR_RETURN(targets, ColmapPinholeCameras(model));
    for (const auto& [name, camera] : targets) {
      IBR_RETURN_IF_ERROR(CopyImage(targets_dir / kImagesDirName / name, out / "test", name));
      files.push_back({(fs::path("test") / name).string(), ImageId(), name});
    }
  }
  std::vector<std::string> reference_depth;
  for (const ReferenceImage& image : scene.manifest.images) {
    const auto it = depth_files.find(image.id);
    reference_depth.push_back(it == depth_files.end() ? "" : it->second);
  }
  for (const auto& [split, cameras] :
       {std::pair{"train", &references}, std::pair{"test", &targets}}) {
    // near and far: the scene's depth range, which transforms files do not
    // otherwise carry (ImportNerf reads them back).
    const bool train = std::string(split) == "train";
    const nlohmann::json file = {
        {"near", scene.manifest.depth_range.near},
        {"far", scene.manifest.depth_range.far},
        {"frames",
         NerfFrames(*cameras, split, train ? reference_depth : std::vector<std::string>{})}};
    IBR_RETURN_IF_ERROR(
        WriteFileAtomic(out / absl::StrCat("transforms_", split, ".json"), file.dump(2)));
  }
  return static_cast<int>(targets.size());
}

}  // namespace

absl::StatusOr<ExportSummary> ExportScene(const ExportOptions& options) {
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(options.scene));
  if (IsWithin(options.out, options.scene) || IsWithin(options.scene, options.out)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--out ", options.out.string(), " is the scene ", options.scene.string(),
        ", lies inside it or holds it; an export is written beside the scene, never over it"));
  }
  IBR_ASSIGN_OR_RETURN(OutputDir staging,
                       OutputDir::Create(options.out, "scene export", options.force));
  ExportSummary summary;
  summary.references = static_cast<int>(scene.manifest.images.size());
  std::vector<ExportedFile> files;  // where each image went, for the sidecar
  switch (options.format) {
    case ExportFormat::kColmapText:
    case ExportFormat::kColmapBinary: {
      ColmapModel model = ColmapModelFromManifest(scene.manifest);
      IBR_RETURN_IF_ERROR(WriteColmapModel(staging.path() / "sparse" / "0", model,
                                           options.format == ExportFormat::kColmapText
                                               ? ColmapFormat::kText
                                               : ColmapFormat::kBinary));
      for (const ReferenceImage& image : scene.manifest.images) {
        IBR_RETURN_IF_ERROR(CopyImage(scene.dir / kImagesDirName / image.name,
                                      staging.path() / kImagesDirName, image.name));
        files.push_back({(fs::path(kImagesDirName) / image.name).string(), image.id, ""});
      }
      IBR_RETURN_IF_ERROR(WriteNativeDepth(scene, staging.path(), true, "").status());
      break;
    }
    case ExportFormat::kLlff:
      IBR_RETURN_IF_ERROR(WriteLlff(scene, staging.path(), files));
      break;
    case ExportFormat::kNerf: {
      IBR_ASSIGN_OR_RETURN(summary.targets, WriteNerf(scene, staging.path(), files));
      break;
    }
  }
  // A NeRF export holds its targets as the test split; the other formats'
  // are the sidecar's.
  const bool nerf = options.format == ExportFormat::kNerf;
  IBR_RETURN_IF_ERROR(WriteExportSidecar(scene, files, !nerf, staging.path()));
  if (!nerf && fs::is_directory(scene.dir / "targets" / "sparse")) {
    IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(scene.dir / "targets" / "sparse"));
    summary.targets = static_cast<int>(model.images.size());
  }
  IBR_RETURN_IF_ERROR(staging.Commit());
  return summary;
}

}  // namespace ibr
