// `ibr tracker`, `ibr peer` and `ibr fetch`: the P2P service on the command line.
#include <glog/logging.h>
#include <grpcpp/generic/generic_stub.h>

#include <cstdio>
#include <filesystem>
#include <future>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "common/identity.h"
#include "common/status.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/grpc_fetcher.h"
#include "peer/peer_node.h"
#include "peer/tracker_client.h"
#include "peer/tracker_set.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "tools/commands.h"
#include "tracker/tracker_node.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

// A daemon's lifecycle (listening, announced, shutting down) is what it says
// to its operator and what scripts wait for: logged at INFO, which the other
// commands show only with -v.
void ShowLifecycleLog() { FLAGS_minloglevel = google::GLOG_INFO; }

absl::Status CheckFraction(double value, const char* flag) {
  if (value < 0 || value > 1) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: %g is not in [0, 1]", flag, value));
  }
  return absl::OkStatus();
}

// ---- ibr tracker --------------------------------------------------------------

struct TrackerFlags {
  std::string listen = "127.0.0.1:7700";
  std::string store = "memory";
  std::string state;
  std::string port_file;
  int lease_ttl_ms = 10'000;
  int announce_interval_ms = 3'000;
  int scene_ttl_s = 600;
  int max_scenes_per_identity = 16;
  double announces_per_second = 20;
};

absl::Status RunTracker(const TrackerFlags& flags) {
  if (flags.announce_interval_ms <= 0 || flags.lease_ttl_ms <= flags.announce_interval_ms) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--lease-ttl-ms (%d) must be larger than --announce-interval-ms (%d) > 0",
                        flags.lease_ttl_ms, flags.announce_interval_ms));
  }
  if (flags.scene_ttl_s < 1 || flags.max_scenes_per_identity < 1 ||
      !(flags.announces_per_second > 0)) {
    return absl::InvalidArgumentError(
        "--scene-ttl-s, --max-scenes-per-identity and --announces-per-second must be > 0");
  }
  TrackerNodeOptions options;
  options.listen = flags.listen;
  options.store = flags.store;
  options.port_file = flags.port_file;
  options.directory.lease_ttl = absl::Milliseconds(flags.lease_ttl_ms);
  options.directory.announce_interval = absl::Milliseconds(flags.announce_interval_ms);
  options.directory.scene_ttl = absl::Seconds(flags.scene_ttl_s);
  options.directory.max_scenes_per_identity = static_cast<size_t>(flags.max_scenes_per_identity);
  options.directory.announces_per_second = flags.announces_per_second;
  options.directory.state_file = flags.state;
  ShowLifecycleLog();
  return RunTrackerNode(options);
}

