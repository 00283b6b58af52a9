#include "tools/cli.h"

#include <glog/logging.h>
#include <malloc.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/synchronization/mutex.h"
#include "proto/rpc.h"
#include "tools/commands.h"

namespace ibr {
namespace {

int exit_code = 0;

// Levenshtein distance, for the suggestion after an unknown command.
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t substitute = diagonal + (a[i - 1] == b[j - 1] ? 0 : 1);
      diagonal = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, substitute});
    }
  }
  return row[b.size()];
}

// The name closest to `word`: the one name it is a prefix of, the one name
// whose last hyphenated part(s) it is (`--window` for `--sweep-window`,
// `colmap` for `import-colmap`), or the nearest with at most a third of its
// letters wrong; "" when none is.
std::string Closest(const std::string& word, const std::vector<std::string>& names) {
  const std::string bare = word.substr(std::min(word.find_first_not_of('-'), word.size()));
  for (const bool prefix : {true, false}) {
    std::vector<std::string> matches;
    for (const std::string& name : names) {
      if (prefix ? name.starts_with(word) : !bare.empty() && name.ends_with("-" + bare)) {
        matches.push_back(name);
      }
    }
    if (matches.size() == 1) return matches.front();
  }
  std::string best;
  size_t best_distance = std::max<size_t>(1, word.size() / 3) + 1;
  for (const std::string& name : names) {
    const size_t distance = EditDistance(word, name);
    if (distance < best_distance) {
      best_distance = distance;
      best = name;
    }
  }
  return best;
}

std::string DidYouMean(const std::string& word, const std::vector<std::string>& names) {
  const std::string closest = Closest(word, names);
  return closest.empty() ? "" : absl::StrCat("; did you mean '", closest, "'?");
}

// The command that was given (`scene synth` in `ibr scene synth ...`), after
// parsing, and its name from the binary's on.
const CLI::App* GivenCommand(const CLI::App& app, std::string* name) {
  const CLI::App* command = &app;
  *name = command->get_name();
  while (!command->get_subcommands().empty()) {
    command = command->get_subcommands().front();
    absl::StrAppend(name, " ", command->get_name());
  }
  return command;
}

// "ibr: error: unknown command 'bogus' (commands: scene, render, ...)" when
// the first word after the options of a command that takes subcommands is
// none of them, else "". (CLI11 alone says only that a subcommand is required.)
std::string UnknownCommand(const CLI::App& app, int argc, char** argv) {
  const CLI::App* current = &app;
  std::string path;
  for (int i = 1; i < argc && !current->get_subcommands({}).empty(); ++i) {
    const std::string word = argv[i];
    if (!word.empty() && word[0] == '-') {
      // An option that takes a value (`--tls DIR`, here or in a parent the
      // subcommand falls through to): its value is no command.
      for (const CLI::App* app_or_parent = current; app_or_parent != nullptr;
           app_or_parent = app_or_parent->get_parent()) {
        const CLI::Option* option = app_or_parent->get_option_no_throw(word);
        if (option == nullptr) continue;
        if (option->get_items_expected_min() > 0 && word.find('=') == std::string::npos) ++i;
        break;
      }
      continue;
    }
    if (word.empty()) continue;
    const CLI::App* next = nullptr;
    std::vector<std::string> names;
    for (const CLI::App* sub : current->get_subcommands({})) {
      names.push_back(sub->get_name());
      if (sub->get_name() == word) next = sub;
    }
    if (next == nullptr) {
      return absl::StrCat("ibr: error: unknown command '", absl::StrCat(path, word), "' (",
                          path.empty() ? "commands" : path + "commands", ": ",
                          absl::StrJoin(names, ", "), ")", DidYouMean(word, names));
    }
    path += word + " ";
    current = next;
  }
  return "";
}

// `--help-all`: the help of `app` and of every command under it, depth first,
// each under a rule with its full name. (CLI11's own lists the options of the
// first level of commands only.)
void PrintHelpTree(const CLI::App& app, const std::string& parent, std::ostream& out) {
  const std::string name =
      parent.empty() ? app.get_name() : absl::StrCat(parent, " ", app.get_name());
  out << "==== " << name << " " << std::string(name.size() < 70 ? 70 - name.size() : 0, '=') << "\n"
      << app.help(parent) << "\n";
  for (const CLI::App* sub : app.get_subcommands({})) PrintHelpTree(*sub, name, out);
}

// The exit status of a command line that cannot be parsed.
constexpr int kUsageError = 2;

// What a parse error prints and returns: --help and --version as CLI11 does
// (status 0), any other as "ibr: error: WHAT" and kUsageError.
int UsageError(const CLI::App& app, const CLI::ParseError& e) {
  if (e.get_exit_code() == 0) return app.exit(e);
  std::cerr << "ibr: error: " << e.what() << "\n"
            << "Run with --help for more information.\n";
  return kUsageError;
}

// The commands that serve or dial the swarm (`ibr view` unless it flies a
// scene from disk): without --tls, dev mode.
bool IsNetworkCommand(const CLI::App& command) {
  const std::string& name = command.get_name();
  if (name == "view") {
    const CLI::Option* local = command.get_option_no_throw("--scene");
    return local == nullptr || local->count() == 0;
  }
  for (const char* network : {"tracker", "peer", "fetch", "health", "scenes"}) {
    if (name == network) return true;
  }
  return false;
}

}  // namespace

