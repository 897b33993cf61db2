// The `evo` commands: a table of Command entries, one per subcommand, grouped
// by file (commands_*.cc), and what they share.
#ifndef EVO_CLIENT_CLI_COMMANDS_H_
#define EVO_CLIENT_CLI_COMMANDS_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "client/cli/args.h"
#include "client/evo_client.h"

namespace evo::cli {

struct Command;

// What a command runs with: the global flags and the connection.
struct Context {
  std::string server;                     // --server / EVO_SERVER
  std::string token;                      // --token / EVO_TOKEN
  std::string tls_ca;                     // --tls-ca (empty: plaintext)
  bool json = false;                      // --json
  std::optional<absl::Duration> timeout;  // --timeout (0: no deadline)
  bool stdout_is_tty = false;
  client::EvoClient* client = nullptr;
  client::CallCanceller* canceller = nullptr;  // fired by a caught Ctrl-C
  const Command* command = nullptr;            // the one running

  // Options for a unary call or a trace download: --timeout, else 60 s.
  client::CallOptions Call() const;
  // Options for evolve/watch streams: --timeout, else no deadline.
  client::CallOptions StreamCall() const;
};

struct Command {
  absl::string_view path;      // "population create"
  absl::string_view synopsis;  // flags and arguments after the path
  absl::string_view summary;   // one line for the command list
  std::vector<FlagSpec> flags;
  int (*run)(Context& ctx, Args& args);
};

std::vector<Command> PopulationCommands();  // commands_population.cc
std::vector<Command> GenomeCommands();      // commands_genome.cc
std::vector<Command> EvolveCommands();      // commands_evolve.cc
std::vector<Command> SessionCommands();     // commands_session.cc
std::vector<Command> GalleryCommands();     // commands_gallery.cc
std::vector<Command> OtherCommands();  // commands_other.cc: eval, trace, status

// The physics flags shared by eval and population create: --physics 1|2,
// --strength S, --power P and --upright F into `settings` (errors in
// args.status()).
void ReadPhysicsFlags(Args& args, v1::SimulationSettings* settings);

// --fitness-path FILE (path_file.h) for a figure of `species`, whose
// dimensions it asks the server (ListSpecies); nothing without the flag.
// INVALID_ARGUMENT for a bad file or an unknown species (a usage error);
// the RPC's own error otherwise.
absl::StatusOr<std::optional<v1::FitnessPath>> ReadFitnessPathFlag(
    Context& ctx, Args& args, const std::string& species);

// Every command, in the order `evo --help` lists them.
const std::vector<Command>& AllCommands();

// "usage: evo [global flags] PATH SYNOPSIS".
std::string CommandUsage(const Command& command);

// "evo: message" and the running command's usage on stderr; kExitUsage.
int UsageFailure(const Context& ctx, const absl::Status& status);

// Writes `contents` to `path` (replacing it). An error names the file.
absl::Status WriteFile(const std::string& path, absl::string_view contents);

}  // namespace evo::cli

#endif  // EVO_CLIENT_CLI_COMMANDS_H_
