// Plumbing shared by the streaming commands of `mocast` (ingest, play,
// monitor, streams): the --server option, the gRPC channel to mocastd, the
// conversion of a gRPC status into an absl::Status that names the call, the
// wall clock, and a process-wide stop flag raised by SIGINT and SIGTERM.
//
// The functions are thread-safe; StopRequested() may be polled from any
// thread (and the flag is set from a signal handler).
#ifndef MOCAST_CLIENT_GRPC_CHANNEL_H_
#define MOCAST_CLIENT_GRPC_CHANNEL_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "grpcpp/grpcpp.h"

namespace mocast::client {

// Where mocastd listens by default (mocastd --listen).
inline constexpr char kDefaultServerAddress[] = "127.0.0.1:50051";

// How long a command waits for the channel to connect before it reports the
// server as unreachable.
inline constexpr std::chrono::seconds kConnectTimeout{10};

// Deadline of the unary calls (ListStreams, GetStreamStats).
inline constexpr std::chrono::seconds kUnaryCallTimeout{10};

// Adds `--server ADDR` (host:port, default kDefaultServerAddress) to `cmd`.
void AddServerOption(CLI::App* cmd, std::string* address);

// An insecure channel to `address`, connected. UNAVAILABLE naming the
// address when it does not connect within `timeout`; InvalidArgument for an
// empty address.
absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(
    const std::string& address,
    std::chrono::milliseconds timeout = kConnectTimeout);

// The absl::Status with the same code as `status` (the canonical codes of
// gRPC and Abseil share their numbers) and the message "<what>: <message>".
// OK stays OK. Printed with ToString() it reads "NOT_FOUND: <what>: ...".
absl::Status FromGrpcStatus(const grpc::Status& status, absl::string_view what);

// A deadline `timeout` from now, for ClientContext::set_deadline.
std::chrono::system_clock::time_point DeadlineAfter(
    std::chrono::milliseconds timeout);

// Microseconds since the Unix epoch (the time base of capture_time_us and
// server_time_us).
int64_t WallMicros();

// Installs handlers for SIGINT and SIGTERM that raise the stop flag (once
// per process; later calls do nothing). A second signal of the same kind
// while the flag is up ends the process at once, unless it comes within a
// second of the first (the same request delivered twice, as timeout(1)
// does: it signals its child and then its process group).
void InstallStopSignalHandlers();

// True once SIGINT or SIGTERM arrived after InstallStopSignalHandlers().
bool StopRequested();

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_GRPC_CHANNEL_H_
