#include "common/output_dir.h"

#include <sys/stat.h>

#include <system_error>

#include "absl/strings/str_cat.h"
#include "common/status.h"

namespace ibr {

namespace fs = std::filesystem;

absl::StatusOr<OutputDir> OutputDir::Create(const fs::path& final_path, std::string command,
                                            bool force) {
  std::error_code ec;
  const fs::file_status status = fs::status(final_path, ec);
  if (fs::exists(status) && !fs::is_directory(status)) {
    return absl::FailedPreconditionError(
        absl::StrCat(final_path.string(), ": is a file, not an output directory"));
  }
  if (fs::is_directory(status) && !force && !fs::is_empty(final_path, ec) &&
      !fs::exists(final_path / kOutputMarkerName, ec)) {
    return absl::FailedPreconditionError(absl::StrCat(
        final_path.string(), ": exists and is not an ibr output directory (no ", kOutputMarkerName,
        "); choose another --out, or pass --force to replace it whole"));
  }
  IBR_ASSIGN_OR_RETURN(StagingDir staging, StagingDir::Create(final_path));
  // mkdtemp makes it 0700; an output is as readable as any directory the
  // user makes (the umask's).
  const mode_t mask = umask(0);
  umask(mask);
  fs::permissions(staging.path(), static_cast<fs::perms>(0777 & ~mask), ec);
  if (ec) return FileError(staging.path(), "cannot set permissions", ec);
  return OutputDir(std::move(staging), final_path, std::move(command));
}

absl::Status OutputDir::Keep(const fs::path& relative) {
  const fs::path from = final_path_ / relative;
  std::error_code ec;
  if (!fs::exists(from, ec)) return absl::OkStatus();
  const fs::path to = path() / relative;
  fs::create_directories(to.parent_path(), ec);
  if (ec) return FileError(to.parent_path(), "cannot create", ec);
  fs::copy(from, to, fs::copy_options::recursive | fs::copy_options::create_hard_links, ec);
  if (ec) {
    // Another file system under `from` (a bind mount): copy instead.
    fs::remove_all(to, ec);
    fs::copy(from, to, fs::copy_options::recursive, ec);
    if (ec) return FileError(from, "cannot carry into the new output", ec);
  }
  return absl::OkStatus();
}

absl::Status OutputDir::Commit() {
  IBR_RETURN_IF_ERROR(
      WriteFileAtomic(path() / kOutputMarkerName, absl::StrCat("written by ibr ", command_, "\n")));
  return staging_.Commit(/*replace=*/true);
}

}  // namespace ibr
