// Path escapes: a COLMAP model whose image NAME is `../../../x/payload.sh`
// (to write a file outside --out) or an absolute path (to rewrite that file
// in place), given to `ibr scene import-colmap`, and manifest and dataset
// names that escape, given to the writers and `ibr scene shard`. What must
// hold: every name from a model or a manifest is checked before anything is
// read or written; the error names the file, the record and the field; and
// nothing is written, inside --out or outside.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "scene/io/colmap.h"
#include "scene/io/dataset.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::ReplaceInFile;
using ::ibr::testing::RunCommand;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;
using ::testing::HasSubstr;

// Every path under `dir`, for "nothing else was written".
std::vector<std::string> Tree(const fs::path& dir) {
  std::vector<std::string> paths;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    paths.push_back(fs::relative(entry.path(), dir).string());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

class PathEscapeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // work/a/b/c/{images,model}: `../../../x` from work/a/b/c/out/images is work/a/x.
    root_ = dir_.path() / "a" / "b" / "c";
    manifest_ = WriteTinyScene(root_ / "scene", 3);
    model_ = ColmapModelFromManifest(manifest_);
    ASSERT_TRUE(WriteFileAtomic(dir_.path() / "victim.sh", "keep\n").ok());
  }

  // Imports the model with image 2's NAME replaced.
  absl::Status ImportWithName(const std::string& name) {
    ColmapModel model = model_;
    model.images[1].name = name;
    EXPECT_TRUE(WriteColmapModel(root_ / "model", model).ok());
    ImportColmapOptions options;
    options.model_dir = root_ / "model";
    options.images_dir = root_ / "scene" / kImagesDirName;
    options.out = root_ / "out";
    options.fallback_depth_range = DepthRange{0.5, 10};
    return ImportColmap(options).status();
  }

  TempDir dir_;
  fs::path root_;
  SceneManifest manifest_;
  ColmapModel model_;
};

TEST_F(PathEscapeTest, ARelativeEscapeIsRefusedNamingFileRecordAndField) {
  const std::vector<std::string> before = Tree(dir_.path());
  const absl::Status status = ImportWithName("../../../x/payload.sh");
  EXPECT_THAT(status, StatusIs(absl::StatusCode::kInvalidArgument,
                               "images.txt: image 2: NAME "
                               "'../../../x/payload.sh'"));
  EXPECT_FALSE(fs::exists(dir_.path() / "a" / "x"));
  EXPECT_FALSE(fs::exists(root_ / "out"));
  std::vector<std::string> after = Tree(dir_.path());
  std::erase_if(after, [](const std::string& p) { return p.find("model") != std::string::npos; });
  std::vector<std::string> expected = before;
  std::erase_if(expected,
                [](const std::string& p) { return p.find("model") != std::string::npos; });
  EXPECT_EQ(after, expected);  // no staging directory, no payload
}

TEST_F(PathEscapeTest, AnAbsoluteNameIsRefusedAndItsFileLeftAlone) {
  const fs::path victim = dir_.path() / "victim.sh";
  EXPECT_THAT(ImportWithName(victim.string()),
              StatusIs(absl::StatusCode::kInvalidArgument, "NAME '" + victim.string() + "'"));
  EXPECT_EQ(*ReadFile(victim), "keep\n");
  EXPECT_FALSE(fs::exists(root_ / "out"));
}

TEST_F(PathEscapeTest, TheHonestModelStillImports) {
  ASSERT_TRUE(ImportWithName(manifest_.images[1].name).ok());
  absl::StatusOr<Scene> scene = LoadScene(root_ / "out");
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->present.size(), 3u);
}

TEST_F(PathEscapeTest, TheCommandLineSaysTheSame) {
  ColmapModel model = model_;
  model.images[0].name = "../../../x/payload.sh";
  ASSERT_TRUE(WriteColmapModel(root_ / "model", model).ok());
  const auto result = RunCommand(
      IbrBinary() + " scene import-colmap --model " + (root_ / "model").string() + " --images " +
      (root_ / "scene" / kImagesDirName).string() + " --out " + (root_ / "out").string());
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("image 1: NAME '../../../x/payload.sh'"));
  EXPECT_FALSE(fs::exists(dir_.path() / "a" / "x"));
  EXPECT_FALSE(fs::exists(root_ / "out"));
}

// LLFF and NeRF views go through WriteDatasetScene: same rule, same order.
TEST_F(PathEscapeTest, DatasetViewNamesAreCheckedBeforeAnyWrite) {
  std::vector<DatasetView> views(1);
  views[0].name = "../escape.png";
  views[0].label = "transforms.json: frames[0]";
  views[0].source = root_ / "scene" / kImagesDirName / manifest_.images[0].name;
  views[0].intrinsics = manifest_.cameras[0].intrinsics;
  views[0].cam_from_world = manifest_.images[0].cam_from_world;
  views[0].depth_range = manifest_.images[0].depth_range;
  EXPECT_THAT(WriteDatasetScene(views, {root_ / "out", "", false}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "transforms.json: frames[0]: image name '../escape.png'"));
  EXPECT_FALSE(fs::exists(root_ / "out"));
  EXPECT_FALSE(fs::exists(root_ / "escape.png"));
}

