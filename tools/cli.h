#ifndef IBR_TOOLS_CLI_H_
#define IBR_TOOLS_CLI_H_

#include <CLI/CLI.hpp>
#include <functional>

namespace ibr {

// What `ibr` and `ibrd` share: the process set-up (malloc tuning, glog),
// the global options (-v), parsing, and the exit code of the command that ran.
// `add_commands` registers the binary's subcommands on the app.
int RunCommandLine(int argc, char** argv, const char* description,
                   const std::function<void(CLI::App&)>& add_commands);

}  // namespace ibr

#endif  // IBR_TOOLS_CLI_H_
