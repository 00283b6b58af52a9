// The interactive window (`ibr view --window`) as a user drives it: a real X
// server (Xvfb), a tracker and an origin as `ibr` processes, and xdotool
// holding keys and dragging the mouse. Skipped, with the reason, where Xvfb,
// xdotool or OpenGL are missing (tools/install-deps.sh installs them).
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/fs.h"
#include "common/process.h"
#include "scene/io/camera_path.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::TempDir;
using Clock = std::chrono::steady_clock;

Eigen::Vector3d CentreOf(const Rigid3d& cam_from_world) {
  return -(cam_from_world.rotation.conjugate() * cam_from_world.translation);
}

// The absolute path of a program on the PATH; empty if there is none.
std::string Which(const std::string& program) {
  const auto found = RunCommand("command -v " + program);
  return found.exit_code == 0 ? std::string(absl::StripAsciiWhitespace(found.output)) : "";
}

void Xdotool(const std::string& args) {
  const auto done = RunCommand("xdotool " + args);
  EXPECT_EQ(done.exit_code, 0) << "xdotool " << args << ": " << done.output;
}

// Holds `key` for about `s` seconds; the time from the press to the release, measured.
double HoldKey(const std::string& key, double s) {
  Xdotool("keydown " + key);
  const Clock::time_point pressed = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(s));
  Xdotool("keyup " + key);
  return std::chrono::duration<double>(Clock::now() - pressed).count();
}

// The scale "flying at X scene units per second" from the viewer's log; 0 if absent.
double SpeedIn(const std::string& log) {
  const std::string marker = "flying at ";
  const size_t at = log.find(marker);
  if (at == std::string::npos) return 0;
  const size_t begin = at + marker.size();
  double speed = 0;
  return absl::SimpleAtod(log.substr(begin, log.find(' ', begin) - begin), &speed) ? speed : 0;
}

// A number in the summary's JSON, by key; -1 if absent.
double JsonNumber(const std::string& json, const std::string& key) {
  const std::string marker = "\"" + key + "\": ";
  const size_t at = json.find(marker);
  if (at == std::string::npos) return -1;
  const size_t begin = at + marker.size();
  double value = -1;
  return absl::SimpleAtod(json.substr(begin, json.find_first_of(",\n}", begin) - begin), &value)
             ? value
             : -1;
}