void AddTrackerCommand(CLI::App& app) {
  auto flags = std::make_shared<TrackerFlags>();
  CLI::App* cmd = app.add_subcommand(
      "tracker",
      "Run the tracker: the directory of scenes (their manifests) and of the live peers that\n"
      "hold each image. Peers keep a lease by announcing; one that stops is dropped after the\n"
      "lease TTL. Serves ibr.v1.Tracker, grpc.health.v1.Health and reflection. Stops cleanly\n"
      "on SIGTERM or SIGINT. The directory lives in this process (--store memory) or in a\n"
      "Redis that several trackers share (--store redis://HOST:PORT[/DB], rediss:// for\n"
      "TLS, or unix:///PATH/TO.sock); trackers on one Redis give the same answers.");
  cmd->add_option("--listen", flags->listen, "host:port to listen on (port 0: any free port)")
      ->capture_default_str();
  cmd->add_option("--store", flags->store,
                  "Where the directory lives: memory, redis://[[USER]:PASSWORD@]HOST:PORT[/DB], "
                  "the same as rediss:// over TLS (Redis's certificate checked against the "
                  "swarm's CA of --tls, or the CA file $IBR_REDIS_CA_FILE names, and against "
                  "HOST; the tracker's certificate shown if Redis asks for one), or "
                  "unix:///PATH/TO.sock (Redis must be reachable at start; later outages "
                  "answer UNAVAILABLE). A Redis with a password gets the URL's, else "
                  "$IBR_REDIS_PASSWORD's or the contents of the file $IBR_REDIS_PASSWORD_FILE "
                  "names (the user: $IBR_REDIS_USER), which keep it off the command line; no "
                  "message shows it")
      ->capture_default_str();
  cmd->add_option("--state", flags->state,
                  "With --store memory: keep the published scenes (names, their owners, "
                  "manifests) in this file, written atomically on every change and read back "
                  "at start, so that a restart keeps each name with its owner (peers announce "
                  "again by themselves). Without it a restarted tracker starts empty");
  cmd->add_option("--port-file", flags->port_file,
                  "Write the bound port to this file once listening (for scripts and tests)");
  cmd->add_option("--lease-ttl-ms", flags->lease_ttl_ms,
                  "A peer that has not announced for this long is gone")
      ->capture_default_str();
  cmd->add_option("--announce-interval-ms", flags->announce_interval_ms,
                  "How often peers are told to announce")
      ->capture_default_str();
  cmd->add_option("--scene-ttl-s", flags->scene_ttl_s,
                  "A scene with no live peer is dropped after this long")
      ->capture_default_str();
  cmd->add_option("--max-scenes-per-identity", flags->max_scenes_per_identity,
                  "Scenes one publisher identity may own")
      ->capture_default_str();
  cmd->add_option("--announces-per-second", flags->announces_per_second,
                  "Announces one identity may make per second (bursts of twice that)")
      ->capture_default_str();
  cmd->callback([flags] { Finish(RunTracker(*flags)); });
}

// ---- ibr peer -----------------------------------------------------------------

absl::Status RunPeer(const PeerNodeOptions& options) {
  IBR_RETURN_IF_ERROR(CheckFraction(options.faults.drop, "--fault-drop"));
  IBR_RETURN_IF_ERROR(CheckFraction(options.faults.corrupt, "--fault-corrupt"));
  IBR_RETURN_IF_ERROR(CheckFraction(options.faults.stall, "--fault-stall"));
  if (options.faults.latency_ms < 0) {
    return absl::InvalidArgumentError("--fault-latency-ms must be >= 0");
  }
  if (options.chunk_kib < 1 || options.chunk_kib > 8192) {
    return absl::InvalidArgumentError("--chunk-kib must be in [1, 8192]");
  }
  ShowLifecycleLog();
  return RunPeerNode(options);
}

void AddPeerCommand(CLI::App& app) {
  auto flags = std::make_shared<PeerNodeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "peer",
      "Serve a scene directory, or a shard of one (`ibr scene shard`), to the swarm: announce\n"
      "its images to the tracker and stream them to fetchers (ibr.v1.Peer). Every image is\n"
      "verified against the manifest before it is served. --origin holds the whole scene and\n"
      "publishes it. The --fault-* flags inject faults, for testing fetchers. Stops cleanly\n"
      "on SIGTERM or SIGINT (leaves the tracker, ends streams).");
  cmd->add_option("--listen", flags->listen, "host:port to listen on (port 0: any free port)")
      ->capture_default_str();
  cmd->add_option("--advertise", flags->advertise,
                  "Host others reach this peer at (default: the listen host, or 127.0.0.1 for "
                  "a wildcard)");
  cmd->add_option("--tracker", flags->tracker, kTrackerFlagHelp)->capture_default_str();
  cmd->add_option("--scene", flags->scene, "Scene directory (or shard) to serve")->required();
  cmd->add_flag("--origin", flags->origin,
                "This peer is the origin: it must hold every image of the scene");
  cmd->add_option("--peer-id", flags->peer_id, "Stable id (default: role and process id)");
  cmd->add_option("--port-file", flags->port_file,
                  "Write the bound port to this file once announced (for scripts and tests)");
  cmd->add_option("--chunk-kib", flags->chunk_kib, "Fetch stream chunk size, KiB")
      ->capture_default_str();
  cmd->add_option("--tracker-wait-s", flags->tracker_wait_s,
                  "How long to wait for the tracker to answer at start")
      ->capture_default_str();
  cmd->add_option("--fault-drop", flags->faults.drop,
                  "Share of Fetch streams dropped mid-transfer (0..1)");
  cmd->add_option("--fault-corrupt", flags->faults.corrupt,
                  "Share of images served with a flipped byte (0..1, fixed per image)");
  cmd->add_option("--fault-latency-ms", flags->faults.latency_ms,
                  "Delay before the first chunk of every stream and every Ping, ms");
  cmd->add_option("--fault-stall", flags->faults.stall,
                  "Share of streams that stop sending without closing (0..1)");
  cmd->add_option("--fault-seed", flags->faults.seed, "Seed of the fault choices")
      ->capture_default_str();
  cmd->callback([flags] { Finish(RunPeer(*flags)); });
}

