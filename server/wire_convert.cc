#include "server/wire_convert.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "google/protobuf/io/coded_stream.h"
#include "motion/status_macros.h"
#include "proto/convert.h"

namespace mocast::server {

absl::StatusOr<SubscribeOptions> SubscribeOptionsFromProto(
    const v1::SubscribeRequest& request) {
  SubscribeOptions options;
  options.stream = request.stream();
  options.target_bitrate_bps = request.target_bitrate_bps();
  ASSIGN_OR_RETURN(options.groups, proto::GroupMaskFromNames(request.groups()));
  switch (request.delivery()) {
    case v1::DELIVERY_UNSPECIFIED:
    case v1::ENCODED:
      options.format = DeliveryFormat::kEncoded;
      break;
    case v1::DECODED:
      options.format = DeliveryFormat::kDecoded;
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("unknown delivery ", request.delivery()));
  }
  options.wait_for_stream = request.wait_for_stream();
  if (request.max_delay_ms() > kMaxDelayMs) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_delay_ms ", request.max_delay_ms(),
                     " is over the most, ", kMaxDelayMs));
  }
  options.max_delay_ms = static_cast<int>(request.max_delay_ms());
  return options;
}

absl::Status FrameBatchFromProto(const v1::FrameBatch& proto, int num_channels,
                                 FrameBatch* batch) {
  const int frames = proto.frames_size();
  batch->values.resize(frames, num_channels);
  batch->sequences.resize(frames);
  batch->capture_times_us.resize(frames);
  batch->received = std::chrono::steady_clock::now();
  std::vector<double> values;
  for (int i = 0; i < frames; ++i) {
    const v1::Frame& frame = proto.frames(i);
    RETURN_IF_ERROR(proto::FrameValuesFromProto(frame, num_channels, &values));
    for (int c = 0; c < num_channels; ++c) batch->values(i, c) = values[c];
    batch->sequences[i] = frame.sequence();
    batch->capture_times_us[i] = frame.capture_time_us();
  }
  return absl::OkStatus();
}

namespace {

void DecodedFramesToProto(const OutboundPacket& packet,
                          v1::DecodedFrames* frames) {
  const int channels = static_cast<int>(packet.frames.cols());
  for (int i = 0; i < packet.num_frames(); ++i) {
    proto::FrameToProto(
        absl::MakeConstSpan(packet.frames.row(i).data(), channels),
        packet.sequences[i], packet.capture_times_us[i], frames->add_frames());
  }
}

void BatchToProto(const OutboundMessage& message, DeliveryFormat format,
                  v1::SubscribeResponse* out) {
  if (format == DeliveryFormat::kDecoded) {
    v1::DecodedFrames* frames = out->mutable_frames();
    for (const auto& packet : message.batch) {
      DecodedFramesToProto(*packet, frames);
    }
    frames->set_server_time_us(message.batch_time_us);
    return;
  }
  v1::PacketBatch* batch = out->mutable_batch();
  std::string* data = batch->mutable_data();
  for (const auto& packet : message.batch) {
    data->append(packet->data);
    batch->add_sizes(static_cast<uint32_t>(packet->data.size()));
  }
  if (!message.batch.empty()) {
    batch->set_first_sequence(message.batch.front()->first_sequence());
    batch->set_last_sequence(message.batch.back()->last_sequence());
    batch->set_first_capture_time_us(
        message.batch.front()->capture_times_us.front());
    batch->set_capture_time_us(message.batch.back()->capture_times_us.back());
  }
  batch->set_server_time_us(message.batch_time_us);
}

}  // namespace

void MessageToProto(const OutboundMessage& message, DeliveryFormat format,
                    v1::SubscribeResponse* out) {
  out->Clear();
  switch (message.kind) {
    case OutboundMessage::Kind::kStart: {
      const SubscriptionStartInfo& info = *message.start;
      v1::SubscriptionStart* start = out->mutable_start();
      *start->mutable_header() = proto::StreamHeaderToProto(*info.stream);
      start->set_tier_bitrate_bps(info.tier_bitrate_bps);
      start->set_codec_header(info.codec_header);
      for (const std::string& name : proto::GroupNames(info.groups)) {
        start->add_groups(name);
      }
      start->set_first_sequence(info.first_sequence);
      return;
    }
    case OutboundMessage::Kind::kGap: {
      v1::Gap* gap = out->mutable_gap();
      gap->set_frames_skipped(message.gap.frames_skipped);
      gap->set_resume_sequence(message.gap.resume_sequence);
      return;
    }
    case OutboundMessage::Kind::kBatch:
      BatchToProto(message, format, out);
      return;
    case OutboundMessage::Kind::kPacket:
      break;
  }
  const OutboundPacket& packet = *message.packet;
  if (format == DeliveryFormat::kEncoded) {
    v1::Packet* p = out->mutable_packet();
    p->set_data(packet.data);
    p->set_first_sequence(packet.first_sequence());
    p->set_last_sequence(packet.last_sequence());
    p->set_capture_time_us(packet.capture_times_us.back());
    p->set_server_time_us(packet.server_time_us);
    p->set_intra(packet.intra);
    return;
  }
  v1::DecodedFrames* frames = out->mutable_frames();
  DecodedFramesToProto(packet, frames);
  frames->set_server_time_us(packet.server_time_us);
}