// Rendering is slow here on purpose (1152x864 on the CPU, a few frames a
// second): the window still shows and flies at the display's pace, the
// camera moving by the time each key is held, not by whole rendered frames.
// Starts Xvfb (logging to `log`) and points DISPLAY at it; the reason it
// could not, or empty.
std::string StartXvfb(std::unique_ptr<ChildProcess>& server, const fs::path& log) {
  const std::string xvfb = Which("Xvfb");
  if (xvfb.empty() || Which("xdotool").empty()) {
    return "needs Xvfb and xdotool (tools/install-deps.sh installs them)";
  }
  // Xvfb picks a free display and writes its number to its stdout, the log.
  server = std::make_unique<ChildProcess>(
      std::vector<std::string>{xvfb, "-displayfd", "1", "-screen", "0", "1280x1024x24", "-nolisten",
                               "tcp"},
      log);
  int display = -1;
  const Clock::time_point until = Clock::now() + std::chrono::seconds(20);
  while (display < 0 && server->running() && Clock::now() < until) {
    std::string text = server->log();
    text.resize(text.rfind('\n') + 1);  // whole lines only (none: npos + 1 == 0)
    for (absl::string_view line : absl::StrSplit(text, '\n')) {
      if (!line.empty() && absl::SimpleAtoi(line, &display)) break;
      display = -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (display < 0) return "Xvfb did not start: " + server->log();
  setenv("DISPLAY", absl::StrCat(":", display).c_str(), 1);
  return "";
}

// Puts the pointer over the viewer's window and focuses it (Xvfb has no
// window manager: keys go to the window under the pointer); false if there
// is no such window.
bool FocusWindow() {
  const auto search = RunCommand("xdotool search --onlyvisible --name '^ibr view$'");
  EXPECT_EQ(search.exit_code, 0) << search.output;
  if (search.exit_code != 0) return false;
  const std::string window = search.output.substr(0, search.output.find('\n'));
  Xdotool(absl::StrCat("mousemove --window ", window, " 300 300"));
  Xdotool(absl::StrCat("windowfocus ", window));
  return true;
}

// The corridor at 160x120, as the window tests fly it; false if synth failed.
bool WriteCorridor(const fs::path& out) {
  const auto synth = RunCommand(absl::StrCat(
      IbrBinary(), " scene synth --preset corridor --width 160 --height 120 --supersample 1 --out ",
      out.string()));
  EXPECT_EQ(synth.exit_code, 0) << synth.output;
  return synth.exit_code == 0;
}

// Waits up to 60 s for the window's first frame; false if it never came.
bool WaitForFirstFrame(ChildProcess& viewer) {
  const Clock::time_point shown_by = Clock::now() + std::chrono::seconds(60);
  while (viewer.log().find("window: first frame shown") == std::string::npos && viewer.running() &&
         Clock::now() < shown_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return viewer.log().find("window: first frame shown") != std::string::npos;
}

// A camera at rest is rendered once more at the window's resolution, and then
// not at all: 3 s still in a window whose 288-px frames render in a few ms
// (which a window rendering continuously would show some hundred times).
TEST(FlightWindow, AStillCameraIsRefinedOnceAndThenLeftAlone) {
  TempDir dir;
  std::unique_ptr<ChildProcess> server;
  if (const std::string why = StartXvfb(server, dir / "xvfb.log"); !why.empty()) {
    GTEST_SKIP() << why;
  }
  const std::string ibr = IbrBinary();
  ASSERT_TRUE(WriteCorridor(dir / "scene"));
  ChildProcess viewer({ibr, "-v", "view", "--scene", (dir / "scene").string(), "--window",
                       "--render-scale", "0.25", "--out", (dir / "out").string()},
                      dir / "viewer.log");
  if (!WaitForFirstFrame(viewer) && viewer.log().find("cannot open") != std::string::npos) {
    GTEST_SKIP() << "no OpenGL window under Xvfb: " << viewer.log();
  }
  ASSERT_THAT(viewer.log(), ::testing::HasSubstr("window: first frame shown"));
  std::this_thread::sleep_for(std::chrono::seconds(3));
  ASSERT_TRUE(FocusWindow());
  Xdotool("key Escape");
  ASSERT_EQ(viewer.Wait(60), 0) << viewer.log();
  const absl::StatusOr<std::string> summary = ReadFile(dir / "out" / "summary.json");
  ASSERT_TRUE(summary.ok()) << summary.status();
  // The first frame, its re-renders while references arrived, the refined one.
  EXPECT_GE(JsonNumber(*summary, "frames"), 2) << *summary;
  EXPECT_LE(JsonNumber(*summary, "frames"), 12) << *summary;
}

TEST(FlightWindow, HeldKeyMovesInProportionToTheTimeHeldADragTurnsAndKeysRecordAndReset) {
  TempDir dir;
  std::unique_ptr<ChildProcess> server;
  if (const std::string why = StartXvfb(server, dir / "xvfb.log"); !why.empty()) {
    GTEST_SKIP() << why;
  }
  const std::string ibr = IbrBinary();
  ASSERT_TRUE(WriteCorridor(dir / "scene"));
  auto tracker =
      StartServerProcess({ibr, "tracker", "--listen", "127.0.0.1:0"}, dir.path(), "tracker");
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  const std::string address = absl::StrCat("127.0.0.1:", tracker->port);
  auto origin = StartServerProcess({ibr, "peer", "--tracker", address, "--scene",
                                    (dir / "scene").string(), "--origin", "--peer-id", "origin"},
                                   dir.path(), "origin");
  ASSERT_TRUE(origin.ok()) << origin.status();

  const fs::path flown = dir / "flown.txt";
  // -v: the window logs its speed and its first frame.
  ChildProcess viewer(
      {ibr, "-v", "view", "--tracker", address, "--scene-name", "corridor", "--window",
       "--render-scale", "1", "--record", flown.string(), "--out", (dir / "out").string()},
      dir / "viewer.log");
  if (!WaitForFirstFrame(viewer) && viewer.log().find("cannot open") != std::string::npos) {
    GTEST_SKIP() << "no OpenGL window under Xvfb: " << viewer.log();
  }
  ASSERT_THAT(viewer.log(), ::testing::HasSubstr("window: first frame shown"));
  const double speed = SpeedIn(viewer.log());
  ASSERT_GT(speed, 0) << viewer.log();

  ASSERT_TRUE(FocusWindow());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double short_s = HoldKey("w", 1.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  const double long_s = HoldKey("w", 2.5);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  // A drag right and down, in steps as a hand moves.
  Xdotool("mousedown 1");
  for (int i = 0; i < 10; ++i) {
    Xdotool("mousemove_relative -- 10 4");
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  Xdotool("mouseup 1");
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  // p starts recording the path, F12 writes a snapshot, p stops and writes
  // the path; then r resets.
  for (const std::string key : {"p", "F12", "p", "r"}) {
    Xdotool("key " + key);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  Xdotool("key Escape");
  ASSERT_EQ(viewer.Wait(60), 0) << viewer.log();

  auto poses = ReadCameraPath(flown);
  ASSERT_TRUE(poses.ok()) << poses.status();
  // The runs of frames in which the camera moved: one per hold, and the reset's jump.
  std::vector<double> runs;
  std::vector<size_t> run_ends;
  for (size_t i = 1; i < poses->size(); ++i) {
    const double step = (CentreOf((*poses)[i]) - CentreOf((*poses)[i - 1])).norm();
    if (step < 1e-9) continue;  // rounding, as a turn recomputes the translation
    if (run_ends.empty() || run_ends.back() != i - 1) {
      runs.push_back(0);
      run_ends.push_back(i);
    }
    runs.back() += step;
    run_ends.back() = i;
  }
  ASSERT_EQ(runs.size(), 3u) << ::testing::PrintToString(runs) << " ending at frames "
                             << ::testing::PrintToString(run_ends) << " of " << poses->size();
  // Within a display frame or so at each end of a hold, and xdotool's own
  // latency: a rendered frame (hundreds of ms here) does not count.
  EXPECT_NEAR(runs[0] / (speed * short_s), 1, 0.25) << runs[0] << " in " << short_s << " s";
  EXPECT_NEAR(runs[1] / (speed * long_s), 1, 0.25) << runs[1] << " in " << long_s << " s";
  EXPECT_NEAR((runs[1] / runs[0]) / (long_s / short_s), 1, 0.3);

  // The drag turned the camera without moving it: 100 px right and 40 down at
  // 0.004 rad per pixel.
  const Rigid3d before = (*poses)[run_ends[1]];
  const Rigid3d after = (*poses)[run_ends[2] - 1];
  EXPECT_LT((CentreOf(after) - CentreOf(before)).norm(), 1e-9);
  const double turned = after.rotation.angularDistance(before.rotation);
  EXPECT_GT(turned, 0.3);
  EXPECT_LT(turned, 0.6);

  // The path recorded while the camera stood there, the snapshot, and the
  // reset back to the start.
  auto recorded = ReadCameraPath(dir / "out" / "path-00.txt");
  ASSERT_TRUE(recorded.ok()) << recorded.status();
  ASSERT_FALSE(recorded->empty());
  for (const Rigid3d& pose : *recorded) {
    EXPECT_LT((CentreOf(pose) - CentreOf(after)).norm(), 1e-6);
    EXPECT_LT(pose.rotation.angularDistance(after.rotation), 1e-6);
  }
  EXPECT_TRUE(fs::exists(dir / "out" / "snapshot-00.png"));
  // The messages name the output folder the files end up in, not its staging.
  EXPECT_THAT(viewer.log(), ::testing::HasSubstr("to " + (dir / "out" / "path-00.txt").string()));
  EXPECT_THAT(viewer.log(),
              ::testing::HasSubstr("wrote " + (dir / "out" / "snapshot-00.png").string()));
  EXPECT_LT((CentreOf(poses->back()) - CentreOf(poses->front())).norm(), 1e-9);
  EXPECT_LT(poses->back().rotation.angularDistance(poses->front().rotation), 1e-9);
  // The window kept showing (and flying) while the next frame rendered:
  // more display frames than rendered ones.
  const absl::StatusOr<std::string> summary = ReadFile(dir / "out" / "summary.json");
  ASSERT_TRUE(summary.ok()) << summary.status();
  const double rendered = JsonNumber(*summary, "frames");
  ASSERT_GT(rendered, 0) << *summary;
  EXPECT_GT(JsonNumber(*summary, "display_frames"), 2 * rendered) << *summary;
}

}  // namespace
}  // namespace ibr
