// `mocast streams --server ADDR`: the live streams of a server (name,
// frames ingested, subscribers, tiers).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "client/grpc_channel.h"
#include "client/monitor.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "motion/status_macros.h"

namespace mocast::client {
namespace {

absl::Status RunStreams(const std::string& server,
                        const ChannelSecurity& security) {
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::Channel> channel,
                   ConnectToServer(server, security));
  std::unique_ptr<v1::MotionService::Stub> stub =
      v1::MotionService::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(DeadlineAfter(kUnaryCallTimeout));
  v1::ListStreamsResponse response;
  RETURN_IF_ERROR(FromGrpcStatus(stub->ListStreams(&context, {}, &response),
                                 absl::StrCat("list streams at ", server)));
  const std::vector<v1::StreamStats> streams(response.streams().begin(),
                                             response.streams().end());
  std::fputs(FormatStreamList(streams).c_str(), stdout);
  return absl::OkStatus();
}

}  // namespace

void AddStreamsCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "streams",
      "List the live streams of mocastd: name, frames ingested, "
      "subscribers and the target rates of its tiers.");
  static std::string server;
  static ChannelSecurity security;
  AddServerOption(cmd, &server);
  AddSecurityOptions(cmd, &security);
  cmd->callback([] {
    if (absl::Status status = RunStreams(server, security); !status.ok()) {
      std::fprintf(stderr, "mocast streams: %s\n", status.ToString().c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
