// Conversion of absl::Status to grpc::Status: the one place where the
// server's errors cross to the wire. Every RPC handler finishes with
// ToGrpcStatus(status). A plain function, safe from any thread.
#ifndef MOCAST_SERVER_STATUS_CONVERT_H_
#define MOCAST_SERVER_STATUS_CONVERT_H_

#include "absl/status/status.h"
#include "grpcpp/support/status.h"

namespace mocast::server {

// The longest status message sent: messages quote what a client sent
// (stream names, up to a whole request), and a message past gRPC's
// metadata limit (8 KiB) would fail the client's whole channel.
inline constexpr size_t kMaxStatusMessageBytes = 1024;

// Same canonical code (the two enums share their values) and message, a
// message longer than kMaxStatusMessageBytes cut there with "...".
grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_STATUS_CONVERT_H_
