// `ibr`: every command. The command line is mapped onto the libraries'
// options structs in tools/ and nowhere else.
#include "common/wait_policy.h"
#include "tools/cli.h"
#include "tools/commands.h"

// OpenMP's threads sleep when they wait unless the user names a policy: run
// before any library's constructor, this may execute the binary again with
// OMP_WAIT_POLICY set (common/wait_policy.h).
[[gnu::section(".preinit_array"),
  gnu::used]] static void (*const kFairWaitPolicy)(int, char**, char**) = ibr::UseFairWaitPolicy;

int main(int argc, char** argv) {
  return ibr::RunCommandLine(
      argc, argv,
      "ibr: peer-to-peer image-based rendering.\n"
      "Reference photographs with their camera calibration are spread over peers; a viewer\n"
      "fetches the most useful ones and renders novel views on the CPU: by warping the depth\n"
      "maps a scene ships, or by epipolar search where it ships none.\n"
      "Run `ibr <command> --help` for the options of each command.",
      [](CLI::App& app) {
        ibr::AddSceneCommands(app);
        ibr::AddRenderCommand(app);
        ibr::AddPathCommand(app);
        ibr::AddEvalCommand(app);
        ibr::AddBenchCommands(app);
        ibr::AddNetworkCommands(app);
        ibr::AddViewCommands(app);
      });
}
