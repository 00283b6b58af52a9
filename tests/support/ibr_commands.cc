#include "tests/support/ibr_commands.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "common/fs.h"

namespace ibr::testing {
namespace fs = std::filesystem;

CommandResult RunIbr(const std::string& args) { return RunCommand(IbrBinary() + " " + args); }

CommandResult SynthCorridor(const fs::path& out, int width, int height) {
  return RunIbr(absl::StrCat("scene synth --preset corridor --width ", width, " --height ", height,
                             " --supersample 1 --out ", out.string()));
}

CommandResult ImportScene(const fs::path& source, const fs::path& out, const std::string& flags) {
  return RunIbr(absl::StrCat("scene import ", source.string(), " --out ", out.string(),
                             flags.empty() ? "" : " ", flags));
}

CommandResult RenderTargets(const fs::path& scene, const fs::path& out) {
  const std::string s = scene.string();
  return RunIbr(absl::StrCat("render --scene ", s, " --targets ", s, "/targets/sparse",
                             " --ground-truth ", s, "/targets/images --out ", out.string()));
}

absl::StatusOr<ImportedAndRendered> ImportAndRenderTargets(const fs::path& source,
                                                           const fs::path& out,
                                                           const fs::path& render,
                                                           const std::string& flags) {
  const CommandResult import = ImportScene(source, out, flags);
  if (import.exit_code != 0) {
    return absl::InternalError(
        absl::StrCat("ibr scene import exited ", import.exit_code, ": ", import.output));
  }
  const CommandResult rendered = RenderTargets(out, render);
  if (rendered.exit_code != 0) {
    return absl::InternalError(
        absl::StrCat("ibr render exited ", rendered.exit_code, ": ", rendered.output));
  }
  absl::StatusOr<std::string> csv = ReadFile(render / "render.csv");
  if (!csv.ok()) return csv.status();
  return ImportedAndRendered{import.output, *std::move(csv)};
}

}  // namespace ibr::testing
