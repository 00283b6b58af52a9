#include "scene/io/export_sidecar.h"

#include <algorithm>
#include <map>
#include <set>
#include <utility>

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/status.h"
#include "scene/io/colmap.h"

namespace ibr {
namespace fs = std::filesystem;
namespace {

constexpr char kFilesName[] = "files.json";
constexpr double kSamePose = 1e-9;  // radians, and scene units per unit of distance

absl::Status CopyFile(const fs::path& from, const fs::path& to) {
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(from));
  IBR_RETURN_IF_ERROR(CreateDirectories(to.parent_path()));
  return WriteFileAtomic(to, bytes);
}

absl::StatusOr<std::vector<ExportedFile>> ReadFiles(const fs::path& path) {
  IBR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  std::vector<ExportedFile> files;
  try {
    const nlohmann::json parsed = nlohmann::json::parse(text);
    for (const nlohmann::json& entry : parsed.at("files")) {
      ExportedFile file;
      file.file = entry.at("file").get<std::string>();
      if (entry.contains("id")) file.id = ImageId(entry.at("id").get<uint32_t>());
      if (entry.contains("target")) file.name = entry.at("target").get<std::string>();
      files.push_back(std::move(file));
    }
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(path.string(), ": ", e.what()));
  }
  return files;
}

bool Close(double a, double b) { return std::abs(a - b) <= kSamePose * std::max(1.0, std::abs(b)); }

bool SameIntrinsics(const Intrinsics& a, const Intrinsics& b) {
  return a.width == b.width && a.height == b.height && Close(a.fx, b.fx) && Close(a.fy, b.fy) &&
         Close(a.cx, b.cx) && Close(a.cy, b.cy);
}

bool SamePose(const Rigid3d& a, const Rigid3d& b) {
  const Eigen::Vector3d ca = a.Inverse().translation, cb = b.Inverse().translation;
  return a.rotation.angularDistance(b.rotation) <= kSamePose &&
         (ca - cb).norm() <= kSamePose * (1 + cb.norm());
}

}  // namespace

absl::Status WriteExportSidecar(const Scene& scene, std::vector<ExportedFile> files,
                                bool copy_target_images, const fs::path& out) {
  const fs::path dir = out / kExportSidecarDir;
  IBR_RETURN_IF_ERROR(CreateDirectories(dir));
  IBR_RETURN_IF_ERROR(WriteManifest(dir, scene.manifest));
  for (const ReferenceImage& image : scene.manifest.images) {
    if (image.depth.has_value()) {
      IBR_RETURN_IF_ERROR(
          CopyFile(scene.DepthPath(image), dir / kDepthDirName / DepthMapName(image.id)));
    }
    if (image.mask.has_value()) {
      IBR_RETURN_IF_ERROR(
          CopyFile(scene.MaskPath(image), dir / kMasksDirName / MaskName(image.id)));
    }
  }
  const fs::path targets = scene.dir / "targets";
  std::error_code ec;
  if (fs::is_directory(targets / "sparse", ec)) {
    IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(targets / "sparse"));
    IBR_RETURN_IF_ERROR(WriteColmapModel(dir / "targets" / "sparse", model, ColmapFormat::kText));
    for (const ColmapImage& image : model.images) {
      const fs::path truth = fs::path(image.name).replace_extension(".pfm");
      if (fs::is_regular_file(targets / "depth" / truth, ec)) {
        IBR_RETURN_IF_ERROR(CopyFile(targets / "depth" / truth, dir / "targets" / "depth" / truth));
      }
      if (copy_target_images) {
        const std::string file =
            (fs::path(kExportSidecarDir) / "targets" / kImagesDirName / image.name).string();
        IBR_RETURN_IF_ERROR(CopyFile(targets / kImagesDirName / image.name, out / file));
        files.push_back({file, ImageId(), image.name});
      }
    }
  }
  nlohmann::json list = nlohmann::json::array();
  for (const ExportedFile& file : files) {
    nlohmann::json entry = {{"file", file.file}};
    if (file.id.IsValid()) entry["id"] = file.id.value();
    if (!file.name.empty()) entry["target"] = file.name;
    list.push_back(entry);
  }
  return WriteFileAtomic(dir / kFilesName, nlohmann::json{{"files", list}}.dump(1));
}

bool HasExportSidecar(const fs::path& root) {
  std::error_code ec;
  return fs::is_regular_file(root / kExportSidecarDir / kManifestFileName, ec) &&
         fs::is_regular_file(root / kExportSidecarDir / kFilesName, ec);
}