// A dataset whose image is a symbolic link out of it (at the user's file) is
// refused in every format, naming the link and where it leads, before
// anything is written; the same dataset without the link imports.
TEST_F(PathEscapeTest, AnImageLinkedOutOfTheDatasetIsRefusedInEveryFormat) {
  const fs::path victim = dir_.path() / "victim.sh";
  for (const auto& [format, images] : std::vector<std::pair<std::string, std::string>>{
           {"llff", "images"}, {"nerf", "train"}, {"colmap-text", "images"}}) {
    const fs::path dataset = dir_.path() / format, out = dir_.path() / (format + "-scene");
    const auto exported = RunCommand(absl::StrCat(IbrBinary(), " scene export ",
                                                  (root_ / "scene").string(), " --format ", format,
                                                  " --out ", dataset.string()));
    ASSERT_EQ(exported.exit_code, 0) << exported.output;
    const std::string depth_range = format == "llff" ? "" : " --depth-range 0.5,10";
    const std::string import = absl::StrCat(IbrBinary(), " scene import ", dataset.string(),
                                            depth_range, " --out ", out.string());
    fs::path first;
    for (const auto& entry : fs::directory_iterator(dataset / images)) {
      if (first.empty() || entry.path() < first) first = entry.path();
    }
    ASSERT_FALSE(first.empty()) << format;
    const fs::path kept = dir_.path() / (format + "-kept.png");
    fs::rename(first, kept);
    fs::create_symlink(victim, first);
    const auto refused = RunCommand(import);
    EXPECT_NE(refused.exit_code, 0) << format;
    EXPECT_THAT(refused.output, HasSubstr(first.string() + " leads to " + victim.string()))
        << format;
    EXPECT_THAT(refused.output, HasSubstr("outside the dataset's folder")) << format;
    EXPECT_FALSE(fs::exists(out)) << format;
    EXPECT_EQ(*ReadFile(victim), "keep\n");
    fs::remove(first);
    fs::rename(kept, first);
    const auto honest = RunCommand(import);
    EXPECT_EQ(honest.exit_code, 0) << format << ": " << honest.output;
  }
}

// An export never replaces its own scene, a folder holding it or one inside
// it, nor the working directory (`--out .`), even with --force.
TEST_F(PathEscapeTest, AnExportOverItsSceneOrTheWorkingDirectoryIsRefused) {
  const fs::path scene = root_ / "scene";
  const std::vector<std::string> before = Tree(dir_.path());
  for (const fs::path& out : {scene, scene / "images" / "x", root_}) {
    const auto result = RunCommand(absl::StrCat(IbrBinary(), " scene export ", scene.string(),
                                                " --format llff --force --out ", out.string()));
    EXPECT_NE(result.exit_code, 0) << out;
    EXPECT_THAT(result.output, HasSubstr("never over it")) << out;
  }
  const fs::path elsewhere = dir_.path() / "elsewhere";
  fs::create_directories(elsewhere);
  const auto here = RunCommand(absl::StrCat("cd ", elsewhere.string(), " && ", IbrBinary(),
                                            " scene export ", scene.string(),
                                            " --format llff --force --out ."));
  EXPECT_NE(here.exit_code, 0);
  EXPECT_THAT(here.output, HasSubstr("holds the working directory"));
  fs::remove(elsewhere);
  EXPECT_EQ(Tree(dir_.path()), before);
  // A folder of the user's is replaced only with --force.
  const fs::path mine = dir_.path() / "mine";
  fs::create_directories(mine);
  ASSERT_TRUE(WriteFileAtomic(mine / "notes.txt", "keep\n").ok());
  const std::string export_to_mine = absl::StrCat(IbrBinary(), " scene export ", scene.string(),
                                                  " --format llff --out ", mine.string());
  EXPECT_NE(RunCommand(export_to_mine).exit_code, 0);
  EXPECT_EQ(*ReadFile(mine / "notes.txt"), "keep\n");
  EXPECT_EQ(RunCommand(export_to_mine + " --force").exit_code, 0);
  EXPECT_TRUE(fs::exists(mine / "poses_bounds.npy"));
  // Its own previous export is replaced without it.
  EXPECT_EQ(RunCommand(export_to_mine).exit_code, 0);
}

// A manifest is checked when it is read: a scene whose scene.json names
// `../x` is refused by every command before it writes.
TEST_F(PathEscapeTest, AManifestNameThatEscapesIsRefusedBeforeAShardIsWritten) {
  ReplaceInFile(root_ / "scene" / kManifestFileName, "\"" + manifest_.images[0].name + "\"",
                "\"../../x.png\"");
  const auto result = RunCommand(IbrBinary() + " scene shard " + (root_ / "scene").string() +
                                 " --peers 2 --out " + (root_ / "shards").string());
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("images[0]"));
  EXPECT_THAT(result.output, HasSubstr(".name: name must not contain '.' or '..'"));
  EXPECT_FALSE(fs::exists(root_ / "shards"));
}

}  // namespace
}  // namespace ibr
