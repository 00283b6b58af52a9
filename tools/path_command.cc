// `ibr path`: a camera path generated over a scene's references, for
// `ibr render --path` and `ibr view --path`.
#include <iostream>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/camera_path.h"
#include "scene/scene.h"
#include "scene/walk.h"
#include "tools/commands.h"

namespace ibr {
namespace fs = std::filesystem;
namespace {

struct PathCommandOptions {
  fs::path scene;
  std::string kind = "interpolate";
  int frames = 120;
  uint64_t seed = 1;
  fs::path out;
};

absl::Status RunPath(const PathCommandOptions& o) {
  LoadSceneOptions load;
  load.verify_images = false;  // the poses alone
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(o.scene, load));
  absl::StatusOr<std::vector<Rigid3d>> poses = MakeWalk(scene.manifest, o.kind, o.frames, o.seed);
  if (!poses.ok()) {
    return Annotate(poses.status(), absl::StrFormat("--kind %s --frames %d", o.kind, o.frames));
  }
  IBR_RETURN_IF_ERROR(CreateDirectories(fs::absolute(o.out).parent_path()));
  IBR_RETURN_IF_ERROR(WriteCameraPath(o.out, *poses));
  std::cout << absl::StrFormat("wrote %d poses (%s over %d references) to %s\n", poses->size(),
                               o.kind, scene.manifest.images.size(), o.out.string());
  return absl::OkStatus();
}

}  // namespace

void AddPathCommand(CLI::App& app) {
  auto o = std::make_shared<PathCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "path",
      "Generate a camera path over a scene's references, for `ibr render --path` and\n"
      "`ibr view --path` (one `qw qx qy qz tx ty tz`, cam_from_world, per line). Kinds:\n"
      "  interpolate  a smooth spline through the references in capture (id) order\n"
      "  spiral       LLFF's forward-facing spiral: two turns around the mean pose, looking at\n"
      "               the focus depth LLFF derives from the near and far bounds\n"
      "  orbit        a circle around the point the references look at (nearest their optical\n"
      "               axes), at their mean height and distance, from the first reference\n"
      "  seed         the thesis's walk: straight from reference to reference in id order\n"
      "  walk         a random walk in the references' plane (--seed)");
  cmd->add_option("scene,--scene", o->scene, "Scene directory")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--kind", o->kind, absl::StrCat("Kind of path: ", kWalkKinds))
      ->check(CLI::IsMember({"interpolate", "spiral", "orbit", "seed", "walk"}))
      ->capture_default_str();
  cmd->add_option("--frames", o->frames, "Poses on the path")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Seed of the random walk")->capture_default_str();
  cmd->add_option("--out", o->out, "The camera path file to write")->required();
  cmd->callback([o] { Finish(RunPath(*o)); });
}

}  // namespace ibr
