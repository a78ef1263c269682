// Plumbing shared by the streaming commands of `mocast` (ingest, play,
// monitor, streams): the --server option, the token and TLS options
// (ChannelSecurity), the gRPC channel to mocastd, the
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

// What a command shows mocastd: a token (mocastd --auth-tokens) and TLS.
struct ChannelSecurity {
  // Sent as `authorization: Bearer TOKEN` on every call; empty: none. Never
  // printed, not even in an error.
  std::string token;
  // PEM files; any of them turns TLS on. ca: the CA of the server's
  // certificate (empty: the system's roots); cert and key: the client's
  // certificate for mutual TLS (mocastd --tls-client-ca).
  std::string tls_ca_file;
  std::string tls_cert_file;
  std::string tls_key_file;

  bool tls() const {
    return !tls_ca_file.empty() || !tls_cert_file.empty() ||
           !tls_key_file.empty();
  }
};

// Adds --token (or the environment variable MOCAST_TOKEN), --tls-ca,
// --tls-cert and --tls-key to `cmd`.
void AddSecurityOptions(CLI::App* cmd, ChannelSecurity* security);

// A channel to `address`, connected: plaintext or TLS, with the token on
// every call. UNAVAILABLE naming the address when it does not connect (or
// the TLS handshake fails) within `timeout`; InvalidArgument for an empty
// address, a token that is not printable ASCII, or half a client key pair;
// NotFound for a PEM file that cannot be read.
absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(
    const std::string& address, const ChannelSecurity& security = {},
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
