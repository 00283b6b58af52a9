#ifndef IBR_COMMON_FS_H_
#define IBR_COMMON_FS_H_

#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace ibr {

// The status for a file operation on `path` that failed with `err` (an errno
// value): "PATH: WHAT: REASON". NOT_FOUND for ENOENT, PERMISSION_DENIED for
// EACCES, EPERM and EROFS, RESOURCE_EXHAUSTED "no space left on device" for
// ENOSPC and EDQUOT (a full disk, not an I/O error), INTERNAL otherwise.
absl::Status FileError(const std::filesystem::path& path, absl::string_view what, int err);
absl::Status FileError(const std::filesystem::path& path, absl::string_view what,
                       const std::error_code& ec);

// Reads a whole file. NOT_FOUND names the path when it does not exist.
absl::StatusOr<std::string> ReadFile(const std::filesystem::path& path);

// Creates `dir` and its parents; INTERNAL names it when that fails.
absl::Status CreateDirectories(const std::filesystem::path& dir);

// Writes `data` to a temporary file in the same directory, then renames it over
// `path`, so that a reader never sees a half-written file.
absl::Status WriteFileAtomic(const std::filesystem::path& path, absl::string_view data);

// Whether `path` is `dir` or lies under it, each made absolute and its
// symbolic links resolved as far as it exists.
bool IsWithin(const std::filesystem::path& path, const std::filesystem::path& dir);

// A directory built in a temporary place beside its final path and renamed into
// position by Commit(). If Commit() is never reached (an error on the way), the
// destructor removes the temporary directory: a failed write leaves nothing.
// A process killed on the way (kill -9) cannot run the destructor; its staging
// directory carries a marker file (kStagingMarkerName, with the writer's pid),
// and the next Create for the same final path removes every staging directory
// of that path whose marker names a process that is gone. A directory without
// the marker is never touched, whatever its name.
inline constexpr char kStagingMarkerName[] = ".ibr-staging";

class StagingDir {
 public:
  // Removes stale staging directories of `final_path` (see above), then
  // creates `<final_path>.tmp-XXXXXX` with its marker. Fails if the parent
  // cannot be created, and FAILED_PRECONDITION where `final_path` holds the
  // working directory (`--out .`): replacing it would delete what the user
  // works in.
  static absl::StatusOr<StagingDir> Create(const std::filesystem::path& final_path);

  StagingDir(StagingDir&& other) noexcept;
  StagingDir& operator=(StagingDir&&) = delete;
  StagingDir(const StagingDir&) = delete;
  ~StagingDir();

  // Where to write the contents.
  const std::filesystem::path& path() const { return staging_path_; }

  // Removes the marker and moves the staged directory to its final path. An existing final path is
  // replaced only when `replace` is true (it is first moved aside, then removed);
  // otherwise ALREADY_EXISTS names it.
  absl::Status Commit(bool replace);

 private:
  StagingDir(std::filesystem::path final_path, std::filesystem::path staging_path)
      : final_path_(std::move(final_path)), staging_path_(std::move(staging_path)) {}

  std::filesystem::path final_path_;
  std::filesystem::path staging_path_;  // empty once committed or moved from
};

}  // namespace ibr

#endif  // IBR_COMMON_FS_H_