namespace {

grpc::Slice Serialize(const OutboundMessage& message, DeliveryFormat format) {
  v1::SubscribeResponse response;
  MessageToProto(message, format, &response);
  return grpc::Slice(response.SerializeAsString());
}

}  // namespace

grpc::Slice SerializedMessage(const OutboundMessage& message,
                              DeliveryFormat format) {
  if (message.kind != OutboundMessage::Kind::kPacket) {
    return Serialize(message, format);
  }
  WireForm& wire = message.packet->wire;
  absl::call_once(wire.once, [&] { wire.bytes = Serialize(message, format); });
  return wire.bytes;
}

void StatsToProto(const StreamStats& stats, v1::StreamStats* out) {
  out->Clear();
  out->set_stream(stats.stream);
  out->set_subscribers(static_cast<uint32_t>(stats.subscribers));
  out->set_frames_ingested(stats.frames_ingested);
  out->set_origin_node(stats.origin_node);
  for (const TierStats& tier : stats.tiers) {
    v1::TierStats* t = out->add_tiers();
    t->set_bitrate_bps(tier.bitrate_bps);
    t->set_measured_bitrate_bps(tier.measured_bitrate_bps);
    t->set_subscribers(static_cast<uint32_t>(tier.subscribers));
    t->set_frames_skipped(tier.frames_skipped);
    t->set_rate_warning(tier.rate_warning);
    for (const GroupStats& group : tier.groups) {
      v1::GroupQuality* g = t->add_groups();
      proto::QualityToProto(motion::JointGroupName(group.group), group.quality,
                            g);
      g->set_still(group.quality.still);
    }
    proto::QualityToProto("all", tier.all, t->mutable_all());
    t->mutable_all()->set_still(tier.all.still);
  }
}

absl::StatusOr<std::vector<SubscribeOptions>> SubscribeManyOptionsFromProto(
    const v1::SubscribeManyRequest& request) {
  if (request.streams().empty()) {
    return absl::InvalidArgumentError("SubscribeMany names no stream");
  }
  if (request.streams_size() > kMaxStreamsPerCall) {
    return absl::InvalidArgumentError(
        absl::StrCat("SubscribeMany names ", request.streams_size(),
                     " streams, over the most, ", kMaxStreamsPerCall));
  }
  if (request.max_delay_ms() > kMaxDelayMs) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_delay_ms ", request.max_delay_ms(),
                     " is over the most, ", kMaxDelayMs));
  }
  std::vector<SubscribeOptions> streams;
  for (int i = 0; i < request.streams_size(); ++i) {
    const v1::SubscribeRequest& stream = request.streams(i);
    const std::string where =
        absl::StrCat("streams[", i, "] (\"", stream.stream(), "\"): ");
    if (stream.max_delay_ms() != 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, "max_delay_ms must be 0 (the call's max_delay_ms applies)"));
    }
    absl::StatusOr<SubscribeOptions> options =
        SubscribeOptionsFromProto(stream);
    if (!options.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, options.status().message()));
    }
    streams.push_back(*std::move(options));
  }
  return streams;
}

namespace {

using google::protobuf::io::CodedOutputStream;

// Wire tags: SubscribeManyResponse.messages (1), StreamMessage.index (1),
// .response (2) and .end (3), each varint or length-delimited.
constexpr uint8_t kMessagesTag = (1 << 3) | 2;
constexpr uint8_t kIndexTag = (1 << 3) | 0;
constexpr uint8_t kResponseTag = (2 << 3) | 2;

}  // namespace

size_t AppendStreamMessage(uint32_t index, const grpc::Slice& response,
                           std::vector<grpc::Slice>* slices) {
  const auto size = static_cast<uint32_t>(response.size());
  // The entry: index (proto3 leaves out a 0, as protobuf does), then the
  // response's tag and length, then its bytes.
  const uint32_t index_size =
      index == 0 ? 0 : 1 + CodedOutputStream::VarintSize32(index);
  const uint32_t entry =
      index_size + 1 + CodedOutputStream::VarintSize32(size) + size;
  // At most 18 bytes: gRPC keeps a slice that small inline, unallocated.
  uint8_t head[20];
  uint8_t* p = head;
  *p++ = kMessagesTag;
  p = CodedOutputStream::WriteVarint32ToArray(entry, p);
  if (index != 0) {
    *p++ = kIndexTag;
    p = CodedOutputStream::WriteVarint32ToArray(index, p);
  }
  *p++ = kResponseTag;
  p = CodedOutputStream::WriteVarint32ToArray(size, p);
  const auto head_size = static_cast<size_t>(p - head);
  slices->emplace_back(head, head_size);
  slices->push_back(response);
  return head_size + size;
}

grpc::Slice StreamEndMessage(uint32_t index, int code,
                             const std::string& message) {
  v1::SubscribeManyResponse response;
  v1::StreamMessage* entry = response.add_messages();
  entry->set_index(index);
  entry->mutable_end()->set_code(code);
  entry->mutable_end()->set_message(message);
  return grpc::Slice(response.SerializeAsString());
}

}  // namespace mocast::server
