#include "scene/io/dataset.h"

#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/status.h"
#include "scene/image_header.h"
#include "scene/io/colmap.h"
#include "scene/io/export_sidecar.h"
#include "scene/scene.h"

namespace ibr {
namespace fs = std::filesystem;

absl::Status CheckInsideDataset(const fs::path& file, const fs::path& root) {
  if (IsWithin(file, root)) return absl::OkStatus();
  std::error_code ec;
  const fs::path real = fs::weakly_canonical(file, ec);
  return absl::InvalidArgumentError(absl::StrCat(
      file.string(), " leads to ", (ec ? file : real).string(), ", outside the dataset's folder ",
      root.string(), ": refused (a dataset's images must lie inside it; copy the file in)"));
}

absl::StatusOr<DetectedDataset> DetectDataset(const fs::path& source) {
  std::error_code ec;
  if (!fs::is_directory(source, ec)) {
    return absl::NotFoundError(source.string() + ": not a directory");
  }
  if (fs::is_regular_file(source / "poses_bounds.npy", ec)) {
    return DetectedDataset{DatasetFormat::kLlff, source / "poses_bounds.npy"};
  }
  for (const char* name : {"transforms.json", "transforms_train.json"}) {
    if (fs::is_regular_file(source / name, ec)) {
      return DetectedDataset{DatasetFormat::kNerf, source / name};
    }
  }
  absl::StatusOr<ColmapWorkspace> colmap = FindColmapWorkspace(source);
  if (colmap.ok()) return DetectedDataset{DatasetFormat::kColmap, colmap->model_dir};
  return absl::NotFoundError(
      absl::StrCat(source.string(),
                   ": no dataset found: looked for poses_bounds.npy (LLFF), transforms.json or "
                   "transforms_train.json (NeRF), and a COLMAP model: ",
                   colmap.status().message()));
}

namespace {

// The camera of `view` in `manifest`: the one it names, or the one with its
// intrinsics (added when there is none yet).
absl::StatusOr<CameraId> CameraOf(const DatasetView& view, SceneManifest& manifest) {
  if (view.camera_id.IsValid()) {
    if (manifest.FindCamera(view.camera_id) == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat(view.label, ": camera ",
                                                     view.camera_id.value(),
                                                     " is not one of DatasetSceneOptions.cameras"));
    }
    return view.camera_id;
  }
  CameraId camera_id;
  for (const SceneCamera& camera : manifest.cameras) {
    if (camera.intrinsics == view.intrinsics) camera_id = camera.id;
  }
  if (!camera_id.IsValid()) {
    camera_id = CameraId(static_cast<uint32_t>(manifest.cameras.size() + 1));
    manifest.cameras.push_back({camera_id, view.intrinsics});
  }
  return camera_id;
}

struct EncodedImage {
  std::string bytes;
  ImageEncoding encoding;
};

// The encoded image of `view`, checked against its intrinsics.
absl::StatusOr<EncodedImage> LoadView(const DatasetView& view) {
  absl::StatusOr<std::string> bytes;
  if (view.load) {
    bytes = view.load();
    if (!bytes.ok()) return bytes.status();
  } else {
    bytes = view.bytes.empty() ? ReadFile(view.source) : absl::StatusOr<std::string>(view.bytes);
    if (!bytes.ok()) return Annotate(bytes.status(), view.label);
  }
  absl::StatusOr<ImageHeader> header = ReadImageHeader(*bytes);
  if (!header.ok()) return Annotate(header.status(), view.label + ": " + view.source.string());
  if (header->width != view.intrinsics.width || header->height != view.intrinsics.height) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %s is %dx%d pixels, expected %dx%d", view.label, view.source.string(), header->width,
        header->height, view.intrinsics.width, view.intrinsics.height));
  }
  return EncodedImage{*std::move(bytes), header->encoding};
}

}  // namespace

