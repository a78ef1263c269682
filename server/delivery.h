// What a subscriber receives, as the stream hub produces it: the start of a
// subscription, packets (encoded, or decoded frames) and gaps. Messages are
// immutable once built and shared (std::shared_ptr<const ...>) by every
// subscriber of a tier that takes the same groups in the same format; the
// service converts them to SubscribeResponse when it writes them, a packet
// once for all its subscribers (WireForm).
#ifndef MOCAST_SERVER_DELIVERY_H_
#define MOCAST_SERVER_DELIVERY_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/call_once.h"
#include "codec/codec_config.h"
#include "grpcpp/support/slice.h"
#include "motion/clip.h"
#include "proto/convert.h"

namespace mocast::server {

enum class DeliveryFormat {
  kEncoded,  // codec packets
  kDecoded,  // decoded frames
};

struct SubscriptionStartInfo {
  std::shared_ptr<const proto::StreamDescription> stream;
  double tier_bitrate_bps = 0;
  // The codec stream header for the subscribed groups
  // (codec::SerializeStreamHeader).
  std::string codec_header;
  codec::GroupMask groups = 0;  // subscribed groups the stream has
  uint64_t first_sequence = 0;
};

// A message's serialized form, built at most once (by whichever thread
// first needs it, under `once`) and then read by any number of threads.
struct WireForm {
  absl::once_flag once;
  grpc::Slice bytes;
};

// One packet of a tier for one group set and format.
struct OutboundPacket {
  bool intra = false;
  // kEncoded: the codec packet holding the subscribed groups only.
  std::string data;
  // kDecoded: one row per frame, every channel; channels of groups not
  // subscribed are 0.
  motion::FrameMatrix frames;
  std::vector<uint64_t> sequences;                 // one per frame
  std::vector<int64_t> capture_times_us;           // one per frame
  int64_t server_time_us = 0;                      // when it was fanned out
  std::chrono::steady_clock::time_point ingested;  // when its batch arrived
  // The SubscribeResponse carrying it, for the service to write to every
  // subscriber (server/wire_convert.h); empty until the first write.
  mutable WireForm wire;

  int num_frames() const { return static_cast<int>(sequences.size()); }
  uint64_t first_sequence() const { return sequences.front(); }
  uint64_t last_sequence() const { return sequences.back(); }
};

struct GapInfo {
  uint64_t frames_skipped = 0;
  uint64_t resume_sequence = 0;
};

// One message of a subscription, in order. kBatch (batched delivery,
// SubscribeOptions::max_delay_ms) carries consecutive packets of one
// subscriber as one message: their frames follow each other.
struct OutboundMessage {
  enum class Kind { kStart, kPacket, kGap, kBatch };
  Kind kind = Kind::kPacket;
  std::shared_ptr<const SubscriptionStartInfo> start;        // kStart
  std::shared_ptr<const OutboundPacket> packet;              // kPacket
  GapInfo gap;                                               // kGap
  std::vector<std::shared_ptr<const OutboundPacket>> batch;  // kBatch
  int64_t batch_time_us = 0;  // kBatch: when it was sent
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_DELIVERY_H_
