#include "common/fs.h"

#include <glog/logging.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "common/status.h"

namespace ibr {
namespace fs = std::filesystem;

absl::Status FileError(const fs::path& path, absl::string_view what, int err) {
  if (err == ENOSPC || err == EDQUOT) {
    return absl::ResourceExhaustedError(
        absl::StrCat(path.string(), ": ", what, ": no space left on device"));
  }
  std::string message = absl::StrCat(path.string(), ": ", what, ": ", std::strerror(err));
  if (err == ENOENT) return absl::NotFoundError(message);
  if (err == EACCES || err == EPERM || err == EROFS) return absl::PermissionDeniedError(message);
  return absl::InternalError(message);
}

absl::Status FileError(const fs::path& path, absl::string_view what, const std::error_code& ec) {
  if (ec.category() == std::system_category() || ec.category() == std::generic_category()) {
    return FileError(path, what, ec.value());
  }
  return absl::InternalError(absl::StrCat(path.string(), ": ", what, ": ", ec.message()));
}

namespace {

absl::Status ErrnoError(absl::string_view what, const fs::path& path, int err) {
  return FileError(path, what, err);
}

}  // namespace

absl::StatusOr<std::string> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return ErrnoError("cannot open for reading", path, errno);
  std::ostringstream contents;
  contents << in.rdbuf();
  if (in.bad()) return ErrnoError("read failed", path, errno);
  return std::move(contents).str();
}

absl::Status CreateDirectories(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return FileError(dir, "cannot create", ec);
  return absl::OkStatus();
}

absl::Status WriteFileAtomic(const fs::path& path, absl::string_view data) {
  std::string temp = absl::StrCat(path.string(), ".tmp-XXXXXX");
  int fd = mkstemp(temp.data());
  if (fd < 0) return ErrnoError("cannot create a temporary file beside", path, errno);
  fchmod(fd, 0644);  // mkstemp's 0600 would make every output private
  const char* p = data.data();
  size_t left = data.size();
  while (left > 0) {
    ssize_t n = write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      close(fd);
      unlink(temp.c_str());
      return ErrnoError("write failed", path, err);
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  // A full disk may show only here (delayed allocation): close even when the
  // fsync failed, and report the first error.
  int err = fsync(fd) != 0 ? errno : 0;
  if (close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    unlink(temp.c_str());
    return ErrnoError("flush failed", path, err);
  }
  if (rename(temp.c_str(), path.c_str()) != 0) {
    int err = errno;
    unlink(temp.c_str());
    return ErrnoError("rename into position failed", path, err);
  }
  return absl::OkStatus();
}

namespace {

// The pid in a staging directory's marker, or 0 when there is no readable
// marker (then the directory is not ours to remove).
pid_t MarkerPid(const fs::path& dir) {
  std::ifstream in(dir / kStagingMarkerName);
  std::string word;
  long pid = 0;
  if (!(in >> word >> pid) || word != "pid" || pid <= 0) return 0;
  return static_cast<pid_t>(pid);
}

// Staging directories of `target` (its name, ".tmp-", six characters, as
// mkdtemp makes them) left by a process that is gone.
void RemoveStaleStagingDirs(const fs::path& target) {
  const std::string prefix = target.filename().string() + ".tmp-";
  std::error_code ec;
  for (fs::directory_iterator it(target.parent_path(), ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() != prefix.size() + 6 || name.compare(0, prefix.size(), prefix) != 0) continue;
    std::error_code type_ec;
    if (it->is_symlink(type_ec) || !it->is_directory(type_ec)) continue;
    const pid_t pid = MarkerPid(it->path());
    if (pid == 0 || pid == getpid() || kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code remove_ec;
    fs::remove_all(it->path(), remove_ec);
    LOG(INFO) << it->path().string() << ": removed the staging directory of a run (pid " << pid
              << ") that did not finish";
  }
}

}  // namespace

bool IsWithin(const fs::path& path, const fs::path& dir) {
  auto resolved = [](const fs::path& p) {
    std::error_code ec;
    fs::path r = fs::weakly_canonical(fs::absolute(p), ec);
    if (ec) r = fs::absolute(p).lexically_normal();
    if (r.filename().empty() && r != r.root_path()) r = r.parent_path();
    return r;
  };
  const fs::path p = resolved(path), d = resolved(dir);
  return std::mismatch(d.begin(), d.end(), p.begin(), p.end()).first == d.end();
}

absl::StatusOr<StagingDir> StagingDir::Create(const fs::path& final_path) {
  fs::path target = fs::absolute(final_path).lexically_normal();
  if (target.filename().empty()) target = target.parent_path();
  std::error_code ec;
  if (const fs::path cwd = fs::current_path(ec); !ec && IsWithin(cwd, target)) {
    return absl::FailedPreconditionError(absl::StrCat(
        final_path.string(), ": holds the working directory ", cwd.string(),
        ", which writing this output would replace; choose another output directory"));
  }
  fs::create_directories(target.parent_path(), ec);
  if (ec) return FileError(target.parent_path(), "cannot create directory", ec);
  RemoveStaleStagingDirs(target);
  std::string temp = absl::StrCat(target.string(), ".tmp-XXXXXX");
  if (mkdtemp(temp.data()) == nullptr) {
    return ErrnoError("cannot create a temporary directory beside", target, errno);
  }
  StagingDir staging(target, fs::path(temp));
  IBR_RETURN_IF_ERROR(
      WriteFileAtomic(staging.path() / kStagingMarkerName, absl::StrCat("pid ", getpid(), "\n")));
  return staging;
}

StagingDir::StagingDir(StagingDir&& other) noexcept
    : final_path_(std::move(other.final_path_)), staging_path_(std::move(other.staging_path_)) {
  other.staging_path_.clear();
}

StagingDir::~StagingDir() {
  if (staging_path_.empty()) return;
  std::error_code ignored;
  fs::remove_all(staging_path_, ignored);
}

absl::Status StagingDir::Commit(bool replace) {
  std::error_code ec;
  const bool exists = fs::exists(final_path_, ec);
  if (exists && !replace) {
    return absl::AlreadyExistsError(
        absl::StrCat(final_path_.string(), ": already exists (pass --force to replace it)"));
  }
  // The marker is the staging directory's, not part of the result. Should the
  // rename fail, the destructor still removes the directory.
  fs::remove(staging_path_ / kStagingMarkerName, ec);
  if (ec) return FileError(staging_path_ / kStagingMarkerName, "cannot remove", ec);
  fs::path aside;
  if (exists) {
    aside = absl::StrCat(staging_path_.string(), ".old");
    fs::rename(final_path_, aside, ec);
    if (ec) {
      return absl::InternalError(
          absl::StrCat(final_path_.string(), ": cannot move aside: ", ec.message()));
    }
  }
  fs::rename(staging_path_, final_path_, ec);
  if (ec) {
    std::string reason = ec.message();
    if (!aside.empty()) fs::rename(aside, final_path_, ec);  // put the old one back
    return absl::InternalError(
        absl::StrCat(final_path_.string(), ": cannot rename into position: ", reason));
  }
  staging_path_.clear();
  if (!aside.empty()) fs::remove_all(aside, ec);
  return absl::OkStatus();
}

}  // namespace ibr