// ---- ibr fetch ----------------------------------------------------------------

struct FetchFlags {
  std::string tracker = "127.0.0.1:7700";
  std::string scene_id;
  std::string scene_name;
  std::string only;  // images by name or 0-based index, comma-separated
  bool all = false;
  std::string out;
  int parallel = 4;
  int timeout_floor_ms = 750;
};

absl::Status RunFetch(const FetchFlags& flags) {
  if (flags.scene_id.empty() == flags.scene_name.empty()) {
    return absl::InvalidArgumentError("give exactly one of --scene-id and --scene-name");
  }
  if (flags.only.empty() == !flags.all) {
    return absl::InvalidArgumentError("give exactly one of --only and --all");
  }
  IBR_ASSIGN_OR_RETURN(auto scene,
                       GetSceneFromTracker(flags.tracker, flags.scene_id, flags.scene_name));
  const SceneManifest& manifest = scene.second;
  std::vector<int> indices;
  if (flags.all) {
    for (size_t i = 0; i < manifest.images.size(); ++i) indices.push_back(static_cast<int>(i));
  } else {
    for (absl::string_view part : absl::StrSplit(flags.only, ',', absl::SkipEmpty())) {
      absl::StatusOr<size_t> index = FindImageByUserName(manifest, part);
      if (!index.ok()) return Annotate(index.status(), "--only");
      indices.push_back(static_cast<int>(*index));
    }
  }
  std::error_code error;
  fs::create_directories(flags.out, error);
  if (error) return absl::InternalError(absl::StrCat(flags.out, ": ", error.message()));

  GrpcFetcherOptions options;
  options.tracker = flags.tracker;
  options.manifest = manifest;
  options.max_in_flight = flags.parallel;
  options.timeout_floor = absl::Milliseconds(flags.timeout_floor_ms);
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<GrpcFetcher> fetcher, GrpcFetcher::Create(options));
  const absl::Time start = absl::Now();
  auto results = fetcher->FetchAll(indices);
  const double seconds = absl::ToDoubleSeconds(absl::Now() - start);

  int failed = 0;
  for (size_t i = 0; i < indices.size(); ++i) {
    const ReferenceImage& image = manifest.images[indices[i]];
    if (!results[i].ok()) {
      std::cerr << "ibr fetch: " << results[i].status().message() << "\n";
      ++failed;
      continue;
    }
    const fs::path path = fs::path(flags.out) / image.name;
    fs::create_directories(path.parent_path(), error);
    IBR_RETURN_IF_ERROR(WriteFileAtomic(path, *results[i]->image));
    if (results[i]->depth != nullptr) {
      const fs::path depth = fs::path(flags.out) / kDepthDirName / DepthMapName(image.id);
      fs::create_directories(depth.parent_path(), error);
      IBR_RETURN_IF_ERROR(WriteFileAtomic(depth, *results[i]->depth));
    }
  }
  const FetcherStats stats = fetcher->stats();
  std::printf(
      "fetched %d of %zu images of '%s' (%s) and %d depth maps in %.2f s: %d requests, "
      "%d retries, %d cancels, %.1f MB\n",
      stats.arrived, indices.size(), manifest.name.c_str(), scene.first.c_str(),
      stats.depth_arrived, seconds, stats.requests, stats.retries, stats.cancels,
      stats.bytes / 1e6);
  std::printf("%-24s %-22s %-7s %10s %8s %8s %8s %8s\n", "source", "address", "role", "bytes",
              "streams", "failures", "corrupt", "rtt_ms");
  for (const SourceStats& s : stats.sources) {
    std::printf("%-24s %-22s %-7s %10llu %8d %8d %8d %8.2f%s\n", s.peer_id.c_str(),
                s.address.c_str(), s.origin ? "origin" : "peer",
                static_cast<unsigned long long>(s.bytes), s.streams, s.failures, s.corrupt,
                s.rtt_ms, s.banned ? "  banned" : "");
  }
  if (failed > 0) {
    return absl::UnavailableError(
        absl::StrFormat("%d of %d images could not be fetched intact", failed, indices.size()));
  }
  return absl::OkStatus();
}

