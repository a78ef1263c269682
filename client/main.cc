// mocast: the command-line tool. See `mocast --help`.
#include "CLI/CLI.hpp"
#include "client/commands.h"

int main(int argc, char** argv) {
  CLI::App app{
      "mocast: motion-capture streaming, compression and quality tools.\n"
      "Run `mocast COMMAND --help` for the options of a command."};
  app.require_subcommand(1);
  mocast::client::AddInfoCommand(app);
  mocast::client::AddCompareCommand(app);
  mocast::client::AddExperimentCommand(app);
  mocast::client::AddAnalyzeCommand(app);
  mocast::client::AddEncodeCommand(app);
  mocast::client::AddDecodeCommand(app);
  mocast::client::AddIngestCommand(app);
  mocast::client::AddPlayCommand(app);
  mocast::client::AddMonitorCommand(app);
  mocast::client::AddStreamsCommand(app);
  mocast::client::AddHealthCommand(app);

  mocast::client::AddTokenCommand(app);
  CLI11_PARSE(app, argc, argv);
  return mocast::client::CommandResult();
}
