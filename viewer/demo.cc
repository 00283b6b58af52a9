#include "viewer/demo.h"

#include <filesystem>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/output_dir.h"
#include "common/status.h"
#include "proto/rpc.h"
#include "scene/scene.h"
#include "viewer/demo_swarm.h"
#include "viewer/recorder.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

// The demo's summary.md: what was measured, in words.
std::string DemoMarkdown(const DemoOptions& options, const ViewerSummary& summary,
                         const std::string& codec) {
  std::string md = "# ibr demo\n\n";
  absl::StrAppendFormat(
      &md,
      "A viewer flew %d frames %s at %d pixels wide, fetching its references over mutual TLS "
      "from an origin and %d peers (child processes on loopback), and rendered each frame "
      "with `--method %s` from the references present at that moment.\n\n",
      summary.frames,
      options.scene.empty() ? "of the thesis's walk through the synthetic corridor"
                            : absl::StrCat("along the references of ", options.scene),
      options.view.width, options.peers, options.view.method);
  absl::StrAppendFormat(
      &md,
      "- Render time per frame (the renderer alone, on this machine's CPU): %.1f ms median, "
      "%.1f ms at the 99th percentile.\n"
      "- Frames were shown every %.1f ms (median; %s), %.1f ms at the 99th percentile.\n"
      "- From joining to the first texture set: %.0f ms.\n"
      "- %.0f%% of the frames had the texture set the buffer ranks best for the pose (%d "
      "references); %.0f%% were ideal, that set and at most %.0f%% of the pixels filled "
      "rather than seen (a frame's mean: %.1f%%). The mean rank of the set in use was %.2f "
      "(the ideal set's: %.2f).\n"
      "- Requests: %lld, of which %lld retried elsewhere and %lld cancelled; %lld failed.\n",
      summary.frame_ms_p50, summary.frame_ms_p99, summary.interval_ms_p50,
      options.view.fps > 0 ? absl::StrFormat("paced at %g frames per second", options.view.fps)
                           : std::string("unpaced, as fast as rendering allows"),
      summary.interval_ms_p99, summary.startup_ms, 100 * summary.ideal_set_share, options.view.refs,
      100 * summary.ideal_share, 100 * kMostFilledOfIdeal, 100 * summary.filled_mean,
      summary.mean_rank, (options.view.refs + 1) / 2.0, static_cast<long long>(summary.requests),
      static_cast<long long>(summary.retries), static_cast<long long>(summary.cancels),
      static_cast<long long>(summary.failed));
  if (!summary.psnr.empty()) {
    absl::StrAppendFormat(
        &md,
        "- Quality against the ground truth (each pose ray-cast from the corridor's geometry, "
        "the same as the references were): PSNR %.2f dB mean (lowest frame %.2f), SSIM %.4f "
        "mean (lowest %.4f), over all %d frames, the first ones rendered before every "
        "reference had arrived included. Per frame: summary.json (`psnr`, `ssim`).\n",
        summary.PsnrMean(), summary.PsnrMin(), summary.SsimMean(), summary.SsimMin(),
        static_cast<int>(summary.psnr.size()));
  }
  absl::StrAppendFormat(
      &md,
      "\nFiles: demo.mp4 (%s), frames.csv (per frame: render ms, ideal, share "
      "filled, mean rank, method, texture set, the reason), summary.json, logs/ (the servers').\n",
      CodecName(codec));
  return md;
}

}  // namespace

absl::StatusOr<ViewSessionResult> RunDemo(DemoOptions options) {
  if (options.peers < 1) return absl::InvalidArgumentError("--peers must be >= 1");
  const fs::path final_out(options.out);
  IBR_ASSIGN_OR_RETURN(OutputDir output, OutputDir::Create(final_out, "demo", options.view.force));
  // The scene with its depth maps and the CA are deterministic or meant to
  // last: carried over from the previous run; everything else is new.
  IBR_RETURN_IF_ERROR(output.Keep("scene"));
  IBR_RETURN_IF_ERROR(output.Keep(fs::path("tls") / "ca"));
  const fs::path out = output.path();
  IBR_RETURN_IF_ERROR(CreateDirectories(out / "logs"));

  std::string scene_id;
  GroundTruth truth;
  if (options.scene.empty()) {
    // The ground truth of the walk: the corridor ray-cast at each frame's pose.
    IBR_ASSIGN_OR_RETURN(truth, DemoGroundTruth());
  } else {
    LoadSceneOptions load;
    load.verify_images = false;  // the origin checks what it serves
    IBR_ASSIGN_OR_RETURN(const Scene scene, LoadScene(options.scene, load));
    scene_id = SceneIdOf(scene.manifest);
    if (scene.depth_present.size() < scene.present.size()) {
      options.view.note(absl::StrFormat(
          "demo: %d of %d references have no depth map, so the viewer searches depth per frame "
          "(`ibr scene depth %s` computes them)",
          scene.present.size() - scene.depth_present.size(), scene.present.size(), options.scene));
    }
  }
  IBR_ASSIGN_OR_RETURN(const DemoScene scene, WriteDemoScene(out, options.peers, options.scene));
  // The whole demo runs over mutual TLS; this process is its viewer.
  IBR_RETURN_IF_ERROR(WriteDemoIdentities(out / "tls", options.peers));
  IBR_RETURN_IF_ERROR(UseTls(out / "tls" / "viewer", /*require_client_cert=*/false));

  DemoSwarm swarm(out / "logs", out / "tls");
  const absl::Status started = swarm.Start(scene, options.peers);
  absl::StatusOr<ViewSessionResult> viewed = absl::UnknownError("the viewer did not run");
  if (!started.ok()) {
    viewed = started;
  } else {
    options.view.note(absl::StrFormat("demo: tracker on %s, an origin and %d peers with shards",
                                      swarm.tracker(), options.peers));
    options.view.tracker = swarm.tracker();
    if (options.scene.empty()) {
      options.view.scene_name = "corridor";
      options.view.walk = "seed";
    } else {
      options.view.scene_id = scene_id;
      options.view.walk = "interpolate";
    }
    options.view.video = "demo.mp4";
    options.view.out = final_out.string();  // as the window's messages name it
    viewed = RecordViewSession(options.view, "viewer", out,
                               options.view.save_frames ? out / "frames" : fs::path(), truth);
  }
  const absl::Status stopped = swarm.Stop();
  if (viewed.ok() && !options.view.window) {
    IBR_RETURN_IF_ERROR(
        WriteFileAtomic(out / "summary.md", DemoMarkdown(options, viewed->summary, viewed->codec)));
  }
  // A failed run is kept too, for its servers' logs: it replaces the previous
  // run whole all the same.
  IBR_RETURN_IF_ERROR(output.Commit());
  const std::string logs = (final_out / "logs").string();
  if (!viewed.ok()) return Annotate(viewed.status(), "demo (server logs in " + logs + ")");
  if (!stopped.ok()) return Annotate(stopped, "demo (server logs in " + logs + ")");
  return viewed;
}

}  // namespace ibr
