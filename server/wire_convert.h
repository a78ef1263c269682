// The service edge's conversion of the hub's own types (server/delivery.h,
// server/stream_stats.h, server/subscriber.h, server/tier.h) to and from the
// wire API; the motion, codec and metrics types go through proto/convert.h.
// Plain functions, safe from any thread.
#ifndef MOCAST_SERVER_WIRE_CONVERT_H_
#define MOCAST_SERVER_WIRE_CONVERT_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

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

// SubscribeMany. The most streams of one call.
inline constexpr int kMaxStreamsPerCall = 1024;

// The options of each stream of the call (SubscribeOptionsFromProto, with
// the call's max_delay_ms left to the call). InvalidArgument naming the
// stream's index for a bad stream, a stream's own max_delay_ms, no stream or
// more than kMaxStreamsPerCall, or a max_delay_ms over kMaxDelayMs.
absl::StatusOr<std::vector<SubscribeOptions>> SubscribeManyOptionsFromProto(
    const v1::SubscribeManyRequest& request);

// A SubscribeManyResponse is its StreamMessage entries one after another
// (the encoding of a repeated field), so the call builds each response from
// slices: each entry's few bytes of its own, then the stream's serialized
// SubscribeResponse (SerializedMessage), shared, not copied.
//
// Appends the entry of stream `index` carrying `response`; returns the
// bytes it adds.
size_t AppendStreamMessage(uint32_t index, const grpc::Slice& response,
                           std::vector<grpc::Slice>* slices);
// The whole entry that ends stream `index` with the gRPC status `code` and
// `message` (StreamMessage.end).
grpc::Slice StreamEndMessage(uint32_t index, int code,
                             const std::string& message);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_WIRE_CONVERT_H_
