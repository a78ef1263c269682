#include "server/tier.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "codec/packet.h"
#include "motion/status_macros.h"

namespace mocast::server {

absl::StatusOr<std::shared_ptr<Tier>> Tier::Create(
    std::shared_ptr<const proto::StreamDescription> stream, double bitrate_bps,
    const TierOptions& options, std::shared_ptr<LatencyHistogram> send_latency,
    std::shared_ptr<std::atomic<uint64_t>> version) {
  codec::EncoderConfig config;
  config.mode = codec::CodecMode::kLowDelay;
  config.target_bps = bitrate_bps;
  config.intra_interval_s = options.intra_interval_s;
  config.rate_buffer_s = options.rate_buffer_s;
  config.reference_pose = stream->reference_pose;
  ASSIGN_OR_RETURN(std::unique_ptr<codec::StreamEncoder> encoder,
                   codec::StreamEncoder::Create(
                       stream->skeleton, stream->sample_rate_hz, config));
  metrics::QualityMeterOptions meter_options;
  meter_options.window_s = options.window_s;
  ASSIGN_OR_RETURN(
      metrics::QualityMeter meter,
      metrics::QualityMeter::Create(stream->skeleton, stream->sample_rate_hz,
                                    meter_options));
  codec::StreamHeader header = encoder->header();
  return std::shared_ptr<Tier>(
      new Tier(std::move(stream), bitrate_bps, options, std::move(header),
               std::move(encoder), std::move(meter), std::move(send_latency),
               std::move(version)));
}

absl::StatusOr<std::shared_ptr<Tier>> Tier::CreateRelayed(
    std::shared_ptr<const proto::StreamDescription> stream, double bitrate_bps,
    const codec::StreamHeader& header, const TierOptions& options,
    std::shared_ptr<LatencyHistogram> send_latency,
    std::shared_ptr<std::atomic<uint64_t>> version,
    std::function<void()> request_intra) {
  ASSIGN_OR_RETURN(std::unique_ptr<codec::StreamDecoder> decoder,
                   codec::StreamDecoder::Create(header));
  // Never fed: a relayed tier reports the origin's measures.
  ASSIGN_OR_RETURN(
      metrics::QualityMeter meter,
      metrics::QualityMeter::Create(stream->skeleton, stream->sample_rate_hz,
                                    metrics::QualityMeterOptions{}));
  std::shared_ptr<Tier> tier(
      new Tier(std::move(stream), bitrate_bps, options, header, nullptr,
               std::move(meter), std::move(send_latency), std::move(version),
               std::move(request_intra)));
  tier->decoder_ = std::move(decoder);
  return tier;
}

absl::Status Tier::Forward(const RelayedPacket& packet) {
  std::vector<Member> members;
  bool decoded = false;
  {
    absl::MutexLock lock(&mu_);
    members = members_;
  }
  for (const Member& member : members) {
    decoded |= member.format == DeliveryFormat::kDecoded;
  }
  absl::Status status;
  const motion::FrameMatrix* frames = nullptr;
  if (decoded) {
    status = decoder_->Decode(
        absl::MakeConstSpan(
            reinterpret_cast<const uint8_t*>(packet.data.data()),
            packet.data.size()),
        &decoded_);
    if (status.ok() &&
        decoded_.rows() == static_cast<int>(packet.sequences.size())) {
      frames = &decoded_;
    } else if (absl::IsFailedPrecondition(status)) {
      status = absl::OkStatus();  // waiting for an intra packet
    }
  }
  if (members.empty() || packet.sequences.empty() ||
      packet.capture_times_us.size() != packet.sequences.size()) {
    return status;
  }
  absl::Status fanned =
      FanOut(members, {packet.data, packet.intra, frames, packet.sequences,
                       packet.capture_times_us, packet.received});
  return status.ok() ? fanned : status;
}

void Tier::SetOriginStats(const TierStats& stats) {
  absl::MutexLock lock(&mu_);
  origin_stats_ = stats;
}

Tier::Tier(std::shared_ptr<const proto::StreamDescription> stream,
           double bitrate_bps, const TierOptions& options,
           codec::StreamHeader header,
           std::unique_ptr<codec::StreamEncoder> encoder,
           metrics::QualityMeter meter,
           std::shared_ptr<LatencyHistogram> send_latency,
           std::shared_ptr<std::atomic<uint64_t>> version,
           std::function<void()> request_intra)
    : stream_(std::move(stream)),
      bitrate_bps_(bitrate_bps),
      header_(std::move(header)),
      min_intra_gap_frames_(std::max<int64_t>(
          1, std::llround(options.min_intra_gap_s * stream_->sample_rate_hz))),
      queue_frames_(std::max<int64_t>(
          1,
          std::llround(options.subscriber_queue_s * stream_->sample_rate_hz))),
      window_frames_(std::max<int64_t>(
          1, std::llround(options.window_s * stream_->sample_rate_hz))),
      counters_(std::make_shared<DeliveryCounters>()),
      version_(std::move(version)),
      request_intra_(std::move(request_intra)),
      encoder_(std::move(encoder)),
      last_intra_frame_(std::numeric_limits<int64_t>::min() / 2),
      meter_(std::move(meter)),
      report_(meter_.Report()) {
  counters_->send_latency = std::move(send_latency);
}

absl::Status Tier::Encode(const FrameBatch& batch) {
  if (relayed()) {
    return absl::FailedPreconditionError("a relayed tier encodes nothing");
  }
  batch_first_frame_ = encoder_->frames_encoded();
  const int channels = static_cast<int>(batch.values.cols());
  for (int row = 0; row < batch.num_frames(); ++row) {
    const uint64_t requests = intra_requests_.load(std::memory_order_relaxed);
    if (requests != intra_requests_served_ &&
        encoder_->frames_encoded() - last_intra_frame_ >=
            min_intra_gap_frames_) {
      encoder_->RequestIntra();
    }
    packets_.clear();
    RETURN_IF_ERROR(encoder_->Encode(
        absl::MakeConstSpan(batch.values.row(row).data(), channels),
        &packets_));
    for (codec::EncodedPacket& packet : packets_) {
      if (packet.packet.intra) {
        last_intra_frame_ = packet.packet.first_frame;
        intra_requests_served_ = requests;
      }
      RETURN_IF_ERROR(Deliver(batch, packet));
    }
  }
  // A live stream never ends, so a target out of reach is said as soon as
  // the encoder finds it; once said it stays (the encoder withdraws a report
  // only at the end of a stream), while its numbers follow the stream.
  std::string warning = encoder_->rate_warning();
  if (warning != encoder_warning_) {
    encoder_warning_ = warning;
    absl::MutexLock lock(&mu_);
    rate_warning_ = std::move(warning);
  }
  return absl::OkStatus();
}

absl::Status Tier::Deliver(const FrameBatch& batch,
                           codec::EncodedPacket& packet) {
  const int frames = packet.packet.num_frames;
  const int first_row =
      static_cast<int>(packet.packet.first_frame - batch_first_frame_);
  if (first_row < 0 || first_row + frames > batch.num_frames()) {
    return absl::InternalError(
        absl::StrCat("packet of frames ", packet.packet.first_frame, "+",
                     frames, " is not in the current batch"));
  }
  const int channels = static_cast<int>(batch.values.cols());
  std::vector<Member> members;
  {
    absl::MutexLock lock(&mu_);
    for (int k = 0; k < frames; ++k) {
      RETURN_IF_ERROR(meter_.AddFrame(
          absl::MakeConstSpan(batch.values.row(first_row + k).data(), channels),
          absl::MakeConstSpan(packet.reconstruction.row(k).data(), channels)));
    }
    window_packets_.emplace_back(frames, packet.packet.bytes.size());
    window_packet_frames_ += frames;
    window_bytes_ += packet.packet.bytes.size();
    while (window_packet_frames_ - window_packets_.front().first >=
           window_frames_) {
      window_packet_frames_ -= window_packets_.front().first;
      window_bytes_ -= window_packets_.front().second;
      window_packets_.pop_front();
    }
    members = members_;
  }
  if (members.empty()) return absl::OkStatus();
  return FanOut(
      members,
      {packet.packet.bytes, packet.packet.intra, &packet.reconstruction,
       absl::MakeConstSpan(batch.sequences).subspan(first_row, frames),
       absl::MakeConstSpan(batch.capture_times_us).subspan(first_row, frames),
       batch.received});
}

absl::Status Tier::FanOut(const std::vector<Member>& members,
                          const Outgoing& packet) {
  const int frames = static_cast<int>(packet.sequences.size());
  const int channels = static_cast<int>(stream_->skeleton.num_channels());
  const int64_t server_time_us = absl::ToUnixMicros(absl::Now());
  struct Built {
    codec::GroupMask groups;
    DeliveryFormat format;
    std::shared_ptr<const OutboundPacket> packet;
  };
  std::vector<Built> built;
  for (const Member& member : members) {
    // A relayed tier without decoded frames (its decoder waits for an
    // intra packet) serves its encoded members only.
    if (member.format == DeliveryFormat::kDecoded && packet.frames == nullptr) {
      continue;
    }
    auto it = std::find_if(built.begin(), built.end(), [&](const Built& b) {
      return b.groups == member.groups && b.format == member.format;
    });
    if (it == built.end()) {
      auto out = std::make_shared<OutboundPacket>();
      out->intra = packet.intra;
      out->server_time_us = server_time_us;
      out->ingested = packet.received;
      for (int k = 0; k < frames; ++k) {
        out->sequences.push_back(packet.sequences[k]);
        out->capture_times_us.push_back(packet.capture_times_us[k]);
      }
      if (member.format == DeliveryFormat::kEncoded) {
        if (member.groups == header_.groups) {
          out->data = packet.bytes;
        } else {
          ASSIGN_OR_RETURN(
              out->data,
              codec::SelectGroups(
                  absl::MakeConstSpan(
                      reinterpret_cast<const uint8_t*>(packet.bytes.data()),
                      packet.bytes.size()),
                  member.groups));
        }
      } else {
        // The reconstruction is what a decoder of these packets outputs
        // (codec/stream_encoder.h): no second decode.
        out->frames = *packet.frames;
        if (member.groups != header_.groups) {
          for (int c = 0; c < channels; ++c) {
            if (!codec::HasGroup(member.groups,
                                 stream_->skeleton.channel(c).group)) {
              out->frames.col(c).setZero();
            }
          }
        }
      }
      built.push_back({member.groups, member.format, std::move(out)});
      it = built.end() - 1;
    }
    if (member.subscriber->Push(it->packet).wants_intra) RequestIntra();
  }
  std::vector<int> delays;
  for (const Member& member : members) {
    member.subscriber->Kick();
    if (member.max_delay_ms > 0 &&
        std::find(delays.begin(), delays.end(), member.max_delay_ms) ==
            delays.end()) {
      delays.push_back(member.max_delay_ms);
    }
  }
  for (int delay : delays) {
    ScheduleFlush(packet.received + std::chrono::milliseconds(delay) -
                  kFlushMargin);
  }
  return absl::OkStatus();
}

bool Tier::AddSubscriber(std::shared_ptr<Subscriber> subscriber,
                         codec::GroupMask groups, DeliveryFormat format) {
  groups &= header_.groups;
  auto start = std::make_shared<SubscriptionStartInfo>();
  start->stream = stream_;
  start->tier_bitrate_bps = bitrate_bps_;
  codec::StreamHeader header = header_;
  header.groups = groups;
  start->codec_header = codec::SerializeStreamHeader(header);
  start->groups = groups;
  auto queue =
      std::make_unique<SubscriberQueue>(queue_frames_, std::move(start));

  absl::MutexLock lock(&mu_);
  std::weak_ptr<Tier> self = weak_from_this();
  const Subscriber* key = subscriber.get();
  if (!subscriber->Attach(std::move(queue), counters_, [self, key] {
        if (std::shared_ptr<Tier> tier = self.lock()) {
          tier->RemoveSubscriber(key);
        }
      })) {
    return false;
  }
  const int max_delay_ms = subscriber->options().max_delay_ms;
  members_.push_back({std::move(subscriber), groups, format, max_delay_ms});
  version_->fetch_add(1);
  RequestIntra();
  return true;
}

void Tier::ScheduleFlush(std::chrono::steady_clock::time_point due) {
  absl::MutexLock lock(&flush_mu_);
  flush_due_.insert(due);
  if (!flush_armed_ || *flush_due_.begin() < flush_armed_at_) {
    ArmFlush(*flush_due_.begin());
  }
}

void Tier::ArmFlush(std::chrono::steady_clock::time_point due) {
  // Replacing the alarm cancels the one set before (its callback gets
  // false); gRPC's alarm outlives its object until its callback has run.
  flush_alarm_ = std::make_unique<grpc::Alarm>();
  flush_armed_ = true;
  flush_armed_at_ = due;
  std::weak_ptr<Tier> self = weak_from_this();
  flush_alarm_->Set(std::chrono::system_clock::now() +
                        (due - std::chrono::steady_clock::now()),
                    [self](bool fired) {
                      if (!fired) return;
                      if (std::shared_ptr<Tier> tier = self.lock()) {
                        tier->OnFlushAlarm();
                      }
                    });
}

void Tier::OnFlushAlarm() {
  {
    absl::MutexLock lock(&flush_mu_);
    flush_armed_ = false;
    const auto now = std::chrono::steady_clock::now() + kFlushTolerance;
    while (!flush_due_.empty() && *flush_due_.begin() <= now) {
      flush_due_.erase(flush_due_.begin());
    }
    if (!flush_due_.empty()) ArmFlush(*flush_due_.begin());
  }
  std::vector<std::shared_ptr<Subscriber>> batching;
  {
    absl::MutexLock lock(&mu_);
    for (const Member& member : members_) {
      if (member.max_delay_ms > 0) batching.push_back(member.subscriber);
    }
  }
  for (const auto& subscriber : batching) subscriber->Kick();
}

void Tier::RemoveSubscriber(const Subscriber* subscriber) {
  absl::MutexLock lock(&mu_);
  auto it = std::find_if(members_.begin(), members_.end(),
                         [subscriber](const Member& m) {
                           return m.subscriber.get() == subscriber;
                         });
  if (it == members_.end()) return;
  members_.erase(it);
  version_->fetch_add(1);
}

void Tier::EndSubscribers(const absl::Status& status) {
  std::vector<Member> members;
  {
    absl::MutexLock lock(&mu_);
    members = members_;
  }
  for (const Member& member : members) member.subscriber->End(status);
}

void Tier::RefreshReport() {
  absl::MutexLock lock(&mu_);
  if (meter_.frames() == report_.frames) return;
  report_ = meter_.Report();
}

TierStats Tier::Stats(StatsFreshness freshness) const {
  TierStats stats;
  stats.bitrate_bps = bitrate_bps_;
  stats.packets_sent = counters_->packets_sent.load(std::memory_order_relaxed);
  stats.bytes_sent = counters_->bytes_sent.load(std::memory_order_relaxed);
  stats.frames_skipped =
      counters_->frames_skipped.load(std::memory_order_relaxed);
  absl::MutexLock lock(&mu_);
  if (relayed()) {
    const int subscribers = CountSubscribersLocked();
    const uint64_t packets_sent = stats.packets_sent;
    const uint64_t bytes_sent = stats.bytes_sent;
    const uint64_t skipped = stats.frames_skipped;
    if (origin_stats_.has_value()) stats = *origin_stats_;
    stats.bitrate_bps = bitrate_bps_;
    // Rate and quality are the origin's; subscribers, deliveries and skips
    // are this node's.
    stats.subscribers = subscribers;
    stats.packets_sent = packets_sent;
    stats.bytes_sent = bytes_sent;
    stats.frames_skipped = skipped;
    return stats;
  }
  if (freshness == StatsFreshness::kCurrent &&
      meter_.frames() != report_.frames) {
    report_ = meter_.Report();
  }
  const metrics::QualityReport& report = report_;
  stats.frames_measured = report.frames;
  stats.measured_bitrate_bps = window_packet_frames_ > 0
                                   ? window_bytes_ * 8.0 *
                                         stream_->sample_rate_hz /
                                         window_packet_frames_
                                   : 0.0;
  stats.subscribers = CountSubscribersLocked();
  stats.rate_warning = rate_warning_;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    if (codec::HasGroup(header_.groups, g)) {
      stats.groups.push_back({g, report.group(g)});
    }
  }
  stats.all = report.stream;
  return stats;
}

int Tier::num_subscribers() const {
  absl::MutexLock lock(&mu_);
  return CountSubscribersLocked();
}

int Tier::CountSubscribersLocked() const {
  return static_cast<int>(std::count_if(
      members_.begin(), members_.end(),
      [](const Member& m) { return !m.subscriber->options().relay; }));
}

}  // namespace mocast::server
