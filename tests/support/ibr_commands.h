// The `ibr` commands that tests run again and again, typed as a user types
// them; each returns the command's exit status and output (RunCommand).
#ifndef IBR_TESTS_SUPPORT_IBR_COMMANDS_H_
#define IBR_TESTS_SUPPORT_IBR_COMMANDS_H_

#include <filesystem>
#include <string>

#include "absl/status/statusor.h"
#include "tests/support/test_support.h"

namespace ibr::testing {

// `ibr ARGS`, the binary under test (IbrBinary()).
CommandResult RunIbr(const std::string& args);

// `ibr scene synth --preset corridor` of `width` x `height` pixels with one
// sample a pixel, into `out`: 16 references and 8 held-out targets
// (out/targets/sparse, out/targets/images).
CommandResult SynthCorridor(const std::filesystem::path& out, int width, int height);

// `ibr scene import SOURCE --out OUT`, then `flags`.
CommandResult ImportScene(const std::filesystem::path& source, const std::filesystem::path& out,
                          const std::string& flags = "");

// `ibr render` of a scene's held-out targets (scene/targets/sparse), scored
// against their images (scene/targets/images), into `out`.
CommandResult RenderTargets(const std::filesystem::path& scene, const std::filesystem::path& out);

// ImportScene(source, out, flags), then RenderTargets(out, render): what the
// import printed and the render.csv the render wrote, or an error with the
// output of the command that failed.
struct ImportedAndRendered {
  std::string import_output;
  std::string render_csv;
};
absl::StatusOr<ImportedAndRendered> ImportAndRenderTargets(const std::filesystem::path& source,
                                                           const std::filesystem::path& out,
                                                           const std::filesystem::path& render,
                                                           const std::string& flags);

}  // namespace ibr::testing

#endif  // IBR_TESTS_SUPPORT_IBR_COMMANDS_H_
