// `mocast health --server ADDR [--service NAME]`: one grpc.health.v1
// Health/Check call, for container health checks and scripts. Prints the
// serving status; exits 0 only when it is SERVING.
//
// Debian ships no generated code for grpc/health/v1/health.proto, so the
// two one-field messages are written and read here with protobuf's coded
// streams through a generic stub:
//   message HealthCheckRequest { string service = 1; }
//   message HealthCheckResponse { ServingStatus status = 1; }  // an enum
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "client/commands.h"
#include "client/grpc_channel.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "google/protobuf/wire_format_lite.h"
#include "grpcpp/generic/generic_stub.h"
#include "motion/status_macros.h"

namespace mocast::client {
namespace {

constexpr char kCheckMethod[] = "/grpc.health.v1.Health/Check";

// HealthCheckResponse.ServingStatus, by number.
const char* ServingStatusName(uint64_t status) {
  switch (status) {
    case 0:
      return "UNKNOWN";
    case 1:
      return "SERVING";
    case 2:
      return "NOT_SERVING";
    case 3:
      return "SERVICE_UNKNOWN";
    default:
      return "(unknown status number)";
  }
}

grpc::ByteBuffer EncodeRequest(const std::string& service) {
  std::string bytes;
  {
    google::protobuf::io::StringOutputStream stream(&bytes);
    google::protobuf::io::CodedOutputStream out(&stream);
    if (!service.empty()) {
      out.WriteTag((1 << 3) | 2);  // field 1, length-delimited
      out.WriteVarint32(static_cast<uint32_t>(service.size()));
      out.WriteString(service);
    }
  }
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

// The status field of a HealthCheckResponse (0, UNKNOWN, when absent, as
// proto3 leaves a zero enum out); unknown fields are skipped.
absl::StatusOr<uint64_t> DecodeResponse(const grpc::ByteBuffer& buffer) {
  grpc::Slice slice;
  if (!buffer.DumpToSingleSlice(&slice).ok()) {
    return absl::InternalError("cannot read the health response");
  }
  google::protobuf::io::CodedInputStream in(slice.begin(),
                                            static_cast<int>(slice.size()));
  uint64_t status = 0;
  while (uint32_t tag = in.ReadTag()) {
    if (tag == ((1 << 3) | 0)) {  // field 1, varint
      if (!in.ReadVarint64(&status)) break;
    } else if (!google::protobuf::internal::WireFormatLite::SkipField(&in,
                                                                      tag)) {
      return absl::DataLossError("malformed health response");
    }
  }
  if (!in.ConsumedEntireMessage()) {
    return absl::DataLossError("malformed health response");
  }
  return status;
}

absl::Status RunHealth(const std::string& server, const std::string& service,
                       const ChannelSecurity& security, double timeout_s) {
  const auto timeout =
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::Channel> channel,
                   ConnectToServer(server, security, timeout));
  grpc::GenericStub stub(channel);
  grpc::ClientContext context;
  context.set_deadline(DeadlineAfter(timeout));
  const grpc::ByteBuffer request = EncodeRequest(service);
  grpc::ByteBuffer response;
  grpc::Status call_status;
  absl::Notification done;
  stub.UnaryCall(&context, kCheckMethod, grpc::StubOptions(), &request,
                 &response, [&](grpc::Status status) {
                   call_status = std::move(status);
                   done.Notify();
                 });
  done.WaitForNotification();
  const std::string what =
      absl::StrCat("health check of service \"", service, "\" at ", server);
  RETURN_IF_ERROR(FromGrpcStatus(call_status, what));
  ASSIGN_OR_RETURN(uint64_t status, DecodeResponse(response));
  std::printf("%s\n", ServingStatusName(status));
  if (status != 1) {
    return absl::UnavailableError(
        absl::StrCat(what, ": ", ServingStatusName(status)));
  }
  return absl::OkStatus();
}

}  // namespace

void AddHealthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "health",
      "Ask mocastd's gRPC health service (grpc.health.v1.Health/Check) "
      "whether it serves. Prints SERVING, NOT_SERVING, SERVICE_UNKNOWN or "
      "UNKNOWN; exit status 0 only for SERVING (for container health "
      "checks).");
  static std::string server;
  static std::string service;
  static double timeout_s = 5;
  static ChannelSecurity security;
  AddServerOption(cmd, &server);
  // Health is open without a token; TLS flags reach a server that serves
  // TLS only.
  AddSecurityOptions(cmd, &security);
  cmd->add_option("--service", service,
                  "Service to ask about (empty: the server as a whole, the "
                  "one name mocastd's health service knows)");
  cmd->add_option("--timeout", timeout_s,
                  "Seconds to wait for the connection and the answer")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](const std::string& text) -> std::string {
            double seconds = 0;
            if (!absl::SimpleAtod(text, &seconds) || !(seconds > 0) ||
                seconds > 3600) {
              return "must be a positive number of seconds, at most 3600";
            }
            return "";
          },
          "SECONDS"));
  cmd->callback([] {
    if (absl::Status status = RunHealth(server, service, security, timeout_s);
        !status.ok()) {
      std::fprintf(stderr, "mocast health: %s\n", status.ToString().c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
