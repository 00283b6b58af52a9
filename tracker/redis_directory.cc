#include "tracker/redis_directory.h"

#include <hiredis/hiredis.h>
#include <sys/time.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <cstring>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/address.h"
#include "common/fs.h"
#include "common/status.h"
#include "tracker/directory_errors.h"

namespace ibr {
namespace {

// The keys, all under "ibr:":
//   ibr:scenes                  set of scene ids
//   ibr:scene:ID                hash: name, owner, alive (us, the tracker's
//                               clock: published or folded-in lease ends), manifest
//   ibr:scene:ID:images         set of the manifest's image ids
//   ibr:scene:ID:peers          sorted set: peer id by last announce (us)
//   ibr:scene:ID:leases         hash: peer id -> {a: address, r: role, l: load, h: held}
//   ibr:scene:ID:img:IMAGE      set of the peers that announced IMAGE
//   ibr:bucket:IDENTITY         hash: tokens, last (us): the announce bucket
// Every script takes ARGV[1..4] = now (us), lease TTL (us), scene TTL (us),
// GC TTL (ms), then its own arguments. Numbers go into keys and commands
// through num(): Lua's own conversion keeps only 14 digits.
constexpr char kPrelude[] = R"lua(
local P = 'ibr:'
local now, lease_ttl, scene_ttl, gc_ms =
    tonumber(ARGV[1]), tonumber(ARGV[2]), tonumber(ARGV[3]), ARGV[4]
local function num(x) return string.format('%.0f', x) end
local function skey(id) return P .. 'scene:' .. id end
-- The end of a scene's life before its TTL: the later of its stored `alive`
-- and its latest lease's end, and the stored `alive`; nil when the scene is
-- not there.
local function alive_until(k)
  local stored = redis.call('HGET', k, 'alive')
  if not stored then return nil end
  stored = tonumber(stored)
  local last = redis.call('ZREVRANGE', k .. ':peers', 0, 0, 'WITHSCORES')
  if last[2] then return math.max(stored, tonumber(last[2]) + lease_ttl), stored end
  return stored, stored
end
local function live(k)
  local alive = alive_until(k)
  return alive ~= nil and now - alive <= scene_ttl
end
local function drop_lease(k, peer)
  local lease = redis.call('HGET', k .. ':leases', peer)
  if lease then
    for _, image in ipairs(cjson.decode(lease).h) do
      redis.call('SREM', k .. ':img:' .. image, peer)
    end
    redis.call('HDEL', k .. ':leases', peer)
  end
  redis.call('ZREM', k .. ':peers', peer)
end
-- As MemoryDirectory::ExpireScenes: fold lease ends into `alive`, drop the
-- scenes past their TTL with all their keys.
local function expire_scenes()
  for _, id in ipairs(redis.call('SMEMBERS', P .. 'scenes')) do
    local k = skey(id)
    local alive, stored = alive_until(k)
    if alive ~= nil and now - alive <= scene_ttl then
      if stored ~= alive then
        redis.call('HSET', k, 'alive', num(alive))
      end
    else
      for _, image in ipairs(redis.call('SMEMBERS', k .. ':images')) do
        redis.call('DEL', k .. ':img:' .. image)
      end
      redis.call('DEL', k, k .. ':images', k .. ':peers', k .. ':leases')
      redis.call('SREM', P .. 'scenes', id)
    end
  end
end
-- The first of ARGV[first..] that is not in the set `key`, or nil: one
-- SMISMEMBER per 1000 (unpack's stack limit), not one SISMEMBER each.
local function first_missing(key, first)
  for i = first, #ARGV, 1000 do
    local flags = redis.call('SMISMEMBER', key, unpack(ARGV, i, math.min(i + 999, #ARGV)))
    for j, flag in ipairs(flags) do
      if flag == 0 then return ARGV[i + j - 1] end
    end
  end
  return nil
end
-- Garbage collection only (Redis's clock): what a dead tracker left goes.
local function keep(k)
  for _, key in ipairs({k, k .. ':images', k .. ':peers', k .. ':leases'}) do
    redis.call('PEXPIRE', key, gc_ms)
  end
end
)lua";

// ARGV[5..]: id, name, owner, manifest, max scenes, max per owner, image ids...
constexpr char kPublish[] = R"lua(
local id, name, owner, manifest = ARGV[5], ARGV[6], ARGV[7], ARGV[8]
local max_scenes, max_owned = tonumber(ARGV[9]), tonumber(ARGV[10])
expire_scenes()
local k = skey(id)
if redis.call('EXISTS', k) == 1 then
  if now > tonumber(redis.call('HGET', k, 'alive')) then
    redis.call('HSET', k, 'alive', num(now))
  end
  keep(k)
  return {'ok'}
end
local ids = redis.call('SMEMBERS', P .. 'scenes')
local owned = 0
for _, other in ipairs(ids) do
  local f = redis.call('HMGET', skey(other), 'name', 'owner')
  if f[1] == name and f[2] ~= owner then return {'name'} end
  if f[2] == owner then owned = owned + 1 end
end
if #ids >= max_scenes then return {'full'} end
if owner ~= '' and owned >= max_owned then return {'quota'} end
redis.call('HSET', k, 'name', name, 'owner', owner, 'alive', num(now), 'manifest', manifest)
for i = 11, #ARGV do redis.call('SADD', k .. ':images', ARGV[i]) end
redis.call('SADD', P .. 'scenes', id)
keep(k)
return {'ok'}
)lua";

// ARGV[5..]: scene, peer, identity, rate, max peers, address, role, load, held...
constexpr char kAnnounce[] = R"lua(
local scene, peer, identity = ARGV[5], ARGV[6], ARGV[7]
local rate, max_peers = tonumber(ARGV[8]), tonumber(ARGV[9])
expire_scenes()
-- The identity's bucket: a burst of 2 s of announces, refilled at `rate`.
local bucket = P .. 'bucket:' .. identity
local tokens, last = 2 * rate, now
local b = redis.call('HMGET', bucket, 'tokens', 'last')
if b[1] then
  last = tonumber(b[2])
  tokens = math.min(2 * rate, tonumber(b[1]) + math.max(0, now - last) / 1e6 * rate)
end
local taken = tokens >= 1
if taken then tokens = tokens - 1 end
redis.call('HSET', bucket, 'tokens', string.format('%.17g', tokens), 'last', num(math.max(now, last)))
redis.call('PEXPIRE', bucket, gc_ms)
if not taken then return {'rate'} end
local k = skey(scene)
if redis.call('EXISTS', k) == 0 then return {'scene'} end
local missing = first_missing(k .. ':images', 13)
if missing then return {'image', missing} end
for _, dead in ipairs(redis.call('ZRANGEBYSCORE', k .. ':peers', '-inf', '(' .. num(now - lease_ttl))) do
  drop_lease(k, dead)
end
if not redis.call('ZSCORE', k .. ':peers', peer) and
    redis.call('ZCARD', k .. ':peers') >= max_peers then
  return {'peers'}
end
local held = {}
for i = 13, #ARGV do held[#held + 1] = ARGV[i] end
-- A renewal that holds what the lease held leaves the image sets as they
-- are; their GC TTLs (and the scene's) are refreshed once a quarter of it
-- (`g`, when they last were), not on every announce.
local refreshed = now
local old = redis.call('HGET', k .. ':leases', peer)
if old then
  old = cjson.decode(old)
  if old.g and now - old.g < gc_ms * 250 and #old.h == #held then
    refreshed = old.g
    for i = 1, #held do
      if old.h[i] ~= held[i] then refreshed = now break end
    end
  end
end
if refreshed == now then
  drop_lease(k, peer)
  for _, image in ipairs(held) do
    redis.call('SADD', k .. ':img:' .. image, peer)
    redis.call('PEXPIRE', k .. ':img:' .. image, gc_ms)
  end
  keep(k)
end
redis.call('HSET', k .. ':leases', peer, cjson.encode(
    {a = ARGV[10], r = tonumber(ARGV[11]), l = tonumber(ARGV[12]), h = held, g = refreshed}))
redis.call('ZADD', k .. ':peers', num(now), peer)
return {'ok'}
)lua";

// ARGV[5..]: scene, peer.
constexpr char kLeave[] = R"lua(
drop_lease(skey(ARGV[5]), ARGV[6])
return {'ok'}
)lua";

// ARGV[5]: scene. The manifest, or nil.
constexpr char kManifest[] = R"lua(
local k = skey(ARGV[5])
if not live(k) then return false end
return redis.call('HGET', k, 'manifest')
)lua";

// Flat: id, name, images, live peers, id, ...
constexpr char kList[] = R"lua(
local out = {}
for _, id in ipairs(redis.call('SMEMBERS', P .. 'scenes')) do
  local k = skey(id)
  if live(k) then
    out[#out + 1] = id
    out[#out + 1] = redis.call('HGET', k, 'name')
    out[#out + 1] = redis.call('SCARD', k .. ':images')
    out[#out + 1] = redis.call('ZCOUNT', k .. ':peers', num(now - lease_ttl), '+inf')
  end
end
return out
)lua";

// ARGV[5..]: scene, image ids... {'ok', per image: flat peer, address, role,
// load, last seen, peer, ...}, or an error tag.
constexpr char kLocate[] = R"lua(
local k = skey(ARGV[5])
if not live(k) then return {'scene'} end
local images = redis.call('SCARD', k .. ':images')
if #ARGV - 5 > images then return {'many', images} end
local missing = first_missing(k .. ':images', 6)
if missing then return {'image', missing} end
local out = {'ok'}
local holders = {}  -- peer -> its reply fields, or false when not live
for i = 6, #ARGV do
  local list = {}
  for _, peer in ipairs(redis.call('SMEMBERS', k .. ':img:' .. ARGV[i])) do
    if holders[peer] == nil then
      holders[peer] = false
      local seen = redis.call('ZSCORE', k .. ':peers', peer)
      local lease = redis.call('HGET', k .. ':leases', peer)
      if seen and lease and tonumber(seen) >= now - lease_ttl then
        lease = cjson.decode(lease)
        holders[peer] = {peer, lease.a, lease.r, lease.l, num(tonumber(seen))}
      end
    end
    if holders[peer] then
      for _, v in ipairs(holders[peer]) do list[#list + 1] = v end
    end
  end
  out[#out + 1] = list
end
return out
)lua";

const std::string& Source(int script) {
  static const std::array<std::string, 6> sources = {
      absl::StrCat(kPrelude, kPublish), absl::StrCat(kPrelude, kAnnounce),
      absl::StrCat(kPrelude, kLeave),   absl::StrCat(kPrelude, kManifest),
      absl::StrCat(kPrelude, kList),    absl::StrCat(kPrelude, kLocate)};
  return sources[script];
}

// Redis keys of a dead tracker's scenes outlive their use by this much of
// Redis's clock past the lease and scene TTLs.
constexpr absl::Duration kGcMargin = absl::Minutes(1);
constexpr size_t kMaxIdleConnections = 16;

std::string Text(const redisReply* reply) {
  if (reply == nullptr) return "";
  if (reply->type == REDIS_REPLY_STRING || reply->type == REDIS_REPLY_STATUS ||
      reply->type == REDIS_REPLY_ERROR) {
    return std::string(reply->str, reply->len);
  }
  if (reply->type == REDIS_REPLY_INTEGER) return absl::StrCat(reply->integer);
  return "";
}

int64_t Integer(const redisReply* reply) {
  if (reply->type == REDIS_REPLY_INTEGER) return reply->integer;
  int64_t value = 0;
  return absl::SimpleAtoi(Text(reply), &value) ? value : 0;
}

// The error tag a script answered with ({'tag', ...}); "" for none.
std::string Tag(const redisReply* reply) {
  return reply->type == REDIS_REPLY_ARRAY && reply->elements > 0 ? Text(reply->element[0]) : "";
}

ImageId ImageAt(const redisReply* reply, size_t index) {
  return ImageId(
      static_cast<uint32_t>(index < reply->elements ? Integer(reply->element[index]) : 0));
}

}  // namespace

void RedisDirectory::ReplyDeleter::operator()(redisReply* reply) const { freeReplyObject(reply); }

RedisDirectory::RedisDirectory(std::string store, Endpoint endpoint, DirectorySettings settings,
                               Clock clock)
    : Directory(settings, std::move(clock)),
      store_(std::move(store)),
      endpoint_(std::move(endpoint)) {}

RedisDirectory::~RedisDirectory() {
  absl::MutexLock lock(&mutex_);
  for (redisContext* context : idle_) redisFree(context);
}

absl::StatusOr<std::unique_ptr<RedisDirectory>> RedisDirectory::Open(const std::string& store,
                                                                     DirectorySettings settings,
                                                                     Clock clock) {
  Endpoint endpoint;
  const std::string shown = ShownStore(store);
  auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("store '", ClipForMessage(shown), "': ", why));
  };
  if (absl::StartsWith(store, "unix://")) {
    endpoint.socket_path = store.substr(7);
    if (!absl::StartsWith(endpoint.socket_path, "/")) {
      return bad("expected unix:///PATH/TO.sock (an absolute path)");
    }
  } else if (absl::StartsWith(store, "redis://") || absl::StartsWith(store, "rediss://")) {
    endpoint.tls = absl::StartsWith(store, "rediss://");
    std::string rest = store.substr(endpoint.tls ? 9 : 8);
    if (const size_t at = rest.rfind('@'); at != std::string::npos) {
      const std::string userinfo = rest.substr(0, at);
      rest = rest.substr(at + 1);
      const size_t colon = userinfo.find(':');
      if (colon == std::string::npos) {
        return bad("expected redis[s]://[USER]:PASSWORD@HOST:PORT (a ':' before the password)");
      }
      endpoint.user = userinfo.substr(0, colon);
      endpoint.password = userinfo.substr(colon + 1);
    }
    if (const size_t slash = rest.find('/'); slash != std::string::npos) {
      if (!absl::SimpleAtoi(rest.substr(slash + 1), &endpoint.db) || endpoint.db < 0) {
        return bad("the database after '/' is not a number >= 0");
      }
      rest.resize(slash);
    }
    const size_t colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0 ||
        !absl::SimpleAtoi(rest.substr(colon + 1), &endpoint.port) || endpoint.port < 1 ||
        endpoint.port > 65535) {
      return bad("expected redis[s]://[[USER]:PASSWORD@]HOST:PORT[/DB]");
    }
    endpoint.host = rest.substr(0, colon);
  } else {
    return bad(
        "expected redis://HOST:PORT[/DB], rediss://HOST:PORT[/DB] (TLS) or "
        "unix:///PATH/TO.sock");
  }
  if (endpoint.password.empty()) {
    if (const char* password = std::getenv("IBR_REDIS_PASSWORD"); password != nullptr) {
      endpoint.password = password;
    } else if (const char* file = std::getenv("IBR_REDIS_PASSWORD_FILE"); file != nullptr) {
      absl::StatusOr<std::string> read = ReadFile(file);
      if (!read.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("IBR_REDIS_PASSWORD_FILE: ", read.status().message()));
      }
      endpoint.password = std::string(absl::StripTrailingAsciiWhitespace(*read));
    }
    if (const char* user = std::getenv("IBR_REDIS_USER");
        user != nullptr && !endpoint.password.empty()) {
      endpoint.user = user;
    }
  }
  if (endpoint.tls) {
    endpoint.tls_files = settings.redis_tls;
    if (const char* file = std::getenv("IBR_REDIS_CA_FILE"); file != nullptr) {
      absl::StatusOr<std::string> read = ReadFile(file);
      if (!read.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("IBR_REDIS_CA_FILE: ", read.status().message()));
      }
      endpoint.tls_files.ca_pem = *read;
    }
    if (endpoint.tls_files.ca_pem.empty()) {
      return bad(
          "rediss:// needs the CA of Redis's certificate: the swarm's (--tls DIR) or "
          "IBR_REDIS_CA_FILE");
    }
  }
  // hiredis writes with write(2): a Redis that went away must be an error on
  // the call, not a SIGPIPE that ends the tracker.
  std::signal(SIGPIPE, SIG_IGN);
  std::unique_ptr<RedisDirectory> directory(
      new RedisDirectory(shown, std::move(endpoint), settings, std::move(clock)));
  IBR_ASSIGN_OR_RETURN(redisContext * context, directory->Acquire(/*fresh=*/true));
  for (int script = 0; script < kNumScripts; ++script) {
    Reply reply(static_cast<redisReply*>(
        redisCommand(context, "SCRIPT LOAD %b", Source(script).data(), Source(script).size())));
    if (reply == nullptr || reply->type != REDIS_REPLY_STRING) {
      const absl::Status status = directory->Unavailable(
          absl::StrCat("SCRIPT LOAD: ", reply ? Text(reply.get()) : context->errstr));
      redisFree(context);
      return status;
    }
    directory->shas_[script] = Text(reply.get());
  }
  directory->Release(context);
  return directory;
}

absl::Status RedisDirectory::Unavailable(const std::string& what) const {
  return absl::UnavailableError(absl::StrCat("the tracker's store at ", store_, ": ", what));
}

absl::StatusOr<redisContext*> RedisDirectory::Acquire(bool fresh) const {
  if (!fresh) {
    absl::MutexLock lock(&mutex_);
    if (!idle_.empty()) {
      redisContext* context = idle_.back();
      idle_.pop_back();
      return context;
    }
  }
  const timeval connect_timeout{1, 0};
  redisContext* context = nullptr;
  if (endpoint_.tls) {
    const absl::StatusOr<int> fd =
        ConnectRedisTls(endpoint_.host, endpoint_.port, endpoint_.tls_files, absl::Seconds(1));
    if (!fd.ok()) return Unavailable(std::string(fd.status().message()));
    context = redisConnectFd(*fd);
  } else if (endpoint_.socket_path.empty()) {
    context = redisConnectWithTimeout(endpoint_.host.c_str(), endpoint_.port, connect_timeout);
  } else {
    context = redisConnectUnixWithTimeout(endpoint_.socket_path.c_str(), connect_timeout);
  }
  if (context == nullptr || context->err != 0) {
    const std::string why = context ? context->errstr : "out of memory";
    redisFree(context);
    return Unavailable(absl::StrCat("cannot connect: ", why));
  }
  const timeval command_timeout{2, 0};
  redisSetTimeout(context, command_timeout);
  if (!endpoint_.password.empty()) {
    Reply reply(static_cast<redisReply*>(
        endpoint_.user.empty()
            ? redisCommand(context, "AUTH %b", endpoint_.password.data(), endpoint_.password.size())
            : redisCommand(context, "AUTH %b %b", endpoint_.user.data(), endpoint_.user.size(),
                           endpoint_.password.data(), endpoint_.password.size())));
    if (reply == nullptr || reply->type == REDIS_REPLY_ERROR) {
      // Redis's answer names no password ("WRONGPASS invalid username-password pair").
      const absl::Status status =
          Unavailable(absl::StrCat("AUTH: ", reply ? Text(reply.get()) : context->errstr));
      redisFree(context);
      return status;
    }
  }
  if (endpoint_.db != 0) {
    Reply reply(static_cast<redisReply*>(redisCommand(context, "SELECT %d", endpoint_.db)));
    if (reply == nullptr || reply->type == REDIS_REPLY_ERROR) {
      const absl::Status status = Unavailable(
          absl::StrCat("SELECT ", endpoint_.db, ": ", reply ? Text(reply.get()) : context->errstr));
      redisFree(context);
      return status;
    }
  }
  return context;
}

void RedisDirectory::Release(redisContext* context) const {
  absl::MutexLock lock(&mutex_);
  if (idle_.size() < kMaxIdleConnections) {
    idle_.push_back(context);
  } else {
    redisFree(context);
  }
}

absl::StatusOr<RedisDirectory::Reply> RedisDirectory::Eval(
    Script script, const std::vector<std::string>& args) const {
  auto run = [&](redisContext* context, const char* command, const std::string& body) {
    std::vector<const char*> argv = {command, body.data(), "0"};
    std::vector<size_t> lengths = {strlen(command), body.size(), 1};
    for (const std::string& arg : args) {
      argv.push_back(arg.data());
      lengths.push_back(arg.size());
    }
    return Reply(static_cast<redisReply*>(
        redisCommandArgv(context, static_cast<int>(argv.size()), argv.data(), lengths.data())));
  };
  // A pooled connection may have broken since its last use (Redis restarted):
  // the second try is on a new one.
  absl::Status failure;
  for (int attempt = 0; attempt < 2; ++attempt) {
    IBR_ASSIGN_OR_RETURN(redisContext * context, Acquire(/*fresh=*/attempt > 0));
    Reply reply = run(context, "EVALSHA", shas_[script]);
    if (reply != nullptr && reply->type == REDIS_REPLY_ERROR &&
        absl::StartsWith(Text(reply.get()), "NOSCRIPT")) {
      reply = run(context, "EVAL", Source(script));  // a Redis that lost its script cache
    }
    if (reply == nullptr) {
      failure = Unavailable(context->errstr);
      redisFree(context);
      continue;
    }
    Release(context);
    if (reply->type == REDIS_REPLY_ERROR) {
      return absl::InternalError(
          absl::StrCat("the tracker's store at ", store_,
                       " refused a script: ", ClipForMessage(Text(reply.get()))));
    }
    return reply;
  }
  return failure;
}

std::vector<std::string> RedisDirectory::Times() const {
  const DirectorySettings& s = settings();
  return {absl::StrCat(absl::ToUnixMicros(Now())),
          absl::StrCat(absl::ToInt64Microseconds(s.lease_ttl)),
          absl::StrCat(absl::ToInt64Microseconds(s.scene_ttl)),
          absl::StrCat(absl::ToInt64Milliseconds(s.lease_ttl + s.scene_ttl + kGcMargin))};
}

absl::StatusOr<std::string> RedisDirectory::PublishChecked(const std::string& id,
                                                           const std::string& name,
                                                           const std::string& manifest,
                                                           const std::vector<ImageId>& image_ids,
                                                           const std::string& owner) {
  std::vector<std::string> args = Times();
  for (std::string arg : {id, name, owner, manifest, absl::StrCat(settings().max_scenes),
                          absl::StrCat(settings().max_scenes_per_identity)}) {
    args.push_back(std::move(arg));
  }
  for (ImageId image : image_ids) args.push_back(absl::StrCat(image.value()));
  IBR_ASSIGN_OR_RETURN(Reply reply, Eval(kPublish, args));
  const std::string tag = Tag(reply.get());
  if (tag == "name") return directory_errors::NameTaken(name);
  if (tag == "full") return directory_errors::TrackerFull(settings().max_scenes);
  if (tag == "quota") {
    return directory_errors::QuotaFull(owner, settings().max_scenes_per_identity);
  }
  return id;
}

absl::Status RedisDirectory::AnnounceChecked(const Announcement& a, const std::string& identity) {
  std::vector<std::string> args = Times();
  for (std::string arg :
       {a.scene_id, a.peer_id, identity, absl::StrCat(settings().announces_per_second),
        absl::StrCat(settings().max_peers_per_scene), a.address,
        absl::StrCat(static_cast<int>(a.role)), absl::StrCat(a.load)}) {
    args.push_back(std::move(arg));
  }
  for (ImageId image : a.held) args.push_back(absl::StrCat(image.value()));
  IBR_ASSIGN_OR_RETURN(Reply reply, Eval(kAnnounce, args));
  const std::string tag = Tag(reply.get());
  if (tag == "rate") {
    return directory_errors::AnnounceRate(a.peer_id, settings().announces_per_second);
  }
  if (tag == "scene") return directory_errors::AnnounceUnknownScene(a.peer_id, a.scene_id);
  if (tag == "image") {
    return directory_errors::AnnounceImageNotInScene(a.peer_id, ImageAt(reply.get(), 1),
                                                     a.scene_id);
  }
  if (tag == "peers")
    return directory_errors::PeersFull(a.scene_id, settings().max_peers_per_scene);
  return absl::OkStatus();
}

absl::Status RedisDirectory::Leave(const std::string& scene_id, const std::string& peer_id) {
  std::vector<std::string> args = Times();
  args.push_back(scene_id);
  args.push_back(peer_id);
  return Eval(kLeave, args).status();
}

absl::StatusOr<std::string> RedisDirectory::GetManifest(const std::string& scene_id) const {
  std::vector<std::string> args = Times();
  args.push_back(scene_id);
  IBR_ASSIGN_OR_RETURN(Reply reply, Eval(kManifest, args));
  if (reply->type != REDIS_REPLY_STRING) return directory_errors::UnknownScene(scene_id);
  return Text(reply.get());
}

absl::StatusOr<std::vector<SceneListing>> RedisDirectory::ListScenes() const {
  IBR_ASSIGN_OR_RETURN(Reply reply, Eval(kList, Times()));
  std::vector<SceneListing> listings;
  for (size_t i = 0; reply->type == REDIS_REPLY_ARRAY && i + 3 < reply->elements; i += 4) {
    listings.push_back({Text(reply->element[i]), Text(reply->element[i + 1]),
                        static_cast<size_t>(Integer(reply->element[i + 2])),
                        static_cast<size_t>(Integer(reply->element[i + 3]))});
  }
  std::sort(listings.begin(), listings.end(),
            [](const SceneListing& a, const SceneListing& b) { return a.scene_id < b.scene_id; });
  return listings;
}

absl::StatusOr<std::map<ImageId, std::vector<Holder>>> RedisDirectory::Locate(
    const std::string& scene_id, const std::vector<ImageId>& image_ids) const {
  std::vector<std::string> args = Times();
  args.push_back(scene_id);
  for (ImageId image : image_ids) args.push_back(absl::StrCat(image.value()));
  IBR_ASSIGN_OR_RETURN(Reply reply, Eval(kLocate, args));
  const std::string tag = Tag(reply.get());
  if (tag == "scene") return directory_errors::UnknownScene(scene_id);
  if (tag == "many") {
    return directory_errors::LocateTooMany(
        image_ids.size(), static_cast<size_t>(ImageAt(reply.get(), 1).value()), scene_id);
  }
  if (tag == "image") {
    return directory_errors::LocateImageNotInScene(ImageAt(reply.get(), 1), scene_id);
  }
  if (tag != "ok" || reply->elements != image_ids.size() + 1) {
    return absl::InternalError(
        absl::StrCat("the tracker's store at ", store_, " answered Locate out of shape"));
  }
  std::map<ImageId, std::vector<Holder>> holders;
  for (size_t i = 0; i < image_ids.size(); ++i) {
    const redisReply* list = reply->element[i + 1];
    std::vector<Holder>& out = holders[image_ids[i]];
    out.clear();  // an id asked twice is listed once
    for (size_t j = 0; list->type == REDIS_REPLY_ARRAY && j + 4 < list->elements; j += 5) {
      out.push_back({Text(list->element[j]), Text(list->element[j + 1]),
                     static_cast<PeerRole>(Integer(list->element[j + 2])),
                     static_cast<uint32_t>(Integer(list->element[j + 3])),
                     absl::FromUnixMicros(Integer(list->element[j + 4]))});
    }
    std::sort(out.begin(), out.end(),
              [](const Holder& a, const Holder& b) { return a.peer_id < b.peer_id; });
  }
  return holders;
}

}  // namespace ibr
