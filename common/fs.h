#ifndef IBR_COMMON_FS_H_
#define IBR_COMMON_FS_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "absl/status/statusor.h"

namespace ibr {

// Reads a whole file. NOT_FOUND names the path when it does not exist.
absl::StatusOr<std::string> ReadFile(const std::filesystem::path& path);

// Creates `dir` and its parents; INTERNAL names it when that fails.
absl::Status CreateDirectories(const std::filesystem::path& dir);

// Writes `data` to a temporary file in the same directory, then renames it over
// `path`, so that a reader never sees a half-written file.
absl::Status WriteFileAtomic(const std::filesystem::path& path, absl::string_view data);

// A directory built in a temporary place beside its final path and renamed into
// position by Commit(). If Commit() is never reached (an error on the way), the
// destructor removes the temporary directory: a failed write leaves nothing.
class StagingDir {
 public:
  // Creates `<final_path>.tmp-XXXXXX`. Fails if the parent cannot be created.
  static absl::StatusOr<StagingDir> Create(const std::filesystem::path& final_path);

  StagingDir(StagingDir&& other) noexcept;
  StagingDir& operator=(StagingDir&&) = delete;
  StagingDir(const StagingDir&) = delete;
  ~StagingDir();

  // Where to write the contents.
  const std::filesystem::path& path() const { return staging_path_; }

  // Moves the staged directory to its final path. An existing final path is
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
