// The --max-message-bytes limit on what clients send, checked by the
// service so that a refusal names its flag and is counted
// (mocast_rejected_total{reason="message_size"}).
//
// gRPC's own receive cap (TransportReceiveLimit) sits at twice the limit:
// a message up to that is parsed and then refused by CheckMessageSize; one
// past it is refused by gRPC itself, before any parsing, with its own
// RESOURCE_EXHAUSTED "Received message larger than max", which is not
// counted. The cap still bounds what one message can make the server hold.
#ifndef MOCAST_SERVER_MESSAGE_SIZE_H_
#define MOCAST_SERVER_MESSAGE_SIZE_H_

#include <cstddef>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "server/limits.h"
#include "server/rejections.h"

namespace mocast::server {

// The receive cap to give grpc::ServerBuilder::SetMaxReceiveMessageSize.
int TransportReceiveLimit(const Limits& limits);

// ResourceExhausted naming `what` (the message type), its size and
// --max-message-bytes when `bytes` pass limits.max_message_bytes, counted
// in `rejections`; OK otherwise.
absl::Status CheckMessageSize(absl::string_view what, size_t bytes,
                              const Limits& limits, Rejections& rejections);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_MESSAGE_SIZE_H_
