#include "viewer/viewer.h"

#include <chrono>
#include <limits>
#include <optional>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ibr {
namespace {

using std::chrono::milliseconds;
using ::testing::ElementsAre;
using ::testing::Pair;

TEST(ScaledIntrinsics, ScalesFocalLengthsAndPrincipalPointAndRoundsTheHeight) {
  const Intrinsics scene{500, 510, 320, 240, 640, 481};
  const Intrinsics half = ScaledIntrinsics(scene, 320);
  EXPECT_DOUBLE_EQ(half.fx, 250);
  EXPECT_DOUBLE_EQ(half.fy, 255);
  EXPECT_DOUBLE_EQ(half.cx, 160);
  EXPECT_DOUBLE_EQ(half.cy, 120);
  EXPECT_EQ(half.width, 320);
  EXPECT_EQ(half.height, 241);  // 240.5, rounded half away from zero
}

TEST(ScaledIntrinsics, KeepsTheSceneCameraForWidthZeroOrItsOwnWidth) {
  const Intrinsics scene{500, 510, 320, 240, 640, 481};
  EXPECT_EQ(ScaledIntrinsics(scene, 0), scene);
  EXPECT_EQ(ScaledIntrinsics(scene, 640), scene);
}

TEST(ScaledIntrinsics, NeverMakesAnEmptyImage) {
  const Intrinsics wide{500, 500, 320, 50, 640, 100};
  EXPECT_EQ(ScaledIntrinsics(wide, 2).height, 1);  // 0.3125 would round to 0
}

constexpr FramePacer::Clock::time_point kStart{std::chrono::seconds(100)};

TEST(FramePacer, ShowsAnEarlyFrameAtItsSlot) {
  FramePacer pacer(10, kStart);  // slots 100 ms apart
  EXPECT_EQ(pacer.Show(kStart + milliseconds(1)), kStart + milliseconds(100));
  EXPECT_EQ(pacer.Show(kStart + milliseconds(150)), kStart + milliseconds(200));
}

TEST(FramePacer, ShowsALateFrameAtOnceAndCatchesUpWithinAPeriod) {
  FramePacer pacer(10, kStart);
  EXPECT_EQ(pacer.Show(kStart + milliseconds(150)), kStart + milliseconds(150));  // slot 100
  // Less than a period late: the next slot is still the schedule's.
  EXPECT_EQ(pacer.Show(kStart + milliseconds(160)), kStart + milliseconds(200));
}

TEST(FramePacer, MoreThanAPeriodLateRestartsTheSlotsFromThatFrame) {
  FramePacer pacer(10, kStart);
  EXPECT_EQ(pacer.Show(kStart + milliseconds(350)), kStart + milliseconds(350));  // slot 100
  // Not 200 (at once, to catch up) but a period after the late frame.
  EXPECT_EQ(pacer.Show(kStart + milliseconds(360)), kStart + milliseconds(450));
}

TEST(FramePacer, WithoutARateShowsEveryFrameWhenReady) {
  FramePacer pacer(0, kStart);
  EXPECT_EQ(pacer.Show(kStart + milliseconds(5)), kStart + milliseconds(5));
  EXPECT_EQ(pacer.Show(kStart + milliseconds(6)), kStart + milliseconds(6));
  EXPECT_EQ(pacer.Show(kStart + milliseconds(500)), kStart + milliseconds(500));
}

ViewerFrame Frame(int index, double ms, double interval_ms, double mean_rank, bool ideal,
                  const std::string& method) {
  ViewerFrame frame;
  frame.index = index;
  frame.ms = ms;
  frame.interval_ms = interval_ms;
  frame.mean_rank = mean_rank;
  frame.ideal_set = ideal;
  frame.ideal = ideal && index != 3;  // frame 3 mostly filled
  frame.filled = index == 3 ? 0.5 : 0;
  frame.method = method;
  return frame;
}

TEST(FrameStatistics, SummarizesRenderTimesIntervalsRanksAndMethods) {
  FrameStatistics statistics;
  // The first frame's interval is not one (nothing was shown before it).
  statistics.Add(Frame(0, 10, 999, 1.0, true, "epipolar"));
  statistics.Add(Frame(1, 30, 100, 1.5, true, "epipolar"));
  statistics.Add(Frame(2, 20, 140, 3.0, false, "none: no reference has arrived"));
  statistics.Add(Frame(3, 40, 120, 1.5, true, "epipolar: no depth maps"));
  const ViewerSummary summary = statistics.Summary();
  EXPECT_EQ(summary.frames, 4);
  EXPECT_DOUBLE_EQ(summary.frame_ms_p50, 25);    // between 20 and 30
  EXPECT_DOUBLE_EQ(summary.frame_ms_p99, 39.7);  // 30 + 0.97 * (40 - 30)
  EXPECT_DOUBLE_EQ(summary.fps_p50, 40);
  EXPECT_DOUBLE_EQ(summary.fps_p99, 1000 / 39.7);
  EXPECT_DOUBLE_EQ(summary.interval_ms_p50, 120);
  EXPECT_DOUBLE_EQ(summary.interval_ms_p99, 139.6);  // 120 + 0.98 * (140 - 120)
  EXPECT_DOUBLE_EQ(summary.mean_rank, 1.75);
  EXPECT_DOUBLE_EQ(summary.ideal_set_share, 0.75);
  EXPECT_DOUBLE_EQ(summary.ideal_share, 0.5);
  EXPECT_DOUBLE_EQ(summary.filled_mean, 0.125);
  EXPECT_THAT(summary.methods, ElementsAre(Pair("epipolar", 3), Pair("none", 1)));
  EXPECT_TRUE(summary.scene_id.empty());
  EXPECT_EQ(summary.requests, 0);
}

TEST(FrameStatistics, NoFramesGiveZerosNotNaN) {
  const ViewerSummary summary = FrameStatistics().Summary();
  EXPECT_EQ(summary.frames, 0);
  EXPECT_EQ(summary.frame_ms_p50, 0);
  EXPECT_EQ(summary.fps_p50, 0);
  EXPECT_EQ(summary.fps_p99, 0);
  EXPECT_EQ(summary.interval_ms_p99, 0);
  EXPECT_EQ(summary.mean_rank, 0);
  EXPECT_EQ(summary.ideal_share, 0);
  EXPECT_TRUE(summary.methods.empty());
}

TEST(ViewerSummary, ToJsonWritesEveryFieldAndEscapesStrings) {
  ViewerSummary summary;
  summary.scene_id = "a\"b\\c\n";
  summary.frames = 3;
  summary.startup_ms = 12.5;
  summary.frame_ms_p50 = 10;
  summary.frame_ms_p99 = 20;
  summary.fps_p50 = 100;
  summary.fps_p99 = 50;
  summary.interval_ms_p50 = 100;
  summary.interval_ms_p99 = 150;
  summary.requests = 7;
  summary.retries = 1;
  summary.cancels = 2;
  summary.failed = 0;
  summary.mean_rank = 1.25;
  summary.ideal_share = 2.0 / 3;
  summary.ideal_set_share = 0.75;
  summary.filled_mean = 0.125;
  summary.bytes_per_source = {{"peer-1", 2048}, {"origin", 100}};
  summary.methods = {{"none", 1}, {"epipolar", 2}};
  // Quotes and backslashes escaped, control characters dropped; maps by key.
  EXPECT_EQ(summary.ToJson(), R"json({
  "scene_id": "a\"b\\c",
  "frames": 3,
  "startup_ms": 12.500,
  "frame_ms_p50": 10.000,
  "frame_ms_p99": 20.000,
  "fps_p50": 100.000,
  "fps_p99": 50.000,
  "interval_ms_p50": 100.000,
  "interval_ms_p99": 150.000,
  "requests": 7,
  "retries": 1,
  "cancels": 2,
  "failed": 0,
  "mean_rank": 1.2500,
  "ideal_share": 0.6667,
  "ideal_set_share": 0.7500,
  "filled_mean": 0.1250,
  "bytes_per_source": {"origin": 100, "peer-1": 2048},
  "methods": {"epipolar": 2, "none": 1}
}
)json");
}

