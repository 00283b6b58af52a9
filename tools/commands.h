#ifndef IBR_TOOLS_COMMANDS_H_
#define IBR_TOOLS_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>

#include <initializer_list>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/string_view.h"
#include "common/output_dir.h"
#include "common/status.h"

namespace ibr {

// `ibr scene synth | import-colmap | info | shard`.
void AddSceneCommands(CLI::App& app);
// `ibr render`.
void AddRenderCommand(CLI::App& app);
// `ibr path`.
void AddPathCommand(CLI::App& app);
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
// A flag of `cmd` renamed: its old spelling, with a value or without, is
// refused with an error that names the new one ("--window is now
// --sweep-window in `ibr render`"), not taken for an unknown option. Hidden
// from the help and from the suggestions after a typo.
void AddRenamedFlag(CLI::App* cmd, const std::string& old_name, const std::string& new_name);

// A library's error names the options field it is about (libraries know no
// flags); the command that maps its flags onto those fields names the flag
// instead: each `field` in the message is replaced by its `flag` (an empty
// flag drops a prefix such as "SceneDepthOptions.depth: ").
inline absl::Status InTermsOfFlags(
    const absl::Status& status,
    std::initializer_list<std::pair<absl::string_view, absl::string_view>> flag_of_field) {
  if (status.ok()) return status;
  std::string message(status.message());
  for (const auto& [field, flag] : flag_of_field) {
    message = absl::StrReplaceAll(message, {{field, flag}});
  }
  return absl::Status(status.code(), message);
}

// Runs `write` on a staging directory for a command's --out and, when it
// succeeds, puts it in place of the previous run's whole (OutputDir: someone
// else's directory only with `force`); prints where the results are.
inline absl::Status WriteOutputDir(
    const std::filesystem::path& out, const std::string& command, bool force,
    const std::function<absl::Status(const std::filesystem::path& dir)>& write) {
  IBR_ASSIGN_OR_RETURN(OutputDir dir, OutputDir::Create(out, command, force));
  IBR_RETURN_IF_ERROR(write(dir.path()));
  IBR_RETURN_IF_ERROR(dir.Commit());
  std::cout << "ibr " << command << ": results in " << out.string() << "\n";
  return absl::OkStatus();
}

// The help of every --tracker flag: one meaning across commands.
inline constexpr const char* kTrackerFlagHelp =
    "Tracker address, host:port; several, comma-separated (A,B), are tried in turn: trackers "
    "that share one --store redis://... give the same answers, and a client fails over to the "
    "next when one does not answer";

// The --force flag of a command that writes an --out directory.
inline void AddForceFlag(CLI::App* cmd, bool* force) {
  cmd->add_flag("--force", *force,
                "Replace --out even if it exists and is not a previous ibr output (each run "
                "replaces its output whole)");
}

}  // namespace ibr

#endif  // IBR_TOOLS_COMMANDS_H_
