#include "tests/support/ibr_commands.h"

#include "absl/strings/str_cat.h"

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

}  // namespace ibr::testing
