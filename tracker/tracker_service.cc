#include "tracker/tracker_service.h"

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "common/address.h"
#include "common/status.h"
#include "proto/raw_unary.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "scene/scene.h"

namespace ibr {
namespace {

// A scene id as the log shows it: its first 12 hex digits, like a short git
// hash (and never a whole unchecked request field).
std::string ShortId(const std::string& scene_id) { return scene_id.substr(0, 12); }

// A request's scene id must be one (the manifest's SHA-256, 64 lowercase hex
// digits) before it reaches the store, where it is part of keys: an id like
// "ID:leases" would otherwise name another scene's records.
grpc::Status CheckSceneId(const std::string& scene_id, const char* rpc) {
  if (IsSha256Hex(scene_id)) return grpc::Status::OK;
  return {grpc::StatusCode::INVALID_ARGUMENT,
          absl::StrCat(rpc, ": scene_id '", ClipForMessage(scene_id, 16),
                       "' is not a scene id (the manifest's SHA-256: 64 lowercase hex digits)")};
}

// Who may write (docs/security.md). Over TLS a write needs a client
// certificate of the swarm: the caller is its name, and only an origin
// publishes or announces as ROLE_ORIGIN. Without TLS (dev mode, loopback only)
// there are no identities: the announcer is the peer_id it gives, and
// publishers are anonymous.
struct Writer {
  grpc::Status status;  // not OK: refuse the call with it
  bool secure = false;
  std::string name;  // the certificate's name; empty in dev mode
  std::string role;
};

Writer WriterOf(const grpc::ServerContextBase& context, const char* rpc) {
  Writer writer;
  writer.secure = SecureCall(context);
  if (!writer.secure) return writer;
  std::optional<CallerIdentity> caller = CallerOf(context);
  if (!caller.has_value()) {
    writer.status = {grpc::StatusCode::UNAUTHENTICATED,
                     absl::StrCat(rpc,
                                  " needs a client certificate of the swarm (--tls DIR "
                                  "with node.crt from `ibr swarm issue`)")};
    return writer;
  }
  if (caller->revoked) {
    writer.status = RevokedStatus(*caller, rpc);
    return writer;
  }
  writer.name = caller->name;
  writer.role = caller->role;
  return writer;
}

// Under TLS the peer id is the certificate's name; a request naming another
// is refused (empty: the certificate's).
grpc::Status PeerIdOf(const Writer& writer, const std::string& requested, const char* rpc,
                      std::string* peer_id) {
  *peer_id = requested;
  if (!writer.secure) return grpc::Status::OK;
  if (!requested.empty() && requested != writer.name) {
    return {grpc::StatusCode::PERMISSION_DENIED,
            absl::StrCat(rpc, ": peer_id '", ClipForMessage(requested),
                         "' is not the caller's certificate name '", writer.name, "'")};
  }
  *peer_id = writer.name;
  return grpc::Status::OK;
}

// A raw callback rpc's answer, given at once (AnswerRaw): `rpc`'s function
// called on the parsed request.
template <typename Request, typename Response>
grpc::ServerUnaryReactor* Answer(grpc::CallbackServerContext* context, const grpc::ByteBuffer* raw,
                                 grpc::ByteBuffer* out, const char* name, TrackerService* service,
                                 grpc::Status (TrackerService::*rpc)(grpc::ServerContextBase*,
                                                                     const Request*, Response*)) {
  return AnswerRaw<Request, Response>(context, raw, out, name,
                                      [&](const Request* request, Response* response) {
                                        return (service->*rpc)(context, request, response);
                                      });
}

}  // namespace

v1::Role ToProto(PeerRole role) {
  switch (role) {
    case PeerRole::kOrigin:
      return v1::ROLE_ORIGIN;
    case PeerRole::kViewer:
      return v1::ROLE_VIEWER;
    case PeerRole::kPeer:
      break;
  }
  return v1::ROLE_PEER;
}

PeerRole FromProto(v1::Role role) {
  switch (role) {
    case v1::ROLE_ORIGIN:
      return PeerRole::kOrigin;
    case v1::ROLE_VIEWER:
      return PeerRole::kViewer;
    default:
      return PeerRole::kPeer;
  }
}

TrackerService::TrackerService(Directory* directory) : directory_(*directory) {}

grpc::Status TrackerService::PublishScene(grpc::ServerContextBase* context,
                                          const v1::PublishSceneRequest* request,
                                          v1::PublishSceneResponse* response) {
  auto answer = [&](const grpc::Status& status) {
    VLOG(1) << "PublishScene '" << request->manifest().name().substr(0, 64) << "' by "
            << context->peer() << ": "
            << (status.ok() ? ShortId(response->scene_id()) : FromGrpc(status).ToString());
    return status;
  };
  const Writer writer = WriterOf(*context, "PublishScene");
  if (!writer.status.ok()) return answer(writer.status);
  if (writer.secure && writer.role != "origin") {
    return answer({grpc::StatusCode::PERMISSION_DENIED,
                   absl::StrCat("PublishScene: only an origin publishes; '", writer.name, "' is a ",
                                ClipForMessage(writer.role, 16))});
  }
  absl::StatusOr<SceneManifest> manifest = ManifestFromProto(request->manifest());
  if (!manifest.ok()) {
    return answer(ToGrpc(Annotate(manifest.status(), "PublishScene: manifest")));
  }
  std::vector<ImageId> ids;
  for (const ReferenceImage& image : manifest->images) ids.push_back(image.id);
  absl::StatusOr<std::string> id = directory_.Publish(manifest->name, SerializeManifest(*manifest),
                                                      ids, request->scene_id(), writer.name);
  if (!id.ok()) return answer(ToGrpc(Annotate(id.status(), "PublishScene")));
  response->set_scene_id(*id);
  return answer(grpc::Status::OK);
}

grpc::Status TrackerService::GetScene(grpc::ServerContextBase* context,
                                      const v1::GetSceneRequest* request,
                                      v1::GetSceneResponse* response) {
  auto answer = [&](const grpc::Status& status) {
    VLOG(1) << "GetScene "
            << (request->scene_case() == v1::GetSceneRequest::kName
                    ? absl::StrCat("'", request->name().substr(0, 64), "'")
                    : ShortId(request->scene_id()))
            << " by " << context->peer() << ": " << FromGrpc(status);
    return status;
  };
  std::string id = request->scene_id();
  if (request->scene_case() == v1::GetSceneRequest::kName) {
    absl::StatusOr<std::vector<SceneListing>> listings = directory_.ListScenes();
    if (!listings.ok()) return answer(ToGrpc(Annotate(listings.status(), "GetScene")));
    int matches = 0;
    for (const SceneListing& listing : *listings) {
      if (listing.name != request->name()) continue;
      id = listing.scene_id;
      ++matches;
    }
    if (matches == 0) {
      return answer(
          {grpc::StatusCode::NOT_FOUND, absl::StrCat("GetScene: no scene published with name '",
                                                     ClipForMessage(request->name()), "'")});
    }
    if (matches > 1) {
      return answer({grpc::StatusCode::FAILED_PRECONDITION,
                     absl::StrCat("GetScene: ", matches, " scenes are named '",
                                  ClipForMessage(request->name()), "'; ask by scene_id")});
    }
  } else if (request->scene_case() != v1::GetSceneRequest::kSceneId) {
    return answer({grpc::StatusCode::INVALID_ARGUMENT, "GetScene: set scene_id or name"});
  } else if (grpc::Status s = CheckSceneId(id, "GetScene"); !s.ok()) {
    return answer(s);
  }
  absl::StatusOr<std::string> bytes = directory_.GetManifest(id);
  if (!bytes.ok()) return answer(ToGrpc(Annotate(bytes.status(), "GetScene")));
  response->set_scene_id(id);
  if (!response->mutable_manifest()->ParseFromString(*bytes)) {
    return answer({grpc::StatusCode::INTERNAL, "GetScene: stored manifest does not parse"});
  }
  return answer(grpc::Status::OK);
}

grpc::Status TrackerService::Announce(grpc::ServerContextBase* context,
                                      const v1::AnnounceRequest* request,
                                      v1::AnnounceResponse* response) {
  const Writer writer = WriterOf(*context, "Announce");
  if (!writer.status.ok()) return writer.status;
  Announcement a;
  if (grpc::Status s = PeerIdOf(writer, request->peer_id(), "Announce", &a.peer_id); !s.ok()) {
    return s;
  }
  if (writer.secure && request->role() == v1::ROLE_ORIGIN && writer.role != "origin") {
    return {grpc::StatusCode::PERMISSION_DENIED,
            absl::StrCat("Announce: only an origin announces ROLE_ORIGIN; '", writer.name,
                         "' is a ", ClipForMessage(writer.role, 16))};
  }
  if (grpc::Status s = CheckSceneId(request->scene_id(), "Announce"); !s.ok()) return s;
  a.scene_id = request->scene_id();
  a.address = request->address();
  a.role = FromProto(request->role());
  a.load = request->load();
  a.held.reserve(request->held_image_ids_size());
  for (uint32_t id : request->held_image_ids()) a.held.push_back(ImageId(id));
  const absl::Status status = directory_.Announce(a, writer.name);
  VLOG(1) << "Announce of " << a.held.size() << " images of scene " << ShortId(a.scene_id)
          << " by peer '" << a.peer_id.substr(0, 64) << "' at " << a.address.substr(0, 64)
          << ", load " << a.load << ": " << status;
  if (!status.ok()) return ToGrpc(Annotate(status, "Announce"));
  response->set_lease_ttl_ms(absl::ToInt64Milliseconds(directory_.settings().lease_ttl));
  response->set_announce_interval_ms(
      absl::ToInt64Milliseconds(directory_.settings().announce_interval));
  return grpc::Status::OK;
}

grpc::Status TrackerService::Leave(grpc::ServerContextBase* context,
                                   const v1::LeaveRequest* request, v1::LeaveResponse*) {
  const Writer writer = WriterOf(*context, "Leave");
  if (!writer.status.ok()) return writer.status;
  std::string peer_id;
  if (grpc::Status s = PeerIdOf(writer, request->peer_id(), "Leave", &peer_id); !s.ok()) return s;
  if (grpc::Status s = CheckSceneId(request->scene_id(), "Leave"); !s.ok()) return s;
  VLOG(1) << "Leave of scene " << ShortId(request->scene_id()) << " by peer '"
          << peer_id.substr(0, 64) << "'";
  return ToGrpc(Annotate(directory_.Leave(request->scene_id(), peer_id), "Leave"));
}

grpc::Status TrackerService::ListScenes(grpc::ServerContextBase* context,
                                        const v1::ListScenesRequest*,
                                        v1::ListScenesResponse* response) {
  absl::StatusOr<std::vector<SceneListing>> listings = directory_.ListScenes();
  if (!listings.ok()) return ToGrpc(Annotate(listings.status(), "ListScenes"));
  for (const SceneListing& listing : *listings) {
    v1::SceneListing* out = response->add_scenes();
    out->set_scene_id(listing.scene_id);
    out->set_name(listing.name);
    out->set_images(listing.images);
    out->set_live_peers(listing.live_peers);
  }
  VLOG(1) << "ListScenes by " << context->peer() << ": " << response->scenes_size() << " scenes";
  return grpc::Status::OK;
}

grpc::Status TrackerService::Locate(grpc::ServerContextBase* context,
                                    const v1::LocateRequest* request,
                                    v1::LocateResponse* response) {
  if (grpc::Status s = CheckSceneId(request->scene_id(), "Locate"); !s.ok()) return s;
  std::vector<ImageId> ids;
  ids.reserve(request->image_ids_size());
  for (uint32_t id : request->image_ids()) ids.push_back(ImageId(id));
  auto holders = directory_.Locate(request->scene_id(), ids);
  VLOG(1) << "Locate of " << ids.size() << " images of scene " << ShortId(request->scene_id())
          << " by " << context->peer() << ": " << holders.status();
  if (!holders.ok()) return ToGrpc(Annotate(holders.status(), "Locate"));
  for (ImageId id : ids) {
    v1::Location* location = response->add_locations();
    location->set_image_id(id.value());
    for (const Holder& holder : (*holders)[id]) {
      v1::Holder* out = location->add_holders();
      out->set_peer_id(holder.peer_id);
      out->set_address(holder.address);
      out->set_role(ToProto(holder.role));
      out->set_load(holder.load);
      out->set_last_seen_unix_ms(absl::ToUnixMillis(holder.last_seen));
    }
  }
  return grpc::Status::OK;
}

grpc::ServerUnaryReactor* TrackerService::PublishScene(grpc::CallbackServerContext* context,
                                                       const grpc::ByteBuffer* request,
                                                       grpc::ByteBuffer* response) {
  return Answer<v1::PublishSceneRequest, v1::PublishSceneResponse>(
      context, request, response, "PublishScene", this, &TrackerService::PublishScene);
}

grpc::ServerUnaryReactor* TrackerService::GetScene(grpc::CallbackServerContext* context,
                                                   const grpc::ByteBuffer* request,
                                                   grpc::ByteBuffer* response) {
  return Answer<v1::GetSceneRequest, v1::GetSceneResponse>(context, request, response, "GetScene",
                                                           this, &TrackerService::GetScene);
}

grpc::ServerUnaryReactor* TrackerService::Announce(grpc::CallbackServerContext* context,
                                                   const grpc::ByteBuffer* request,
                                                   grpc::ByteBuffer* response) {
  return Answer<v1::AnnounceRequest, v1::AnnounceResponse>(context, request, response, "Announce",
                                                           this, &TrackerService::Announce);
}

grpc::ServerUnaryReactor* TrackerService::Leave(grpc::CallbackServerContext* context,
                                                const grpc::ByteBuffer* request,
                                                grpc::ByteBuffer* response) {
  return Answer<v1::LeaveRequest, v1::LeaveResponse>(context, request, response, "Leave", this,
                                                     &TrackerService::Leave);
}

grpc::ServerUnaryReactor* TrackerService::ListScenes(grpc::CallbackServerContext* context,
                                                     const grpc::ByteBuffer* request,
                                                     grpc::ByteBuffer* response) {
  return Answer<v1::ListScenesRequest, v1::ListScenesResponse>(
      context, request, response, "ListScenes", this, &TrackerService::ListScenes);
}

grpc::ServerUnaryReactor* TrackerService::Locate(grpc::CallbackServerContext* context,
                                                 const grpc::ByteBuffer* request,
                                                 grpc::ByteBuffer* response) {
  return Answer<v1::LocateRequest, v1::LocateResponse>(context, request, response, "Locate", this,
                                                       &TrackerService::Locate);
}

}  // namespace ibr