TEST(ViewerSummary, ToJsonWritesEmptyMapsAsEmptyObjects) {
  const std::string json = ViewerSummary().ToJson();
  EXPECT_THAT(json, ::testing::HasSubstr("\"bytes_per_source\": {},\n"));
  EXPECT_THAT(json, ::testing::HasSubstr("\"methods\": {}\n}\n"));
}

TEST(ViewerSummary, ToJsonWritesTheQualityAgainstTheGroundTruthWhereThereIsOne) {
  ViewerSummary summary;
  summary.psnr = {30, std::numeric_limits<double>::infinity(), 20};
  summary.ssim = {0.9, 1, 0.5};
  // An identical frame counts 100 dB, so that the mean stays a number.
  EXPECT_DOUBLE_EQ(summary.PsnrMean(), 50);
  EXPECT_DOUBLE_EQ(summary.PsnrMin(), 20);
  EXPECT_DOUBLE_EQ(summary.SsimMean(), 0.8);
  EXPECT_DOUBLE_EQ(summary.SsimMin(), 0.5);
  EXPECT_THAT(summary.ToJson(), ::testing::HasSubstr(R"json("methods": {},
  "psnr_mean": 50.000,
  "ssim_mean": 0.8000,
  "psnr_min": 20.000,
  "ssim_min": 0.5000,
  "psnr": [30.00, 100.00, 20.00],
  "ssim": [0.9000, 1.0000, 0.5000]
}
)json"));
  EXPECT_THAT(ViewerSummary().ToJson(), ::testing::Not(::testing::HasSubstr("psnr")));
}