absl::StatusOr<DatasetSceneSummary> WriteDatasetScene(const std::vector<DatasetView>& found,
                                                      const DatasetSceneOptions& given) {
  std::vector<DatasetView> views = found;
  DatasetSceneOptions options = given;
  bool restored = false;
  if (!options.dataset_root.empty()) {
    IBR_ASSIGN_OR_RETURN(restored, ApplyExportSidecar(options.dataset_root, views, options));
  }
  for (const DatasetView& view : views) {
    if (!view.target && !view.missing_depth_range.empty()) {
      return absl::InvalidArgumentError(view.missing_depth_range);
    }
  }
  // Every name becomes a path under the output: all are checked before
  // anything is written, so a bad one leaves nothing behind.
  for (const DatasetView& view : views) {
    if (absl::Status s = ValidateImageName(view.name); !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(view.label, ": image name '", view.name, "': ", s.message()));
    }
  }
  IBR_ASSIGN_OR_RETURN(StagingDir staging, StagingDir::Create(options.out));
  SceneManifest manifest;
  manifest.name = options.scene_name.empty()
                      ? fs::absolute(options.out).lexically_normal().filename().string()
                      : options.scene_name;
  manifest.cameras = options.cameras;
  SceneManifest targets;
  DatasetSceneSummary summary;
  summary.restored = restored;
  for (size_t i = 0; i < views.size(); ++i) {
    const DatasetView& view = views[i];
    ReferenceImage image;
    image.id = view.id.IsValid() ? view.id : ImageId(static_cast<uint32_t>(i + 1));
    image.name = view.name;
    IBR_ASSIGN_OR_RETURN(image.camera_id, CameraOf(view, manifest));
    image.cam_from_world = view.cam_from_world;
    image.depth_range = view.depth_range;
    IBR_ASSIGN_OR_RETURN(const EncodedImage encoded, LoadView(view));
    image.encoding = encoded.encoding;
    image.byte_size = encoded.bytes.size();
    image.sha256 = Sha256Hex(encoded.bytes);
    const fs::path dir =
        view.target ? staging.path() / "targets" / kImagesDirName : staging.path() / kImagesDirName;
    IBR_RETURN_IF_ERROR(CreateDirectories((dir / image.name).parent_path()));
    IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / image.name, encoded.bytes));
    if (!view.target && !view.mask.empty()) {
      const fs::path mask_path = staging.path() / kMasksDirName / MaskName(image.id);
      IBR_RETURN_IF_ERROR(CreateDirectories(mask_path.parent_path()));
      IBR_RETURN_IF_ERROR(WriteFileAtomic(mask_path, view.mask));
      image.mask = MaskFile{view.mask.size(), Sha256Hex(view.mask)};
    }
    if (!view.target && !view.depth.empty()) {
      const fs::path depth_path = staging.path() / kDepthDirName / DepthMapName(image.id);
      IBR_RETURN_IF_ERROR(CreateDirectories(depth_path.parent_path()));
      IBR_RETURN_IF_ERROR(WriteFileAtomic(depth_path, view.depth));
      image.depth = view.depth_entry;
      image.depth->byte_size = view.depth.size();
      image.depth->sha256 = Sha256Hex(view.depth);
    }
    if (view.target && !options.targets_depth.empty()) {
      const fs::path truth = fs::path(image.name).replace_extension(".pfm");
      std::error_code ec;
      if (fs::is_regular_file(options.targets_depth / truth, ec)) {
        IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(options.targets_depth / truth));
        const fs::path to = staging.path() / "targets" / "depth" / truth;
        IBR_RETURN_IF_ERROR(CreateDirectories(to.parent_path()));
        IBR_RETURN_IF_ERROR(WriteFileAtomic(to, bytes));
      }
    }
    (view.target ? targets : manifest).images.push_back(std::move(image));
    ++(view.target ? summary.targets : summary.references);
  }
  if (manifest.images.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "all %d views are targets: a scene needs at least one reference", views.size()));
  }
  UpdateSceneDepthRange(manifest);
  IBR_RETURN_IF_ERROR(WriteManifest(staging.path(), manifest));
  if (!targets.images.empty()) {
    targets.cameras = manifest.cameras;
    IBR_RETURN_IF_ERROR(
        WriteColmapModel(staging.path() / "targets" / "sparse", ColmapModelFromManifest(targets)));
  }
  IBR_RETURN_IF_ERROR(staging.Commit(options.force));
  return summary;
}

}  // namespace ibr
