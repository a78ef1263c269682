#include "client/play.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/types/span.h"
#include "motion/status_macros.h"
#include "proto/convert.h"

namespace mocast::client {

double Percentile(std::vector<double> values, double percent) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  percent = std::clamp(percent, 0.0, 100.0);
  const size_t n = values.size();
  size_t rank = static_cast<size_t>(std::ceil(percent / 100.0 * n));
  const size_t index = rank == 0 ? 0 : std::min(rank, n) - 1;
  std::nth_element(values.begin(), values.begin() + index, values.end());
  return values[index];
}

void PlayStats::Merge(const PlayStats& other) {
  frames += other.frames;
  gaps += other.gaps;
  frames_skipped += other.frames_skipped;
  bytes += other.bytes;
  decode_errors += other.decode_errors;
  server_latency_ms.insert(server_latency_ms.end(),
                           other.server_latency_ms.begin(),
                           other.server_latency_ms.end());
  receive_latency_ms.insert(receive_latency_ms.end(),
                            other.receive_latency_ms.begin(),
                            other.receive_latency_ms.end());
}

Player::Player(bool keep_frames) : keep_frames_(keep_frames) {}

absl::Status Player::Consume(const v1::SubscribeResponse& response,
                             int64_t receive_time_us) {
  if (response.has_start()) return Start(response.start());
  if (!started_) {
    return absl::FailedPreconditionError(
        "the server sent data before the subscription's start message");
  }
  switch (response.kind_case()) {
    case v1::SubscribeResponse::kPacket:
      return ConsumePacket(response.packet(), receive_time_us);
    case v1::SubscribeResponse::kBatch:
      return ConsumeBatch(response.batch(), receive_time_us);
    case v1::SubscribeResponse::kFrames:
      return ConsumeFrames(response.frames(), receive_time_us);
    case v1::SubscribeResponse::kGap:
      ConsumeGap(response.gap());
      return absl::OkStatus();
    default:
      // A kind this client does not know (a newer server): ignore it.
      return absl::OkStatus();
  }
}

absl::Status Player::Start(const v1::SubscriptionStart& start) {
  if (started_) {
    return absl::FailedPreconditionError(
        "the server sent a second start message");
  }
  absl::StatusOr<proto::StreamDescription> description =
      proto::StreamHeaderFromProto(start.header());
  if (!description.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("bad stream header in the start message: ",
                     description.status().message()));
  }
  absl::StatusOr<codec::GroupMask> groups =
      proto::GroupMaskFromNames(start.groups());
  if (!groups.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "bad group list in the start message: ", groups.status().message()));
  }
  if (!start.codec_header().empty()) {
    const std::string& bytes = start.codec_header();
    absl::StatusOr<codec::StreamHeader> header =
        codec::ParseStreamHeader(absl::MakeConstSpan(
            reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    if (!header.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("bad codec header in the start message: ",
                       header.status().message()));
    }
    if (header->skeleton.num_channels() !=
        description->skeleton.num_channels()) {
      return absl::InvalidArgumentError(
          absl::StrCat("the codec header has ", header->skeleton.num_channels(),
                       " channels, the stream header ",
                       description->skeleton.num_channels()));
    }
    codec_header_ = *std::move(header);
    groups_ = *groups;
    RETURN_IF_ERROR(ResetDecoder());
  } else {
    groups_ = *groups;
  }
  start_ = start;
  skeleton_ = std::move(description->skeleton);
  sample_rate_hz_ = description->sample_rate_hz;
  next_sequence_ = start.first_sequence();
  started_ = true;
  return absl::OkStatus();
}

absl::Status Player::ResetDecoder() {
  absl::StatusOr<std::unique_ptr<codec::StreamDecoder>> decoder =
      codec::StreamDecoder::Create(codec_header_, groups_);
  if (!decoder.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot decode the stream: ", decoder.status().message()));
  }
  decoder_ = *std::move(decoder);
  return absl::OkStatus();
}