// A view `width` pixels wide at the origin: the width tells views apart.
ViewRequest ViewOfWidth(int width) { return ViewRequest(Rigid3d(), width); }

TEST(FrameExchange, RenderingTakesTheNewestViewPostedAndEachOnlyOnce) {
  FrameExchange exchange;
  exchange.Post(ViewOfWidth(100), kStart);
  exchange.Post(ViewOfWidth(200), kStart + milliseconds(16));  // replaces the first
  std::optional<ViewRequest> taken = exchange.Take();
  ASSERT_TRUE(taken.has_value());
  EXPECT_EQ(taken->width, 200);
  // The next Take waits for a view posted after this one.
  std::thread render([&] { taken = exchange.Take(); });
  exchange.Post(ViewOfWidth(300), kStart + milliseconds(33));
  render.join();
  ASSERT_TRUE(taken.has_value());
  EXPECT_EQ(taken->width, 300);
}

TEST(FrameExchange, TheDisplayTakesTheNewestFrameWithWhenItsViewWasPosted) {
  FrameExchange exchange;
  EXPECT_FALSE(exchange.TakeFrame().has_value());
  exchange.Post(ViewOfWidth(100), kStart);
  ASSERT_TRUE(exchange.Take().has_value());
  // A view posted while the frame renders: the frame is still the older view's.
  exchange.Post(ViewOfWidth(200), kStart + milliseconds(16));
  ViewerFrame first;
  first.index = 7;
  exchange.Publish(first);
  ViewerFrame second;
  second.index = 8;
  exchange.Publish(second);  // before the display took the first: replaces it
  std::optional<FrameExchange::Published> shown = exchange.TakeFrame();
  ASSERT_TRUE(shown.has_value());
  EXPECT_EQ(shown->frame.index, 8);
  EXPECT_EQ(shown->posted, kStart);
  EXPECT_FALSE(exchange.TakeFrame().has_value());  // nothing newer
}

TEST(FrameExchange, ClosingEndsAWaitingTakeAndEveryLaterOne) {
  FrameExchange exchange;
  std::optional<ViewRequest> taken = ViewOfWidth(1);
  std::thread render([&] { taken = exchange.Take(); });
  exchange.Close();
  render.join();
  EXPECT_FALSE(taken.has_value());
  EXPECT_TRUE(exchange.closed());
  exchange.Post(ViewOfWidth(100), kStart);
  EXPECT_FALSE(exchange.Take().has_value());
}

}  // namespace
}  // namespace ibr