void AddFetchCommand(CLI::App& app) {
  auto flags = std::make_shared<FetchFlags>();
  CLI::App* cmd = app.add_subcommand(
      "fetch",
      "Fetch images of a scene from the swarm with the viewer's fetcher, on its own (for\n"
      "debugging and scripts): writes each image, verified against the manifest's SHA-256,\n"
      "into --out under its name; prints bytes, streams, failures per source. Exits non-zero\n"
      "if any image could not be fetched intact.");
  cmd->add_option("--tracker", flags->tracker, kTrackerFlagHelp)->capture_default_str();
  cmd->add_option("--scene-id", flags->scene_id,
                  "Scene id (`ibr scene info`, `ibr scenes` print it), or a unique prefix of it");
  cmd->add_option("--scene-name", flags->scene_name, "Scene name, if unique at the tracker");
  cmd->add_option("--only", flags->only,
                  "Comma-separated images: file names (ref_003.png), names without extension "
                  "(ref_003) or 0-based indices (3)");
  AddRenamedFlag(cmd, "--images", "--only");
  cmd->add_flag("--all", flags->all, "Every image of the scene");
  cmd->add_option("--out", flags->out, "Output directory")->required();
  cmd->add_option("--parallel", flags->parallel, "Streams in flight")->capture_default_str();
  cmd->add_option("--timeout-floor-ms", flags->timeout_floor_ms,
                  "Shortest per-stream deadline (deadlines adapt to measured rates)")
      ->capture_default_str();
  cmd->callback([flags] { Finish(RunFetch(*flags)); });
}

// ---- ibr health ---------------------------------------------------------------

struct HealthFlags {
  std::string address;
  std::string service;
  int timeout_ms = 2000;
};

// grpc.health.v1.Health/Check by a raw call (the message is one field, encoded
// by hand): the probe of docker-compose's health checks.
absl::Status RunHealth(const HealthFlags& flags) {
  grpc::GenericStub stub(MakeChannel(flags.address));
  std::string request;
  if (!flags.service.empty()) {
    request.push_back(0x0A);  // field 1, length-delimited
    request.push_back(static_cast<char>(flags.service.size()));
    request += flags.service;
  }
  grpc::Slice slice(request);
  grpc::ByteBuffer request_buffer(&slice, 1);
  grpc::ByteBuffer response;
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Milliseconds(flags.timeout_ms)));
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request_buffer,
                 &response, [&done](const grpc::Status& status) { done.set_value(status); });
  const grpc::Status status = done.get_future().get();
  if (!status.ok()) return Annotate(FromGrpc(status), absl::StrCat("health of ", flags.address));
  std::vector<grpc::Slice> slices;
  (void)response.Dump(&slices);
  std::string bytes;
  for (const grpc::Slice& s : slices)
    bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  // HealthCheckResponse: field 1 (varint) status; 1 = SERVING.
  const int serving = bytes.size() >= 2 && bytes[0] == 0x08 ? bytes[1] : 0;
  if (serving != 1) {
    return absl::UnavailableError(
        absl::StrCat(flags.address, " is not serving (status ", serving, ")"));
  }
  std::printf("%s: SERVING\n", flags.address.c_str());
  return absl::OkStatus();
}