absl::StatusOr<bool> ApplyExportSidecar(const fs::path& root, std::vector<DatasetView>& views,
                                        DatasetSceneOptions& options) {
  if (!HasExportSidecar(root)) return false;
  const fs::path dir = root / kExportSidecarDir;
  const fs::path manifest_path = dir / kManifestFileName;
  IBR_ASSIGN_OR_RETURN(std::string json, ReadFile(manifest_path));
  IBR_ASSIGN_OR_RETURN(const SceneManifest manifest,
                       ManifestFromJson(json, manifest_path.string()));
  IBR_ASSIGN_OR_RETURN(const std::vector<ExportedFile> files, ReadFiles(dir / kFilesName));
  // The targets' cameras and ids, by name, in their model's order.
  std::map<std::string, std::pair<Camera, ImageId>> target_cameras;
  std::vector<std::string> target_order;
  std::error_code ec;
  if (fs::is_directory(dir / "targets" / "sparse", ec)) {
    IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(dir / "targets" / "sparse"));
    IBR_ASSIGN_OR_RETURN(auto cameras, ColmapPinholeCameras(model));
    for (size_t i = 0; i < cameras.size(); ++i) {
      target_order.push_back(cameras[i].first);
      target_cameras.emplace(cameras[i].first, std::pair{cameras[i].second, model.images[i].id});
    }
  }
  const auto ignored = [&](const std::string& why) {
    LOG(WARNING) << dir.string() << " is not used (" << why
                 << "): the dataset is imported from its format alone";
    return false;
  };
  // By the file's path, absolute and normal: importers name sources their own way.
  const auto key = [](const fs::path& path) {
    std::error_code error;
    const fs::path canonical = fs::weakly_canonical(path, error);
    return error ? fs::absolute(path).lexically_normal() : canonical;
  };
  std::map<fs::path, const ExportedFile*> by_file;
  for (const ExportedFile& file : files) by_file[key(root / file.file)] = &file;
  std::vector<DatasetView> references, targets;
  std::set<const ExportedFile*> found;
  for (DatasetView view : views) {
    const auto it = by_file.find(key(view.source));
    if (it == by_file.end()) return ignored(view.source.string() + " is not one the export wrote");
    const ExportedFile& file = *it->second;
    found.insert(&file);
    if (!file.name.empty()) {
      const auto camera = target_cameras.find(file.name);
      if (camera == target_cameras.end()) return ignored("no pose for target " + file.name);
      view.name = file.name;
      view.id = camera->second.second;
      view.camera_id = CameraId();
      view.intrinsics = camera->second.first.intrinsics();
      view.cam_from_world = camera->second.first.cam_from_world();
      view.target = true;
      view.mask.clear();
      targets.push_back(std::move(view));
      continue;
    }
    const ReferenceImage* image = manifest.FindImage(file.id);
    if (image == nullptr) return ignored(absl::StrCat("no image ", file.id.value(), " in it"));
    const Camera camera = manifest.CameraOf(*image);
    if (!SameIntrinsics(view.intrinsics, camera.intrinsics()) ||
        !SamePose(view.cam_from_world, camera.cam_from_world())) {
      return ignored(view.label + " has another camera now");
    }
    absl::StatusOr<std::string> bytes = ReadFile(view.source);
    if (!bytes.ok() || Sha256Hex(*bytes) != image->sha256) {
      return ignored(view.source.string() + " has other bytes now");
    }
    view.id = image->id;
    view.camera_id = image->camera_id;
    view.name = image->name;
    view.intrinsics = camera.intrinsics();
    view.cam_from_world = image->cam_from_world;
    view.depth_range = image->depth_range;
    view.missing_depth_range.clear();
    view.target = false;
    view.mask.clear();
    view.depth.clear();
    if (image->mask.has_value()) {
      absl::StatusOr<std::string> mask = ReadFile(dir / kMasksDirName / MaskName(image->id));
      if (!mask.ok() || Sha256Hex(*mask) != image->mask->sha256) {
        return ignored(absl::StrCat("the mask of ", image->name, " is missing or changed"));
      }
      view.mask = *std::move(mask);
    }
    if (image->depth.has_value()) {
      absl::StatusOr<std::string> depth = ReadFile(dir / kDepthDirName / DepthMapName(image->id));
      if (!depth.ok() || Sha256Hex(*depth) != image->depth->sha256) {
        return ignored(absl::StrCat("the depth map of ", image->name, " is missing or changed"));
      }
      view.depth = *std::move(depth);
      view.depth_entry = *image->depth;
    }
    references.push_back(std::move(view));
  }
  for (const ExportedFile& file : files) {
    if (found.contains(&file)) continue;
    // The targets of a format without a test split are the sidecar's own.
    if (file.name.empty() || !target_cameras.contains(file.name) ||
        fs::path(file.file).begin()->string() != kExportSidecarDir) {
      return ignored(file.file + " was not imported");
    }
    const auto& [camera, id] = target_cameras.at(file.name);
    DatasetView view;
    view.name = file.name;
    view.id = id;
    view.source = root / file.file;
    view.label = view.source.string();
    view.intrinsics = camera.intrinsics();
    view.cam_from_world = camera.cam_from_world();
    view.target = true;
    targets.push_back(std::move(view));
  }
  if (references.size() != manifest.images.size()) {
    return ignored(absl::StrFormat("%d of its %d references were imported", references.size(),
                                   manifest.images.size()));
  }
  std::sort(references.begin(), references.end(),
            [](const DatasetView& a, const DatasetView& b) { return a.id < b.id; });
  const auto position = [&](const DatasetView& view) {
    return std::find(target_order.begin(), target_order.end(), view.name) - target_order.begin();
  };
  std::sort(targets.begin(), targets.end(),
            [&](const DatasetView& a, const DatasetView& b) { return position(a) < position(b); });
  views = std::move(references);
  for (DatasetView& target : targets) views.push_back(std::move(target));
  options.cameras = manifest.cameras;
  if (options.scene_name.empty()) options.scene_name = manifest.name;
  if (fs::is_directory(dir / "targets" / "depth", ec))
    options.targets_depth = dir / "targets" / "depth";
  return true;
}

}  // namespace ibr
