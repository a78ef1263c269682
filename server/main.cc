// mocastd: the mocast streaming server. Flags: mocastd --help.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/time/time.h"
#include "server/mocast_server.h"
#include "server/server_config.h"

int main(int argc, char** argv) {
  mocast::server::ServerConfig config;
  CLI::App app{
      "mocastd: streams motion capture. Publishers send a skeleton and "
      "frames; the server encodes every stream per joint group at rate "
      "tiers, fans the packets out to subscribers and measures their "
      "quality (PSNR, VPSNR), reported by GetStreamStats, WatchStats and "
      "the Prometheus endpoint. gRPC health checking and reflection are "
      "enabled. SIGINT or SIGTERM stops it: subscribers get UNAVAILABLE "
      "after their queued frames, within --shutdown-grace. SIGHUP reloads "
      "the --auth-tokens file."};
  mocast::server::AddServerFlags(&app, &config);
  CLI11_PARSE(app, argc, argv);

  // Every thread started from here on (gRPC's, the HTTP server's) inherits
  // the mask, so the signals reach only the sigwait below.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto server = mocast::server::MocastServer::Start(config);
  if (!server.ok()) {
    std::fprintf(stderr, "mocastd: %s\n",
                 std::string(server.status().message()).c_str());
    return 1;
  }
  std::printf("mocastd listening on %s\n", (*server)->address().c_str());
  if (!(*server)->metrics_url().empty()) {
    std::printf("metrics on %s\n", (*server)->metrics_url().c_str());
  }
  if (!(*server)->web_url().empty()) {
    std::printf("web viewer on %s\n", (*server)->web_url().c_str());
  }
  for (const std::string& warning :
       mocast::server::AuthWarnings(config.auth, config.listen)) {
    std::fprintf(stderr, "mocastd: warning: %s\n", warning.c_str());
  }
  std::fflush(stdout);

  int signal_number = 0;
  // SIGHUP reloads the token file (a bad one keeps the old tokens); SIGINT
  // and SIGTERM stop.
  while (sigwait(&signals, &signal_number) == 0 && signal_number == SIGHUP) {
    const auto reloaded = (*server)->ReloadAuthTokens();
    if (reloaded.ok()) {
      std::printf(
          "mocastd: SIGHUP: reloaded the token file: grants %zu, calls "
          "ended %zu\n",
          reloaded->grants, reloaded->calls_ended);
      std::fflush(stdout);
    } else {
      std::fprintf(stderr, "mocastd: SIGHUP: %s (nothing changed)\n",
                   std::string(reloaded.status().message()).c_str());
    }
  }
  std::printf("mocastd: signal %d, shutting down\n", signal_number);
  std::fflush(stdout);
  (*server)->Shutdown(absl::Seconds(config.shutdown_grace_s));
  return 0;
}