void AddHealthCommand(CLI::App& app) {
  auto flags = std::make_shared<HealthFlags>();
  CLI::App* cmd = app.add_subcommand(
      "health",
      "Ask a tracker or peer for its grpc.health.v1 status; exits 0 when SERVING (for\n"
      "container health checks and scripts).");
  cmd->add_option("address", flags->address, "host:port")->required();
  cmd->add_option("--service", flags->service, "Service name (default: the server as a whole)");
  cmd->add_option("--timeout-ms", flags->timeout_ms, "Deadline of the call")->capture_default_str();
  cmd->callback([flags] { Finish(RunHealth(*flags)); });
}

struct ScenesFlags {
  std::string tracker = "127.0.0.1:7700";
  int timeout_ms = 2000;
};

absl::Status RunScenes(const ScenesFlags& flags) {
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<TrackerSet> trackers, TrackerSet::Create(flags.tracker));
  v1::ListScenesResponse response;
  const grpc::Status status =
      trackers->Call(&v1::Tracker::Stub::ListScenes, absl::Milliseconds(flags.timeout_ms),
                     v1::ListScenesRequest(), &response);
  if (!status.ok()) {
    return Annotate(FromGrpc(status), absl::StrCat("ListScenes at the tracker ", flags.tracker));
  }
  if (response.scenes().empty()) {
    std::printf("%s: no scene published\n", flags.tracker.c_str());
    return absl::OkStatus();
  }
  std::printf("%-64s  %-20s %7s %10s\n", "scene_id", "name", "images", "live_peers");
  for (const v1::SceneListing& scene : response.scenes()) {
    std::printf("%-64s  %-20s %7u %10u\n", scene.scene_id().c_str(), scene.name().c_str(),
                scene.images(), scene.live_peers());
  }
  return absl::OkStatus();
}

void AddScenesCommand(CLI::App& app) {
  auto flags = std::make_shared<ScenesFlags>();
  CLI::App* cmd = app.add_subcommand(
      "scenes", "List the scenes a tracker knows: id, name, images and live peers.");
  cmd->add_option("--tracker", flags->tracker, kTrackerFlagHelp)->capture_default_str();
  cmd->add_option("--timeout-ms", flags->timeout_ms, "Deadline of the call")->capture_default_str();
  cmd->callback([flags] { Finish(RunScenes(*flags)); });
}

// ---- ibr swarm ----------------------------------------------------------------

struct SwarmIssueFlags {
  std::string ca;
  std::string role;
  std::string name;
  std::vector<std::string> dns;
  std::vector<std::string> ips;
  bool localhost = false;
  std::string out;
  int days = 825;
};

absl::Status RunSwarmIssue(const SwarmIssueFlags& flags) {
  IssueOptions options;
  options.ca = flags.ca;
  IBR_ASSIGN_OR_RETURN(options.role, ParseSwarmRole(flags.role));
  options.name = flags.name;
  options.dns = flags.dns;
  options.ips = flags.ips;
  options.loopback = flags.localhost;
  options.out = flags.out;
  options.days = flags.days;
  IBR_RETURN_IF_ERROR(IssueIdentity(options));
  std::printf("issued '%s' (%s) in %s: node.key (0600), node.crt, ca.crt; use --tls %s\n",
              flags.name.c_str(), flags.role.c_str(), flags.out.c_str(), flags.out.c_str());
  return absl::OkStatus();
}

