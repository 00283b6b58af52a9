#ifndef IBR_TESTS_FUZZ_FUZZ_SUPPORT_H_
#define IBR_TESTS_FUZZ_FUZZ_SUPPORT_H_

// What the fuzz targets (tests/fuzz/*_fuzz.cc, `make fuzz`) share: how one
// input carries several files, the tiny scene they are seeded with, and a
// scratch directory.

#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/string_view.h"
#include "scene/manifest.h"

namespace ibr::fuzz {

// Separates the files of one input (a COLMAP model's cameras, images and
// points3D): a line a mutator can insert or drop like any other.
inline constexpr absl::string_view kPartSeparator = "\n@@ibr-fuzz@@\n";

// The input's first `count` parts; missing ones are empty.
std::vector<std::string> SplitParts(absl::string_view data, int count);
std::string JoinParts(const std::vector<std::string>& parts);

// A scene of `images` 32x24 PNG references written into `dir` (images/ and
// scene.json), the one the targets and their seeds work on. Returns its manifest.
SceneManifest WriteTinyScene(const std::filesystem::path& dir, int images);

// Writes `data` to `path` in place (a scratch file: no atomic rename needed).
void PutFile(const std::filesystem::path& path, absl::string_view data);

// A fresh directory of this process under /dev/shm (or the temp dir), created once.
const std::filesystem::path& ScratchDir();

// The colmap_text and colmap_binary targets: the input's three parts written
// as `names` (cameras, images, points3D; an empty points3D part: no such file,
// it is optional) into `subdir` of the scratch directory, read with
// ReadColmapModel and on to the pinhole cameras an import makes of it.
void FuzzColmapModel(absl::string_view data, const char* subdir, const char* const names[3]);

// In a request, this scene_id stands for the scene the target serves (its id
// is a hash the seeds cannot know ahead), so that mutations reach past the
// id check.
inline constexpr absl::string_view kServedScene = ".";

}  // namespace ibr::fuzz

#endif  // IBR_TESTS_FUZZ_FUZZ_SUPPORT_H_