absl::Status Player::ConsumePacket(const v1::Packet& packet,
                                   int64_t receive_us) {
  if (decoder_ == nullptr) {
    return absl::InvalidArgumentError(
        "the server sent a packet but no codec header in the start message");
  }
  const uint64_t first = packet.first_sequence();
  const uint64_t last = packet.last_sequence();
  RETURN_IF_ERROR(CheckSequences(first, last));
  window_.bytes += static_cast<int64_t>(packet.data().size());
  totals_.bytes += static_cast<int64_t>(packet.data().size());
  next_sequence_ = last + 1;
  SampleLatency(packet.capture_time_us(), packet.server_time_us(), receive_us);

  const uint64_t count = last - first + 1;
  const std::string& data = packet.data();
  const absl::Status decoded = decoder_->Decode(
      absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(data.data()),
                          data.size()),
      &scratch_);
  if (!decoded.ok()) {
    // Waiting for an intra packet (FailedPrecondition) or a corrupt packet;
    // either way these frames are lost and the decoder resumes at an intra
    // packet.
    if (decoded.code() != absl::StatusCode::kFailedPrecondition) {
      ++window_.decode_errors;
      ++totals_.decode_errors;
      if (first_decode_error_.empty()) {
        first_decode_error_ = absl::StrCat("packet for frames ", first, "..",
                                           last, ": ", decoded.ToString());
      }
    }
    Skip(count);
    return absl::OkStatus();
  }
  if (static_cast<uint64_t>(scratch_.rows()) != count) {
    return absl::DataLossError(absl::StrCat("packet for frames ", first, "..",
                                            last, " decoded to ",
                                            scratch_.rows(), " frames"));
  }
  for (uint64_t i = 0; i < count; ++i) {
    Deliver(first + i, scratch_.row(static_cast<Eigen::Index>(i)).data());
  }
  return absl::OkStatus();
}

absl::Status Player::CheckSequences(uint64_t first, uint64_t last) {
  if (last < first) {
    return absl::DataLossError(absl::StrCat("packet for frames ", first, "..",
                                            last, " ends before it starts"));
  }
  if (first < next_sequence_) {
    return absl::InvalidArgumentError(
        absl::StrCat("packet for frames ", first, "..", last,
                     " goes backwards (expected frame ", next_sequence_, ")"));
  }
  if (first > next_sequence_) {
    // Frames missing without a Gap message: the decoder's history is broken,
    // so it restarts at the next intra packet.
    ++window_.gaps;
    ++totals_.gaps;
    Skip(first - next_sequence_);
    RETURN_IF_ERROR(ResetDecoder());
  }
  return absl::OkStatus();
}

absl::Status Player::ConsumeBatch(const v1::PacketBatch& batch,
                                  int64_t receive_us) {
  if (decoder_ == nullptr) {
    return absl::InvalidArgumentError(
        "the server sent a batch but no codec header in the start message");
  }
  const uint64_t first = batch.first_sequence();
  const uint64_t last = batch.last_sequence();
  const std::string& data = batch.data();
  uint64_t total = 0;
  for (uint32_t size : batch.sizes()) total += size;
  if (total != data.size()) {
    return absl::DataLossError(absl::StrCat(
        "batch for frames ", first, "..", last, ": its packet sizes add up to ",
        total, " bytes, its data is ", data.size()));
  }
  RETURN_IF_ERROR(CheckSequences(first, last));
  window_.bytes += static_cast<int64_t>(data.size());
  totals_.bytes += static_cast<int64_t>(data.size());
  next_sequence_ = last + 1;
  SampleLatency(batch.capture_time_us(), batch.server_time_us(), receive_us);

  uint64_t sequence = first;
  size_t offset = 0;
  for (uint32_t size : batch.sizes()) {
    const absl::Status decoded = decoder_->Decode(
        absl::MakeConstSpan(
            reinterpret_cast<const uint8_t*>(data.data()) + offset, size),
        &scratch_);
    offset += size;
    if (!decoded.ok()) {
      // As for a packet: these frames (here, the rest of the batch) are
      // lost and the decoder resumes at an intra packet.
      if (decoded.code() != absl::StatusCode::kFailedPrecondition) {
        ++window_.decode_errors;
        ++totals_.decode_errors;
        if (first_decode_error_.empty()) {
          first_decode_error_ =
              absl::StrCat("batch for frames ", first, "..", last, ", frame ",
                           sequence, ": ", decoded.ToString());
        }
      }
      Skip(last + 1 - sequence);
      return absl::OkStatus();
    }
    if (sequence + scratch_.rows() > last + 1) {
      return absl::DataLossError(absl::StrCat("batch for frames ", first, "..",
                                              last, " decoded to more frames"));
    }
    for (Eigen::Index i = 0; i < scratch_.rows(); ++i) {
      Deliver(sequence++, scratch_.row(i).data());
    }
  }
  if (sequence != last + 1) {
    return absl::DataLossError(absl::StrCat("batch for frames ", first, "..",
                                            last, " decoded to ",
                                            sequence - first, " frames"));
  }
  return absl::OkStatus();
}

absl::Status Player::ConsumeFrames(const v1::DecodedFrames& frames,
                                   int64_t receive_us) {
  const int64_t bytes = static_cast<int64_t>(frames.ByteSizeLong());
  window_.bytes += bytes;
  totals_.bytes += bytes;
  const int channels = skeleton_.num_channels();
  for (const v1::Frame& frame : frames.frames()) {
    if (frame.sequence() < next_sequence_) {
      return absl::InvalidArgumentError(absl::StrCat(
          "frame ", frame.sequence(), " goes backwards (expected frame ",
          next_sequence_, ")"));
    }
    RETURN_IF_ERROR(proto::FrameValuesFromProto(frame, channels, &values_));
    if (frame.sequence() > next_sequence_) {
      ++window_.gaps;
      ++totals_.gaps;
      Skip(frame.sequence() - next_sequence_);
    }
    Deliver(frame.sequence(), values_.data());
    next_sequence_ = frame.sequence() + 1;
  }
  if (!frames.frames().empty()) {
    SampleLatency(frames.frames().rbegin()->capture_time_us(),
                  frames.server_time_us(), receive_us);
  }
  return absl::OkStatus();
}

