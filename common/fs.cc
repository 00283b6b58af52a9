#include "common/fs.h"

#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "absl/strings/str_cat.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

absl::Status ErrnoError(absl::string_view what, const fs::path& path, int err) {
  std::string message = absl::StrCat(path.string(), ": ", what, ": ", std::strerror(err));
  if (err == ENOENT) return absl::NotFoundError(message);
  if (err == EACCES || err == EPERM) return absl::PermissionDeniedError(message);
  return absl::InternalError(message);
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
  if (ec) return absl::InternalError(dir.string() + ": cannot create: " + ec.message());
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
  if (fsync(fd) != 0 || close(fd) != 0) {
    int err = errno;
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

absl::StatusOr<StagingDir> StagingDir::Create(const fs::path& final_path) {
  fs::path target = fs::absolute(final_path).lexically_normal();
  if (target.filename().empty()) target = target.parent_path();
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec) {
    return absl::PermissionDeniedError(absl::StrCat(
        target.parent_path().string(), ": cannot create directory: ", ec.message()));
  }
  std::string temp = absl::StrCat(target.string(), ".tmp-XXXXXX");
  if (mkdtemp(temp.data()) == nullptr) {
    return ErrnoError("cannot create a temporary directory beside", target, errno);
  }
  return StagingDir(target, fs::path(temp));
}

StagingDir::StagingDir(StagingDir&& other) noexcept
    : final_path_(std::move(other.final_path_)),
      staging_path_(std::move(other.staging_path_)) {
  other.staging_path_.clear();
}

StagingDir::~StagingDir() {
  if (staging_path_.empty()) return;
  std::error_code ignored;
  fs::remove_all(staging_path_, ignored);
}

absl::Status StagingDir::Commit(bool replace) {
  std::error_code ec;
  fs::path aside;
  if (fs::exists(final_path_, ec)) {
    if (!replace) {
      return absl::AlreadyExistsError(absl::StrCat(
          final_path_.string(), ": already exists (pass --force to replace it)"));
    }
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
