// `ibrd`: the daemon subset of `ibr` (tracker, peer, fetch, health), linked
// without OpenCV or OpenMP so that a node's image carries no image stack.
#include "tools/cli.h"
#include "tools/commands.h"

int main(int argc, char** argv) {
  return ibr::RunCommandLine(
      argc, argv,
      "ibrd: the daemons of ibr's peer-to-peer image-based rendering swarm.\n"
      "The tracker, peers and origins, and a fetcher; `ibr` has these and every other\n"
      "command. Run `ibrd <command> --help` for the options of each command.",
      [](CLI::App& app) { ibr::AddNetworkCommands(app); });
}
