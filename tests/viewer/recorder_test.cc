#include "viewer/recorder.h"

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "scene/io/camera_path.h"
#include "scene/io/image_io.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::EigenNear;
using ::ibr::testing::IsOk;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

ViewerFrame Frame(int index) {
  ViewerFrame frame;
  frame.index = index;
  frame.cam_from_world.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * index, Eigen::Vector3d::UnitY()));
  frame.cam_from_world.translation = Eigen::Vector3d(0.5 * index, 0, 0);
  frame.bgr = cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * index, 100, 200));
  frame.ms = 10.25 + index;
  frame.ideal_set = index != 1;
  frame.ideal = index == 0;
  frame.filled = index == 2 ? 0.25 : 0;
  frame.mean_rank = 2;
  frame.texture = {"ref_002.png", "ref_000.png", "ref_001.png"};
  frame.method = index == 2 ? "nearest: coincides with image 3, within 1e-9" : "epipolar";
  return frame;
}

// Every entry under `dir`, recursively, by its path relative to `dir`.
std::vector<std::string> Listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    names.push_back(fs::relative(entry.path(), dir).string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

TEST(Recorder, WritesFramesVideoCsvSummaryAndPath) {
  TempDir dir;
  RecorderOptions options;
  options.out = dir / "out";
  options.video = "flight.mp4";
  options.frames_dir = options.out / "frames";
  options.camera_path = dir / "flown.txt";
  auto recorder = Recorder::Create(options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 3; ++i) {
    ASSERT_THAT(recorder->Add(Frame(i)), IsOk());
    poses.push_back(Frame(i).cam_from_world);
  }
  ViewerSummary summary;
  summary.scene_id = "abc";
  summary.frames = 3;
  ASSERT_THAT(recorder->Finish(summary), IsOk());

  EXPECT_THAT(
      Listing(options.out),
      ::testing::ElementsAre("flight.mp4", "frames", "frames.csv", "frames/frame-00000.png",
                             "frames/frame-00001.png", "frames/frame-00002.png", "summary.json"));
  auto png = ReadFile(options.out / "frames" / "frame-00002.png");
  ASSERT_TRUE(png.ok());
  auto decoded = DecodeImage(*png, "frame-00002.png");
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(cv::norm(*decoded, Frame(2).bgr, cv::NORM_INF), 0);
  auto video = ReadFile(options.out / "flight.mp4");
  ASSERT_TRUE(video.ok());
  EXPECT_EQ(video->substr(4, 4), "ftyp");  // an MP4 container

  auto csv = ReadFile(options.out / "frames.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_EQ(*csv,
            "frame,ms,ideal,ideal_set,filled,mean_rank,method,texture,reason\n"
            "0,10.250,1,1,0.0000,2.000,epipolar,ref_002.png ref_000.png ref_001.png,\n"
            "1,11.250,0,0,0.0000,2.000,epipolar,ref_002.png ref_000.png ref_001.png,\n"
            "2,12.250,0,1,0.2500,2.000,nearest,ref_002.png ref_000.png ref_001.png,"
            "\"coincides with image 3, within 1e-9\"\n");
  auto json = ReadFile(options.out / "summary.json");
  ASSERT_TRUE(json.ok());
  EXPECT_EQ(*json, summary.ToJson());
  EXPECT_THAT(*json, HasSubstr("\"frames\": 3,"));

  auto flown = ReadCameraPath(options.camera_path);
  ASSERT_TRUE(flown.ok()) << flown.status();
  ASSERT_EQ(flown->size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_THAT((*flown)[i].translation, EigenNear(poses[i].translation, 1e-9));
    EXPECT_NEAR((*flown)[i].rotation.angularDistance(poses[i].rotation), 0, 1e-9);
  }
}

TEST(Recorder, WritesNoFramesOrPathUnlessAskedFor) {
  TempDir dir;
  RecorderOptions options;
  options.out = dir / "out";
  auto recorder = Recorder::Create(options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  ASSERT_THAT(recorder->Add(Frame(0)), IsOk());
  ASSERT_THAT(recorder->Finish(ViewerSummary()), IsOk());
  EXPECT_THAT(Listing(dir.path()),
              ::testing::ElementsAre("out", "out/frames.csv", "out/summary.json", "out/view.mp4"));
}

TEST(Recorder, SessionThatEndsWithoutFinishLeavesNoVideo) {
  TempDir dir;
  RecorderOptions options;
  options.out = dir / "out";
  options.frames_dir = options.out / "frames";
  {
    auto recorder = Recorder::Create(options);
    ASSERT_TRUE(recorder.ok()) << recorder.status();
    ASSERT_THAT(recorder->Add(Frame(0)), IsOk());
  }
  EXPECT_THAT(Listing(options.out), ::testing::ElementsAre("frames", "frames/frame-00000.png"));
}

// The video's codec as ffprobe reads it; empty where ffprobe is not installed.
std::string ProbedCodec(const fs::path& video) {
  auto probe = ::ibr::testing::RunCommand(
      "ffprobe -v error -select_streams v:0 -show_entries stream=codec_name,pix_fmt "
      "-of default=noprint_wrappers=1 " +
      video.string());
  return probe.exit_code == 0 ? probe.output : "";
}

bool HaveFfprobe() { return ::ibr::testing::RunCommand("ffprobe -version").exit_code == 0; }

TEST(Recorder, VideoIsH264WhereFfmpegHasAnEncoder) {
  if (!HaveFfprobe()) GTEST_SKIP() << "ffprobe is not installed (tools/install-deps.sh)";
  TempDir dir;
  RecorderOptions options;
  options.out = dir / "out";
  auto recorder = Recorder::Create(options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  for (int i = 0; i < 5; ++i) ASSERT_THAT(recorder->Add(Frame(i)), IsOk());
  ASSERT_THAT(recorder->Finish(ViewerSummary()), IsOk());
  if (recorder->codec() != "avc1") {
    GTEST_SKIP() << "this OpenCV/FFmpeg has no H.264 encoder; the video is "
                 << CodecName(recorder->codec());
  }
  // yuv420p: the pixel format browsers decode.
  EXPECT_EQ(ProbedCodec(options.out / "view.mp4"), "codec_name=h264\npix_fmt=yuv420p\n");
}

TEST(Recorder, FallsBackToTheNextCodecThatOpens) {
  TempDir dir;
  RecorderOptions options;
  options.out = dir / "out";
  options.codecs = {"zzzz", "mp4v"};
  auto recorder = Recorder::Create(options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  ASSERT_THAT(recorder->Add(Frame(0)), IsOk());
  ASSERT_THAT(recorder->Finish(ViewerSummary()), IsOk());
  EXPECT_EQ(recorder->codec(), "mp4v");
  if (HaveFfprobe()) {
    EXPECT_THAT(ProbedCodec(options.out / "view.mp4"), HasSubstr("codec_name=mpeg4\n"));
  }
  RecorderOptions none = options;
  none.codecs = {"zzzz"};
  auto failing = Recorder::Create(none);
  ASSERT_TRUE(failing.ok());
  EXPECT_THAT(failing->Add(Frame(0)),
              ::ibr::testing::StatusIs(absl::StatusCode::kInternal, "cannot write a video (zzzz)"));
}

TEST(Recorder, CreateNamesAnOutputItCannotMake) {
  TempDir dir;
  ASSERT_THAT(WriteFileAtomic(dir / "file", "x"), IsOk());
  RecorderOptions options;
  options.out = dir / "file" / "out";
  EXPECT_THAT(Recorder::Create(options).status(),
              ::ibr::testing::StatusIs(absl::StatusCode::kInternal, (dir / "file").string()));
}

}  // namespace
}  // namespace ibr