void AddRenamedFlag(CLI::App* cmd, const std::string& old_name, const std::string& new_name) {
  std::string command = cmd->get_name();
  for (const CLI::App* parent = cmd->get_parent(); parent != nullptr;
       parent = parent->get_parent()) {
    command = absl::StrCat(parent->get_name(), " ", command);
  }
  const std::string message = absl::StrCat(old_name, " is now ", new_name, " in `", command, "`");
  // CLI11 reports a failed option through an exception from its callback,
  // which RunCommandLine's parse turns into the message and an exit code.
  cmd->add_option_function<std::vector<std::string>>(
         old_name,
         [message](const std::vector<std::string>&) { throw CLI::ValidationError(message); })
      ->expected(0, 1)
      ->group("");
}

void Finish(const absl::Status& status) {
  if (status.ok()) return;
  std::cerr << "ibr: error: " << status.message() << "\n";
  exit_code = 1;
}

int ExitCode() { return exit_code; }

int RunCommandLine(int argc, char** argv, const char* description,
                   const std::function<void(CLI::App&)>& add_commands) {
  // Image transfers allocate and free buffers of hundreds of KB many times a
  // second; glibc's defaults give that memory back to the kernel at once and
  // fault it in again, which throttles loopback transfers at large chunk
  // sizes. Keep up to 64 MB of free heap instead.
  mallopt(M_MMAP_THRESHOLD, 8 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
  mallopt(M_TOP_PAD, 16 << 20);
  // Debian builds Abseil without NDEBUG, which leaves absl::Mutex's deadlock
  // detection on: every lock then updates one process-wide lock graph under
  // a global spinlock, which serialises a loaded tracker's Announce path. The
  // tests keep it (they do not come through here).
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = google::GLOG_WARNING;

  CLI::App app{description, std::filesystem::path(argv[0]).filename().string()};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print the help of every command");
  app.set_version_flag("--version", absl::StrCat(std::filesystem::path(argv[0]).filename().string(),
                                                 " ", IBR_VERSION, " (git ", IBR_GIT_COMMIT, ")"));
  // Options a subcommand does not know fall through to its parents, so the
  // global -v works before or after the command (`ibr -v peer`, `ibr peer -v`);
  // subcommands inherit this when they are added.
  app.fallthrough();
  int verbose = 0;
  app.add_flag("-v,--verbose", verbose,
               "More logging: -v lifecycle and per-request logs, -vv per chunk");
  // Transport security for every server and channel of the command
  // (docs/security.md); global like -v, so `ibr --tls DIR peer` and
  // `ibr peer --tls DIR` both work.
  std::string tls_dir;
  bool require_client_cert = false;
  app.add_option("--tls", tls_dir,
                 "Identity directory (ca.crt, node.crt, node.key from `ibr swarm issue`): every "
                 "server and channel uses TLS with this swarm's CA. Without it: loopback-only "
                 "dev mode, no identities");
  app.add_flag("--require-client-cert", require_client_cert,
               "With --tls: this command's servers refuse clients without a swarm certificate "
               "(reads included)");
  app.parse_complete_callback([&] {
    if (verbose > 0) FLAGS_minloglevel = google::GLOG_INFO;
    FLAGS_v = verbose;
    if (require_client_cert && tls_dir.empty()) {
      std::cerr << "ibr: error: --require-client-cert needs --tls DIR\n";
      std::exit(kUsageError);
    }
    if (!tls_dir.empty()) {
      if (absl::Status status = UseTls(tls_dir, require_client_cert); !status.ok()) {
        std::cerr << "ibr: error: --tls: " << status.message() << "\n";
        std::exit(kUsageError);
      }
    } else if (const std::vector<CLI::App*> chosen = app.get_subcommands();
               !chosen.empty() && IsNetworkCommand(*chosen.front())) {
      // Said at every start of a daemon or client, not only in its log.
      std::cerr << "ibr: warning: no --tls: dev mode. Loopback only and no identities: any "
                   "local process can announce as any peer, leave for it or take a scene's "
                   "name. A swarm runs with --tls DIR (docs/security.md)\n";
    }
  });
  add_commands(app);
  if (const std::string unknown = UnknownCommand(app, argc, argv); !unknown.empty()) {
    std::cerr << unknown << "\n";
    return kUsageError;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForAllHelp&) {
    // The tree of the command it was given to (`ibr scene --help-all`).
    std::string name;
    const CLI::App* command = GivenCommand(app, &name);
    const size_t own = command->get_name().size();
    PrintHelpTree(*command, name.size() > own ? name.substr(0, name.size() - own - 1) : "",
                  std::cout);
    return 0;
  } catch (const CLI::ExtrasError& e) {
    // An option no command on the way knows: the closest one that exists.
    const int code = UsageError(app, e);
    std::string name;
    std::vector<std::string> options;
    for (const CLI::App* command = GivenCommand(app, &name); command != nullptr;
         command = command->get_parent()) {
      for (const CLI::Option* option : command->get_options()) {
        if (option->get_group().empty()) continue;  // hidden: a renamed flag's old spelling
        for (const std::string& long_name : option->get_lnames()) {
          options.push_back("--" + long_name);
        }
      }
    }
    for (const std::string& extra : app.remaining(true)) {
      if (!extra.starts_with("--")) continue;
      const std::string closest = Closest(extra.substr(0, extra.find('=')), options);
      if (!closest.empty()) {
        std::cerr << "ibr: '" << extra << "' is no option of `" << name << "`; did you mean '"
                  << closest << "'?\n";
      }
    }
    return code;
  } catch (const CLI::ParseError& e) {
    return UsageError(app, e);
  }
  return ExitCode();
}

}  // namespace ibr
