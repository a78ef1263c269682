// The service edge's conversion of the hub's own types (server/delivery.h,
// server/stream_stats.h, server/subscriber.h, server/tier.h) to and from the
// wire API; the motion, codec and metrics types go through proto/convert.h.
// Plain functions, safe from any thread.
#ifndef MOCAST_SERVER_WIRE_CONVERT_H_
#define MOCAST_SERVER_WIRE_CONVERT_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "grpcpp/support/slice.h"
#include "mocast/v1/mocast.pb.h"
#include "server/delivery.h"
#include "server/stream_stats.h"
#include "server/subscriber.h"
#include "server/tier.h"

namespace mocast::server {

// The largest SubscribeRequest.max_delay_ms.
inline constexpr uint32_t kMaxDelayMs = 1000;

// InvalidArgument for an unknown group name or delivery value, or a
// max_delay_ms over kMaxDelayMs.
absl::StatusOr<SubscribeOptions> SubscribeOptionsFromProto(
    const v1::SubscribeRequest& request);

// The frames of a batch, validated (proto::FrameValuesFromProto), with the
// time it was received. InvalidArgument naming the frame.
absl::Status FrameBatchFromProto(const v1::FrameBatch& proto, int num_channels,
                                 FrameBatch* batch);

void MessageToProto(const OutboundMessage& message, DeliveryFormat format,
                    v1::SubscribeResponse* out);

// The serialized SubscribeResponse of `message` (MessageToProto, then
// serialized), as one slice. A packet's is built once, by the first caller,
// and shared by every later one (OutboundPacket::wire): `format` must be the
// packet's own. Thread-safe.
grpc::Slice SerializedMessage(const OutboundMessage& message,
                              DeliveryFormat format);

void StatsToProto(const StreamStats& stats, v1::StreamStats* out);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_WIRE_CONVERT_H_
