// What a subscriber receives, as the stream hub produces it: the start of a
// subscription, packets (encoded, or decoded frames) and gaps. Messages are
// immutable once built and shared (std::shared_ptr<const ...>) by every
// subscriber of a tier that takes the same groups in the same format; the
// service converts them to SubscribeResponse when it writes them.
#ifndef MOCAST_SERVER_DELIVERY_H_
#define MOCAST_SERVER_DELIVERY_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "codec/codec_config.h"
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

  int num_frames() const { return static_cast<int>(sequences.size()); }
  uint64_t first_sequence() const { return sequences.front(); }
  uint64_t last_sequence() const { return sequences.back(); }
};

struct GapInfo {
  uint64_t frames_skipped = 0;
  uint64_t resume_sequence = 0;
};

// One message of a subscription, in order.
struct OutboundMessage {
  enum class Kind { kStart, kPacket, kGap };
  Kind kind = Kind::kPacket;
  std::shared_ptr<const SubscriptionStartInfo> start;  // kStart
  std::shared_ptr<const OutboundPacket> packet;        // kPacket
  GapInfo gap;                                         // kGap
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_DELIVERY_H_
