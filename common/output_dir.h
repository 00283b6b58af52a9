#ifndef IBR_COMMON_OUTPUT_DIR_H_
#define IBR_COMMON_OUTPUT_DIR_H_

#include <filesystem>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/fs.h"

namespace ibr {

// A command's output directory (`--out`): each run writes into a staging
// directory beside it (StagingDir) and replaces the previous run's whole at
// Commit(), so that no file of an earlier run survives beside the new ones. The
// committed directory carries kOutputMarkerName (the command that wrote it); an
// existing directory without it is someone else's and is refused unless forced.
inline constexpr char kOutputMarkerName[] = ".ibr-output";

class OutputDir {
 public:
  // Accepts a `final_path` that is absent, empty or a previous ibr output (of
  // any command); otherwise FAILED_PRECONDITION naming it and --force, unless
  // `force`. A file at `final_path` is refused even with `force`. `command`
  // ("bench cache") goes into the marker.
  static absl::StatusOr<OutputDir> Create(const std::filesystem::path& final_path,
                                          std::string command, bool force);

  OutputDir(OutputDir&& other) noexcept = default;
  OutputDir& operator=(OutputDir&&) = delete;

  // Where to write the contents until Commit.
  const std::filesystem::path& path() const { return staging_.path(); }
  // Where the contents will be.
  const std::filesystem::path& final_path() const { return final_path_; }

  // Carries `relative` (a file or directory) of the previous output, where
  // there is one, into the new one: a cache a run keeps (the demo's scene).
  // Hard links, so that the previous output stays whole should this run fail;
  // the files must be replaced by rename, never written in place.
  absl::Status Keep(const std::filesystem::path& relative);

  // Writes the marker and renames the staged directory over the final path.
  absl::Status Commit();

 private:
  OutputDir(StagingDir staging, std::filesystem::path final_path, std::string command)
      : staging_(std::move(staging)),
        final_path_(std::move(final_path)),
        command_(std::move(command)) {}

  StagingDir staging_;
  std::filesystem::path final_path_;
  std::string command_;
};

}  // namespace ibr

#endif  // IBR_COMMON_OUTPUT_DIR_H_
