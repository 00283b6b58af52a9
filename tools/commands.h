#ifndef IBR_TOOLS_COMMANDS_H_
#define IBR_TOOLS_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "absl/status/status.h"

namespace ibr {

// `ibr scene synth | import-colmap | info | shard`.
void AddSceneCommands(CLI::App& app);
// `ibr render`.
void AddRenderCommand(CLI::App& app);
// `ibr eval`.
void AddEvalCommand(CLI::App& app);
// `ibr bench cache | render | transport`.
void AddBenchCommands(CLI::App& app);
// `ibr tracker`, `ibr peer`, `ibr fetch`, `ibr health`.
void AddNetworkCommands(CLI::App& app);
// `ibr view`, `ibr demo`.
void AddViewCommands(CLI::App& app);

// Records the outcome of the command that ran: prints a failed status as
// "ibr: error: <message>" on stderr.
void Finish(const absl::Status& status);
// 0 after success, 1 after a failed command.
int ExitCode();

}  // namespace ibr

#endif  // IBR_TOOLS_COMMANDS_H_
