// `mocast monitor --server ADDR [--once] [--stream NAME] [--groups]
// [--seconds S]`: a live table of the server's streams and the quality of
// their tiers (client/monitor.h).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "client/grpc_channel.h"
#include "client/monitor.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "motion/status_macros.h"

namespace mocast::client {
namespace {

struct MonitorArgs {
  std::string server;
  ChannelSecurity security;
  std::string stream;
  bool once = false;
  bool per_group = false;
  std::optional<double> seconds;
};

// The live streams (only `only` when it is set and live).
absl::StatusOr<std::vector<v1::StreamStats>> ListStreams(
    v1::MotionService::Stub& stub, const MonitorArgs& args) {
  grpc::ClientContext context;
  context.set_deadline(DeadlineAfter(kUnaryCallTimeout));
  v1::ListStreamsResponse response;
  RETURN_IF_ERROR(
      FromGrpcStatus(stub.ListStreams(&context, {}, &response),
                     absl::StrCat("list streams at ", args.server)));
  std::vector<v1::StreamStats> streams;
  for (const v1::StreamStats& s : response.streams()) {
    if (args.stream.empty() || s.stream() == args.stream) streams.push_back(s);
  }
  return streams;
}

std::string Title(const MonitorArgs& args, size_t streams) {
  const std::time_t now = std::time(nullptr);
  char clock[32];
  std::strftime(clock, sizeof clock, "%H:%M:%S", std::localtime(&now));
  return absl::StrCat("mocast monitor  ", args.server, "  ", clock, "  ",
                      streams, streams == 1 ? " stream" : " streams", "\n");
}

absl::Status RunOnce(v1::MotionService::Stub& stub, const MonitorArgs& args) {
  std::vector<v1::StreamStats> streams;
  if (args.stream.empty()) {
    ASSIGN_OR_RETURN(streams, ListStreams(stub, args));
  } else {
    grpc::ClientContext context;
    context.set_deadline(DeadlineAfter(kUnaryCallTimeout));
    v1::GetStreamStatsRequest request;
    request.set_stream(args.stream);
    v1::StreamStats stats;
    RETURN_IF_ERROR(FromGrpcStatus(
        stub.GetStreamStats(&context, request, &stats),
        absl::StrCat("stats of '", args.stream, "' at ", args.server)));
    streams.push_back(std::move(stats));
  }
  std::fputs(FormatStatsTable(streams, args.per_group).c_str(), stdout);
  return absl::OkStatus();
}

absl::Status RunLive(v1::MotionService::Stub& stub, const MonitorArgs& args) {
  InstallStopSignalHandlers();
  const bool terminal = isatty(STDOUT_FILENO) == 1;
  StatsWatchers watchers(&stub, 1.0);
  const auto start = std::chrono::steady_clock::now();
  auto next = start;
  while (!StopRequested()) {
    ASSIGN_OR_RETURN(std::vector<v1::StreamStats> streams,
                     ListStreams(stub, args));
    std::vector<std::string> names;
    for (const v1::StreamStats& s : streams) names.push_back(s.stream());
    watchers.Track(names);
    // The latest WatchStats message of each stream; ListStreams' own copy
    // until the first one arrives.
    for (v1::StreamStats& s : streams) {
      if (std::optional<v1::StreamStats> latest = watchers.Latest(s.stream())) {
        s = *std::move(latest);
      }
    }
    std::string frame = absl::StrCat(Title(args, streams.size()),
                                     FormatStatsTable(streams, args.per_group));
    if (terminal) {
      // Home, clear to the end of the screen, then the table.
      std::fputs(absl::StrCat("\x1b[H\x1b[J", frame).c_str(), stdout);
    } else {
      std::fputs(absl::StrCat(frame, "\n").c_str(), stdout);
    }
    std::fflush(stdout);

    next += std::chrono::seconds(1);
    if (args.seconds.has_value() &&
        next - start > std::chrono::duration<double>(*args.seconds)) {
      break;
    }
    while (!StopRequested() && std::chrono::steady_clock::now() < next) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  return absl::OkStatus();
}

absl::Status RunMonitor(const MonitorArgs& args) {
  if (args.seconds.has_value() &&
      !(std::isfinite(*args.seconds) && *args.seconds > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--seconds must be positive, got ", *args.seconds));
  }
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::Channel> channel,
                   ConnectToServer(args.server, args.security));
  std::unique_ptr<v1::MotionService::Stub> stub =
      v1::MotionService::NewStub(channel);
  return args.once ? RunOnce(*stub, args) : RunLive(*stub, args);
}

}  // namespace

void AddMonitorCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "monitor",
      "A live table of the server's streams, refreshed each second: per rate "
      "tier the target and measured bit rate, subscribers, PSNR and VPSNR of "
      "the whole stream over the server's window and since the start, and "
      "frames skipped by slow subscribers. Redraws in place on a terminal, "
      "appends tables otherwise. Ends on SIGINT or after --seconds.");
  static MonitorArgs args;
  AddServerOption(cmd, &args.server);
  AddSecurityOptions(cmd, &args.security);
  cmd->add_flag("--once", args.once,
                "Print one table (from ListStreams, or GetStreamStats with "
                "--stream) and exit");
  cmd->add_option("--stream", args.stream, "Show only this stream");
  cmd->add_flag("--groups", args.per_group,
                "Add a row per joint group under each tier");
  cmd->add_option("--seconds", args.seconds, "Stop after S seconds");
  cmd->callback([] {
    if (absl::Status status = RunMonitor(args); !status.ok()) {
      std::fprintf(stderr, "mocast monitor: %s\n", status.ToString().c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