void Player::ConsumeGap(const v1::Gap& gap) {
  ++window_.gaps;
  ++totals_.gaps;
  Skip(gap.frames_skipped());
  next_sequence_ = std::max(next_sequence_, gap.resume_sequence());
  // The decoder's history no longer matches the stream: wait for an intra
  // packet (the server resumes at one).
  if (decoder_ != nullptr) {
    // Create cannot fail here: it succeeded with the same arguments.
    ResetDecoder().IgnoreError();
  }
}

void Player::Skip(uint64_t count) {
  window_.frames_skipped += static_cast<int64_t>(count);
  totals_.frames_skipped += static_cast<int64_t>(count);
}

void Player::Deliver(uint64_t sequence, const double* values) {
  ++window_.frames;
  ++totals_.frames;
  if (keep_frames_) {
    const size_t channels = static_cast<size_t>(skeleton_.num_channels());
    if (last_delivered_.has_value() && sequence > *last_delivered_ + 1) {
      const uint64_t missing = sequence - *last_delivered_ - 1;
      // A copy: inserting a vector's own elements may reallocate under them.
      const std::vector<double> last(kept_.end() - channels, kept_.end());
      for (uint64_t i = 0; i < missing; ++i) {
        kept_.insert(kept_.end(), last.begin(), last.end());
      }
      held_frames_ += static_cast<int64_t>(missing);
    }
    kept_.insert(kept_.end(), values, values + channels);
  }
  last_delivered_ = sequence;
}

void Player::SampleLatency(int64_t capture_us, int64_t server_us,
                           int64_t receive_us) {
  if (capture_us == 0) return;
  if (server_us != 0) {
    const double ms = (server_us - capture_us) / 1000.0;
    window_.server_latency_ms.push_back(ms);
    totals_.server_latency_ms.push_back(ms);
  }
  const double ms = (receive_us - capture_us) / 1000.0;
  window_.receive_latency_ms.push_back(ms);
  totals_.receive_latency_ms.push_back(ms);
}

PlayStats Player::TakeWindow() { return std::exchange(window_, PlayStats()); }

absl::StatusOr<motion::Clip> Player::clip() const {
  if (!started_) {
    return absl::FailedPreconditionError(
        "no start message was received: nothing to write");
  }
  if (!keep_frames_) {
    return absl::FailedPreconditionError("the player does not keep frames");
  }
  motion::Clip clip;
  clip.skeleton = skeleton_;
  clip.sample_rate_hz = sample_rate_hz_;
  const int channels = skeleton_.num_channels();
  const Eigen::Index rows =
      channels == 0 ? 0 : static_cast<Eigen::Index>(kept_.size() / channels);
  clip.frames =
      Eigen::Map<const motion::FrameMatrix>(kept_.data(), rows, channels);
  return clip;
}

std::string FormatPlayHeader(bool decoded_delivery) {
  return absl::StrCat(
      "latency in ms: srv = server_time - capture_time, e2e = receive time - "
      "capture time (p50/p99 of the second); kbit/s = ",
      decoded_delivery ? "serialized DecodedFrames messages"
                       : "codec packet data",
      " * 8 / s\n",
      absl::StrFormat("%7s %7s %5s %8s %9s %8s %8s %8s %8s", "time s", "frames",
                      "gaps", "skipped", "kbit/s", "srv p50", "srv p99",
                      "e2e p50", "e2e p99"));
}

namespace {

std::string FormatMs(double ms) {
  if (std::isnan(ms)) return "-";
  return absl::StrFormat("%.1f", ms);
}

}  // namespace

std::string FormatPlayLine(double elapsed_s, const PlayStats& window,
                           double window_s) {
  const double kbps =
      window_s > 0 ? window.bytes * 8.0 / window_s / 1000.0 : 0.0;
  return absl::StrFormat("%7.1f %7d %5d %8d %9.2f %8s %8s %8s %8s", elapsed_s,
                         window.frames, window.gaps, window.frames_skipped,
                         kbps,
                         FormatMs(Percentile(window.server_latency_ms, 50)),
                         FormatMs(Percentile(window.server_latency_ms, 99)),
                         FormatMs(Percentile(window.receive_latency_ms, 50)),
                         FormatMs(Percentile(window.receive_latency_ms, 99)));
}

}  // namespace mocast::client
