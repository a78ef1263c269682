// The subcommands of the `mocast` tool. Each Add*Command registers its
// subcommand, options and callback on `app`; the callback prints to stdout,
// reports errors on stderr and sets the process exit code through
// CommandResult.
#ifndef MOCAST_CLIENT_COMMANDS_H_
#define MOCAST_CLIENT_COMMANDS_H_

#include "CLI/CLI.hpp"

namespace mocast::client {

// Exit code of the command that ran: 0 on success, 1 on a runtime error
// (bad file, bad data), 2 on a usage error (left to CLI11).
int& CommandResult();

void AddInfoCommand(CLI::App& app);
void AddCompareCommand(CLI::App& app);
void AddExperimentCommand(CLI::App& app);
void AddAnalyzeCommand(CLI::App& app);
void AddEncodeCommand(CLI::App& app);
void AddDecodeCommand(CLI::App& app);
void AddIngestCommand(CLI::App& app);
void AddPlayCommand(CLI::App& app);
void AddMonitorCommand(CLI::App& app);
void AddStreamsCommand(CLI::App& app);
void AddHealthCommand(CLI::App& app);

void AddTokenCommand(CLI::App& app);

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_COMMANDS_H_