void AddSwarmCommand(CLI::App& app) {
  CLI::App* swarm = app.add_subcommand(
      "swarm",
      "A swarm's identities (docs/security.md): a CA, and a key and certificate per\n"
      "tracker, origin, peer and viewer, for --tls.");
  swarm->require_subcommand(1);
  auto out = std::make_shared<std::string>();
  CLI::App* init = swarm->add_subcommand(
      "init",
      "Create a swarm CA (ECDSA P-256): OUT/ca.key (0600, keep it off the nodes) and "
      "OUT/ca.crt.");
  init->add_option("--out", *out, "CA directory")->required();
  init->callback([out] {
    const absl::Status status = CreateSwarmCa(*out);
    if (status.ok()) std::printf("swarm CA in %s (ca.key, ca.crt)\n", out->c_str());
    Finish(status);
  });
  auto flags = std::make_shared<SwarmIssueFlags>();
  CLI::App* issue = swarm->add_subcommand(
      "issue",
      "Issue a key and certificate signed by the CA: subject CN=NAME, OU=ROLE; subjectAltName\n"
      "NAME and what --dns, --ip and --localhost add, nothing else. Writes OUT/node.key\n"
      "(0600), OUT/node.crt and OUT/ca.crt: the directory to pass as --tls.");
  issue->add_option("--ca", flags->ca, "CA directory (`ibr swarm init`)")->required();
  issue->add_option("--role", flags->role, "tracker, origin, peer or viewer")->required();
  issue->add_option("--name", flags->name, "Name: the peer id under TLS ([a-z0-9-])")->required();
  issue->add_option("--dns", flags->dns, "subjectAltName DNS names (repeatable)");
  issue->add_option("--ip", flags->ips, "subjectAltName IP addresses (repeatable)");
  issue->add_flag("--localhost", flags->localhost,
                  "Also localhost, 127.0.0.1 and ::1: for a tracker or origin that clients on its\n"
                  "own machine dial by a loopback address");
  issue->add_option("--days", flags->days, "Validity")->capture_default_str();
  issue->add_option("--out", flags->out, "Identity directory to write")->required();
  issue->callback([flags] { Finish(RunSwarmIssue(*flags)); });
  auto revoke_ca = std::make_shared<std::string>();
  auto revoke_certs = std::make_shared<std::vector<std::string>>();
  CLI::App* revoke = swarm->add_subcommand(
      "revoke",
      "Revoke certificates: adds each CERT (a node.crt the CA issued) to CA/crl.pem, a\n"
      "revocation list signed by the CA, keeping the ones revoked before. Copy crl.pem into\n"
      "each node's --tls directory beside ca.crt and restart the node: trackers then refuse\n"
      "writes from those certificates, peers their Replicate, clients a tracker that presents\n"
      "one, and a node whose own certificate is listed does not start.");
  revoke->add_option("--ca", *revoke_ca, "CA directory (`ibr swarm init`)")->required();
  revoke->add_option("cert", *revoke_certs, "node.crt files to revoke")->required();
  revoke->callback([revoke_ca, revoke_certs] {
    const std::vector<std::filesystem::path> certs(revoke_certs->begin(), revoke_certs->end());
    const absl::StatusOr<int> listed = RevokeIdentities(*revoke_ca, certs);
    if (listed.ok()) {
      std::printf(
          "%s: %d certificate(s) revoked in all; copy it into every node's --tls "
          "directory\n",
          (std::filesystem::path(*revoke_ca) / kCrlFile).c_str(), *listed);
    }
    Finish(listed.status());
  });
}

}  // namespace

void AddNetworkCommands(CLI::App& app) {
  AddSwarmCommand(app);
  AddTrackerCommand(app);
  AddPeerCommand(app);
  AddFetchCommand(app);
  AddScenesCommand(app);
  AddHealthCommand(app);
}

}  // namespace ibr
