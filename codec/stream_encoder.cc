#include "codec/stream_encoder.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "motion/angle.h"
#include "motion/still.h"

namespace mocast::codec {

using motion::JointGroup;
using motion::kNumJointGroups;

namespace {

// Under a stream target, a low-delay predicted payload keeps its group's
// last coded step while the controller's index is within kStepHold units of
// it: a payload codes its step as a change from its group's last (FORMAT.md),
// and the loop's index wanders by a unit or two from frame to frame.
constexpr int kStepHold = 2;
// Block mode keeps the last block's index while a block spends within this
// fraction of the bits wanted (StreamEncoder::BlockIndex).
constexpr double kBlockBand = 0.2;

// The longest block EncoderConfig::block_duration_s allows.
int MaxBlockFrames(double sample_rate_hz, double block_duration_s) {
  return std::max(4, static_cast<int>(
                         std::floor(sample_rate_hz * block_duration_s + 1e-9)));
}

// Block mode cuts every calendar second into the fewest blocks of at most
// `max_frames` frames, of lengths that differ by at most one, so that no
// block straddles two seconds: each second's bits are then those of its
// own blocks, however packets are attributed to seconds (by their first or
// their last frame). With blocks of a fixed 12 frames at 25 Hz one second in
// twelve held three block starts and spent 40 to 50 % over the target
// (bench/rate_control_loss.py block with RATES=25). Blocks longer than a
// second (block_duration_s over 1) are not cut: fixed blocks then.
int BlockFramesFrom(int64_t start, double sample_rate_hz, int max_frames) {
  if (max_frames > std::floor(sample_rate_hz)) return max_frames;
  int64_t k = static_cast<int64_t>(std::floor(start / sample_rate_hz));
  while (FirstFrameOfSecond(k + 1, sample_rate_hz) <= start) ++k;
  while (k > 0 && FirstFrameOfSecond(k, sample_rate_hz) > start) --k;
  const int64_t first = FirstFrameOfSecond(k, sample_rate_hz);
  const int64_t length = FirstFrameOfSecond(k + 1, sample_rate_hz) - first;
  const int64_t blocks = (length + max_frames - 1) / max_frames;
  // The cuts are at first + j * length / blocks; the next one after start.
  for (int64_t j = 1; j <= blocks; ++j) {
    const int64_t cut = first + j * length / blocks;
    if (cut > start) return static_cast<int>(cut - start);
  }
  return max_frames;  // not reached: the last cut starts the next second
}

// The longest block BlockFramesFrom makes: header().block_frames.
int LongestBlock(double sample_rate_hz, int max_frames) {
  if (max_frames > std::floor(sample_rate_hz)) return max_frames;
  int longest = 1;
  for (double seconds_frames :
       {std::floor(sample_rate_hz), std::ceil(sample_rate_hz)}) {
    const auto length = static_cast<int64_t>(seconds_frames);
    const int64_t blocks = (length + max_frames - 1) / max_frames;
    longest =
        std::max(longest, static_cast<int>((length + blocks - 1) / blocks));
  }
  return longest;
}

// Moves `rate`'s index for the next packet 8, 16, 32... units coarser until
// bits_at(index) fits `cap`, from `bits` at its index now; whether it fits
// at last.
bool CoarsenToCap(RateController& rate, double cap, double bits,
                  const std::function<double(int)>& bits_at) {
  int index = rate.step_index();
  for (int step = 8; index < kMaxStepIndex && bits > cap; step *= 2) {
    index = std::min(index + step, kMaxStepIndex);
    bits = bits_at(index);
  }
  if (index != rate.step_index()) rate.CodeNextAt(index);
  return bits <= cap;
}

// A reference pose value as the header carries it: float32, a rotation
// wrapped into [-180, 180) first (its intra values are wrapped differences
// from it, which a huge angle would leave imprecise).
float ReferenceValue(double v, bool rotation) {
  const float f = static_cast<float>(v);
  return rotation ? static_cast<float>(motion::WrapAngle(f)) : f;
}

}  // namespace

std::vector<double> FirstFrameReference(const motion::Clip& clip) {
  if (clip.num_frames() == 0) return {};
  return std::vector<double>(clip.frames.row(0).data(),
                             clip.frames.row(0).data() + clip.num_channels());
}

absl::StatusOr<std::unique_ptr<StreamEncoder>> StreamEncoder::Create(
    const motion::Skeleton& skeleton, double sample_rate_hz,
    const EncoderConfig& config) {
  if (!(sample_rate_hz > 0 && sample_rate_hz <= 2000)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sample rate ", sample_rate_hz, " Hz is not in (0, 2000]"));
  }
  if (skeleton.num_joints() == 0) {
    return absl::InvalidArgumentError("empty skeleton");
  }
  if (!(config.intra_interval_s >= 0) || !(config.block_duration_s > 0)) {
    return absl::InvalidArgumentError(
        "intra interval must be 0 (none) or positive, and block duration "
        "positive");
  }
  if (!(config.rate_buffer_s >= kMinRateBufferS &&
        config.rate_buffer_s <= kMaxRateBufferS)) {
    return absl::InvalidArgumentError(
        absl::StrCat("rate buffer ", config.rate_buffer_s, " s is not in [",
                     kMinRateBufferS, ", ", kMaxRateBufferS, "] s"));
  }
  if (config.fixed_step_index < -1 || config.fixed_step_index > kMaxStepIndex) {
    return absl::InvalidArgumentError(
        absl::StrCat("quantizer index ", config.fixed_step_index,
                     " is not in [0, ", kMaxStepIndex, "] (or -1)"));
  }
  const bool fixed = config.fixed_step_index >= 0;
  bool per_group = false;
  for (double t : config.group_target_bps) {
    if (!(t >= 0) || !std::isfinite(t)) {
      return absl::InvalidArgumentError("a group target is not a rate");
    }
    per_group |= t > 0;
  }
  if (config.mode != CodecMode::kLossless && !per_group && !fixed &&
      !(config.target_bps > 0 && std::isfinite(config.target_bps))) {
    return absl::InvalidArgumentError(absl::StrCat(
        "target rate ", config.target_bps, " bit/s is not positive"));
  }
  StreamHeader header;
  if (!config.reference_pose.empty()) {
    if (config.reference_pose.size() !=
        static_cast<size_t>(skeleton.num_channels())) {
      return absl::InvalidArgumentError(
          absl::StrCat("reference pose has ", config.reference_pose.size(),
                       " values for ", skeleton.num_channels(), " channels"));
    }
    for (int c = 0; c < skeleton.num_channels(); ++c) {
      const float v =
          ReferenceValue(config.reference_pose[c],
                         motion::IsRotation(skeleton.channel(c).type));
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(
            absl::StrCat("reference pose value of ", skeleton.ChannelLabel(c),
                         " is not a finite float32"));
      }
      header.reference_pose.push_back(v);
    }
  }
  header.skeleton = skeleton;
  header.sample_rate_hz = sample_rate_hz;
  header.mode = config.mode;
  header.block_frames =
      config.mode == CodecMode::kBlock
          ? LongestBlock(
                sample_rate_hz,
                MaxBlockFrames(sample_rate_hz, config.block_duration_s))
          : 1;
  header.groups = 0;
  for (JointGroup g : motion::kAllJointGroups) {
    if (HasGroup(config.groups, g) && !skeleton.group_channels(g).empty()) {
      header.groups |= GroupBit(g);
    }
  }
  if (header.groups == 0) {
    return absl::InvalidArgumentError(
        "none of the selected groups has a channel in this skeleton");
  }
  return std::unique_ptr<StreamEncoder>(
      new StreamEncoder(std::move(header), config));
}

StreamEncoder::StreamEncoder(StreamHeader header, EncoderConfig config)
    : header_(std::move(header)), config_(config) {
  const double fs = header_.sample_rate_hz;
  // At least one frame; 0 (none) or an interval of over 2^30 frames is 2^30
  // frames, not an overflow.
  constexpr double kNever = 1073741824.0;
  frames_per_intra_ = static_cast<int>(
      config_.intra_interval_s > 0
          ? std::clamp(std::round(config_.intra_interval_s * fs), 1.0, kNever)
          : kNever);
  groups_.resize(kNumJointGroups);
  const RateControllerTiming timing = header_.mode == CodecMode::kBlock
                                          ? RateControllerTiming::Block()
                                          : RateControllerTiming::LowDelay();
  // A known length lands the controllers' means (RateController::
  // SetEndFrame).
  // A fixed quantizer needs no rate control.
  const bool fixed = config_.fixed_step_index >= 0;
  for (double t : config_.group_target_bps) per_group_ |= t > 0 && !fixed;
  const auto basis = std::make_shared<DstBasis>();
  for (JointGroup g : motion::kAllJointGroups) {
    if (!HasGroup(header_.groups, g)) continue;
    groups_[static_cast<int>(g)] =
        std::make_unique<GroupEncoder>(header_, g, basis);
    if (per_group_) {
      // A group without a target of its own gets the coarsest quantizer
      // (a tiny target drives it there).
      const double t = config_.group_target_bps[static_cast<int>(g)];
      group_rate_[static_cast<int>(g)] = std::make_unique<RateController>(
          t > 0 ? t : 1e-3, fs, frames_per_intra_,
          static_cast<int>(header_.skeleton.group_channels(g).size()),
          config_.rate_buffer_s, timing);
      group_rate_[static_cast<int>(g)]->SetEndFrame(config_.total_frames);
    }
  }
  if (!per_group_ && !fixed) {
    int channels = 0;
    for (JointGroup g : motion::kAllJointGroups) {
      if (HasGroup(header_.groups, g)) {
        channels += static_cast<int>(header_.skeleton.group_channels(g).size());
      }
    }
    stream_rate_ = std::make_unique<RateController>(
        config_.target_bps, fs, frames_per_intra_, channels,
        config_.rate_buffer_s, timing);
    stream_rate_->SetEndFrame(config_.total_frames);
  }
  if (header_.mode == CodecMode::kBlock) {
    block_.resize(header_.block_frames, header_.skeleton.num_channels());
  }
}

int StreamEncoder::StepIndex(int group) const {
  if (config_.fixed_step_index >= 0) return config_.fixed_step_index;
  if (stream_rate_) return stream_rate_->step_index();
  return group_rate_[group] ? group_rate_[group]->step_index() : kMaxStepIndex;
}

int StreamEncoder::HeldStep(int group, int index) const {
  if (header_.mode != CodecMode::kLowDelay || !stream_rate_ ||
      config_.fixed_step_index >= 0) {
    return index;
  }
  const int coded = groups_[group]->coded_step();
  return coded < 0 || std::abs(index - coded) > kStepHold ? index : coded;
}

std::string StreamEncoder::rate_warning() const {
  const RateController* rate = nullptr;
  std::string who = "this skeleton";
  if (warning_group_ == kStreamWarning) {
    rate = stream_rate_.get();
  } else if (warning_group_ >= 0) {
    rate = group_rate_[warning_group_].get();
    who = absl::StrCat("group ", motion::JointGroupName(
                                     static_cast<JointGroup>(warning_group_)));
  }
  if (rate == nullptr) return "";
  if (rate->reach() == RateController::Reach::kHeldStill) {
    return absl::StrFormat(
        "target %.0f bit/s is more than %s spends: its input held still for "
        "%.1f s after the first second, where only intra packets cost bits; "
        "reaching about %.0f bit/s",
        rate->target_bps(), who, rate->still_seconds(), rate->measured_bps());
  }
  if (rate->reach() == RateController::Reach::kMissed) {
    return absl::StrFormat(
        "target %.0f bit/s missed by %s: the mean over the %.1f s after the "
        "first %.1f s is %.0f bit/s",
        rate->target_bps(), who, rate->edge_window_s(), rate->buffer_s(),
        rate->edge_bps());
  }
  const bool above = rate->reach() == RateController::Reach::kAboveFinest;
  return absl::StrFormat(
      "target %.0f bit/s is %s what %s needs at the %s quantizer (%.1f s "
      "at it spent %.0f bit/s); reaching about %.0f bit/s",
      rate->target_bps(), above ? "above" : "below", who,
      above ? "finest" : "coarsest", rate->edge_window_s(), rate->edge_bps(),
      rate->measured_bps());
}

double StreamEncoder::measured_bps() const {
  return frames_in_ > 0
             ? total_bytes_ * 8.0 * header_.sample_rate_hz / frames_in_
             : 0.0;
}

void StreamEncoder::AccountPacket(
    const Packet& packet,
    const std::array<std::string, kNumJointGroups>& payloads) {
  total_bytes_ += static_cast<int64_t>(packet.bytes.size());
  if (header_.mode == CodecMode::kLossless) return;
  if (stream_rate_) {
    stream_rate_->Update(static_cast<int64_t>(packet.bytes.size()) * 8,
                         packet.num_frames, packet.intra, StreamStill());
  }
  for (int g = 0; g < kNumJointGroups; ++g) {
    if (!group_rate_[g]) continue;
    // A group's share of the packet: its payload plus its length byte.
    const int64_t bytes = static_cast<int64_t>(payloads[g].size()) +
                          (payloads[g].empty() ? 0 : 1);
    group_rate_[g]->Update(bytes * 8, packet.num_frames, packet.intra,
                           still_[g]);
  }
  NoteReach();
}

bool StreamEncoder::StreamStill() const {
  for (int g = 0; g < kNumJointGroups; ++g) {
    if (groups_[g] && !still_[g]) return false;
  }
  return true;
}

void StreamEncoder::NoteReach() {
  if (warning_group_ != kNoWarning) return;
  if (stream_rate_ && stream_rate_->out_of_reach()) {
    warning_group_ = kStreamWarning;
    return;
  }
  for (int g = 0; g < kNumJointGroups; ++g) {
    if (group_rate_[g] && group_rate_[g]->out_of_reach() &&
        config_.group_target_bps[g] > 0) {
      warning_group_ = g;
      return;
    }
  }
}

absl::Status StreamEncoder::Encode(absl::Span<const double> frame,
                                   std::vector<EncodedPacket>* out) {
  const int channels = header_.skeleton.num_channels();
  if (static_cast<int>(frame.size()) != channels) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame ", frames_in_, " has ", frame.size(),
                     " values; the skeleton has ", channels, " channels"));
  }
  for (int c = 0; c < channels; ++c) {
    if (!std::isfinite(frame[c])) {
      return absl::InvalidArgumentError(
          absl::StrCat("frame ", frames_in_, " channel ",
                       header_.skeleton.ChannelLabel(c), " is not finite"));
    }
  }
  if (frames_in_ == 0 && !header_.reference_pose.empty()) {
    bool is_reference = true;
    for (int c = 0; c < channels; ++c) {
      is_reference &=
          ReferenceValue(
              frame[c], motion::IsRotation(header_.skeleton.channel(c).type)) ==
          header_.reference_pose[c];
    }
    if (is_reference) {
      if (stream_rate_) stream_rate_->SetFirstIntraIsReference();
      for (const std::unique_ptr<RateController>& rate : group_rate_) {
        if (rate) rate->SetFirstIntraIsReference();
      }
    }
  }
  TrackInput(frame);
  if (header_.mode == CodecMode::kBlock) {
    if (block_fill_ == 0) {
      block_target_ = BlockFramesFrom(
          frames_in_, header_.sample_rate_hz,
          MaxBlockFrames(header_.sample_rate_hz, config_.block_duration_s));
    }
    block_.row(block_fill_) =
        Eigen::Map<const Eigen::RowVectorXd>(frame.data(), channels);
    ++block_fill_;
    ++frames_in_;
    if (block_fill_ == block_target_) EmitBlock(out);
    return absl::OkStatus();
  }

  const bool intra = intra_requested_ || frames_in_ >= next_intra_frame_;
  if (intra) {
    intra_requested_ = false;
    next_intra_frame_ = frames_in_ + frames_per_intra_;
  }
  EncodedPacket packet;
  packet.reconstruction.setZero(1, channels);
  double* recon = packet.reconstruction.data();
  std::array<std::string, kNumJointGroups> payloads;
  // The index the stream's controller asks for before a cap moves it: a
  // payload holds its step only at that one (a coarser index that the cap
  // chose stands).
  const int asked = stream_rate_ ? stream_rate_->step_index() : -1;
  if (intra) FitIntraToCap(frame);
  const CapFit packet_fit =
      intra ? CapFit::kFits : FitPacketToCap(frame, &payloads, recon);
  for (int g = 0; g < kNumJointGroups && packet_fit != CapFit::kCoded; ++g) {
    if (!groups_[g]) continue;
    CapFit fit = packet_fit;
    if (fit == CapFit::kFits && !intra && group_rate_[g] &&
        config_.group_target_bps[g] > 0) {
      fit = FitGroupToCap(g, frame, &payloads[g], recon);
    }
    if (fit == CapFit::kCoded) continue;
    if (fit == CapFit::kSkip) {
      payloads[g].clear();  // a trial's
      groups_[g]->SkipFrame(frame.data(), recon);
      continue;
    }
    const int index = StepIndex(g);
    groups_[g]->EncodeFrame(
        frame.data(), intra,
        !intra && index == asked ? HeldStep(g, index) : index, recon,
        &payloads[g]);
  }
  packet.packet.first_frame = frames_in_;
  packet.packet.num_frames = 1;
  packet.packet.intra = intra;
  packet.packet.bytes = BuildPacket(intra, 0, payloads);
  ++frames_in_;
  AccountPacket(packet.packet, payloads);
  out->push_back(std::move(packet));
  return absl::OkStatus();
}

void StreamEncoder::TrackInput(absl::Span<const double> frame) {
  const bool first = previous_input_.empty();
  if (first) {
    previous_input_.assign(frame.begin(), frame.end());
    if (per_group_) {
      last_moved_.assign(frame.size(), std::numeric_limits<int64_t>::min() / 2);
      stretch_min_.assign(frame.begin(), frame.end());
      stretch_max_.assign(frame.begin(), frame.end());
    }
  }
  // A block's packet is still if each of its frames is.
  const bool opens_packet =
      header_.mode != CodecMode::kBlock || block_fill_ == 0;
  for (JointGroup g : motion::kAllJointGroups) {
    const std::vector<int>& channels = header_.skeleton.group_channels(g);
    const bool still =
        !first && std::all_of(channels.begin(), channels.end(), [&](int c) {
          return frame[c] == previous_input_[c];
        });
    bool& s = still_[static_cast<int>(g)];
    s = opens_packet ? still : s && still;
  }
  if (per_group_) {
    // A channel moves when its input since it last moved stops spanning a
    // still range (motion/still.h): exporters' rounding noise is no motion,
    // and it costs no bits at any quantizer.
    for (size_t c = 0; c < frame.size(); ++c) {
      const double lo = std::min(stretch_min_[c], frame[c]);
      const double hi = std::max(stretch_max_[c], frame[c]);
      if (motion::IsStill(hi - lo)) {
        stretch_min_[c] = lo;
        stretch_max_[c] = hi;
      } else {
        stretch_min_[c] = stretch_max_[c] = frame[c];
        last_moved_[c] = frames_in_;
      }
    }
  }
  std::copy(frame.begin(), frame.end(), previous_input_.begin());
  if (!per_group_) return;
  const double window = header_.sample_rate_hz;  // one second of frames
  for (JointGroup g : motion::kAllJointGroups) {
    RateController* rate = group_rate_[static_cast<int>(g)].get();
    if (rate == nullptr) continue;
    int moving = 0;
    for (int c : header_.skeleton.group_channels(g)) {
      moving += static_cast<double>(frames_in_ - last_moved_[c]) < window;
    }
    rate->SetGainChannels(moving);
  }
}

StreamEncoder::CapFit StreamEncoder::CodeUnderCap(
    RateController& rate, int channels, double* recon,
    const std::function<double(int, double*)>& code_at,
    const std::function<void()>& take_back) {
  // Every packet is tried (the bucket's bound is exact): at the
  // controller's index, kept if it fits.
  const double cap = rate.CapBits(1);
  const double bits = code_at(rate.step_index(), recon);
  if (bits <= cap) return CapFit::kCoded;
  take_back();
  std::vector<double> scratch(channels);
  auto bits_at = [&](int index) {
    const double b = code_at(index, scratch.data());
    take_back();
    return b;
  };
  return CoarsenToCap(rate, cap, bits, bits_at) ? CapFit::kFits : CapFit::kSkip;
}

void StreamEncoder::FitIntraToCap(absl::Span<const double> frame) {
  if (header_.mode != CodecMode::kLowDelay || config_.fixed_step_index >= 0) {
    return;
  }
  std::vector<double> scratch(frame.size());
  // Group g's intra payload at `index`, coded on a copy of its encoder.
  auto payload_at = [&](int g, int index) {
    GroupEncoder copy(*groups_[g]);
    std::string payload;
    copy.EncodeFrame(frame.data(), true, index, scratch.data(), &payload);
    return payload;
  };
  auto fit = [](RateController& rate,
                const std::function<double(int)>& bits_at) {
    const double cap = rate.CapBits(1);
    const int index = rate.step_index();
    if (bits_at(index) > cap) {
      rate.CodeNextAt(NearestIndexWithin(index, {0, cap}, bits_at));
    }
  };
  if (stream_rate_) {
    fit(*stream_rate_, [&](int index) {
      std::array<std::string, kNumJointGroups> payloads;
      for (int g = 0; g < kNumJointGroups; ++g) {
        if (groups_[g]) payloads[g] = payload_at(g, index);
      }
      return BuildPacket(true, 0, payloads).size() * 8.0;
    });
    return;
  }
  for (int g = 0; g < kNumJointGroups; ++g) {
    if (!groups_[g] || !group_rate_[g] || !(config_.group_target_bps[g] > 0)) {
      continue;
    }
    fit(*group_rate_[g], [&](int index) {
      const std::string payload = payload_at(g, index);
      return (payload.size() + (payload.empty() ? 0 : 1)) * 8.0;
    });
  }
}

StreamEncoder::CapFit StreamEncoder::FitPacketToCap(
    absl::Span<const double> frame,
    std::array<std::string, kNumJointGroups>* payloads, double* recon) {
  if (header_.mode != CodecMode::kLowDelay || !stream_rate_ ||
      config_.fixed_step_index >= 0) {
    return CapFit::kFits;
  }
  return CodeUnderCap(
      *stream_rate_, static_cast<int>(frame.size()), recon,
      [&](int index, double* out) {
        const bool asked = index == stream_rate_->step_index();
        for (int g = 0; g < kNumJointGroups; ++g) {
          if (!groups_[g]) continue;
          groups_[g]->EncodeTrialFrame(frame.data(),
                                       asked ? HeldStep(g, index) : index, out,
                                       &(*payloads)[g]);
        }
        return BuildPacket(false, 0, *payloads).size() * 8.0;
      },
      [&] {
        for (const auto& group : groups_) {
          if (group) group->TakeBack();
        }
      });
}

StreamEncoder::CapFit StreamEncoder::FitGroupToCap(
    int g, absl::Span<const double> frame, std::string* payload,
    double* recon) {
  // Lossless mode has its group controllers but drops nothing for them.
  if (header_.mode != CodecMode::kLowDelay) return CapFit::kFits;
  GroupEncoder& group = *groups_[g];
  return CodeUnderCap(
      *group_rate_[g], static_cast<int>(frame.size()), recon,
      [&](int index, double* out) {
        group.EncodeTrialFrame(frame.data(), index, out, payload);
        // What the group's controller counts: the payload and its length
        // byte.
        return payload->empty() ? 0.0 : (payload->size() + 1) * 8.0;
      },
      [&] { group.TakeBack(); });
}

int StreamEncoder::BlockIndex(RateController& rate, int64_t first, int frames,
                              int* last_index,
                              const std::function<double(int)>& bits_at) {
  // A block is known whole before it is coded, so it is tried (sizes only,
  // on copies of the group encoders) before it is coded: the index nearest
  // the last block's (a steady quantizer: the quality for the bits is best at
  // a constant one) whose size lands within kBlockBand of the bits wanted,
  // and fits the bucket (CapBits). The first second's blocks start from the
  // loop's index and search for 95 to 110 % (the operating point), and the
  // blocks of a file's last S seconds for 95 to 105 % (so that the mean
  // lands).
  const double cap = rate.CapBits(frames);
  const double wanted = rate.wanted_bits_per_frame() * frames;
  double lo = 1 - kBlockBand, hi = 1 + kBlockBand;
  int best = *last_index;
  if (SecondOfFrame(first, header_.sample_rate_hz) < 1 || *last_index < 0) {
    lo = 0.95, hi = 1.10;
    best = rate.step_index();
  } else if (rate.NearTheEnd()) {
    lo = 0.95, hi = 1.05;
  }
  best = NearestIndexWithin(
      best, {std::min(lo * wanted, cap), std::min(hi * wanted, cap)}, bits_at);
  if (bits_at(best) > cap) best = NearestIndexWithin(best, {0, cap}, bits_at);
  *last_index = best;
  rate.CodeNextAt(best);
  return best;
}

void StreamEncoder::EmitBlock(std::vector<EncodedPacket>* out) {
  const int frames = block_fill_;
  if (frames == 0) return;
  const int64_t first = frames_in_ - frames;
  const bool intra = intra_requested_ || first >= next_intra_frame_;
  if (intra) {
    intra_requested_ = false;
    next_intra_frame_ = first + frames_per_intra_;
  }
  EncodedPacket packet;
  const motion::FrameMatrix input = block_.topRows(frames);
  const int short_frames = frames == header_.block_frames ? 0 : frames;
  std::array<std::string, kNumJointGroups> payloads;
  // The trials: copies of a group's encoder that coded the block at an
  // index (sizes only), and their payloads; the copies go back to
  // trial_pool_ for the next block.
  struct Trial {
    int index;
    std::unique_ptr<GroupEncoder> encoder;
    std::string payload;
  };
  std::array<std::vector<Trial>, kNumJointGroups> trials;
  auto trial_at = [&](int g, int index) -> Trial* {
    for (Trial& t : trials[g]) {
      if (t.index == index) return &t;
    }
    return nullptr;
  };
  // Codes the block with every group's encoder at `index` (or, if negative,
  // the group's own index), which becomes their state: a trial at that
  // index is kept and finished instead of coded again.
  auto encode_at = [&](int index) {
    packet.reconstruction.setZero(frames, header_.skeleton.num_channels());
    for (int g = 0; g < kNumJointGroups; ++g) {
      if (!groups_[g]) continue;
      const int i = index >= 0 ? index : StepIndex(g);
      if (Trial* t = trial_at(g, i)) {
        std::swap(groups_[g], t->encoder);  // the old one to the pool
        groups_[g]->FinishBlock(&packet.reconstruction);
        payloads[g] = std::move(t->payload);
        continue;
      }
      groups_[g]->EncodeBlock(input, intra, i, &packet.reconstruction,
                              &payloads[g]);
    }
  };
  if (stream_rate_ || per_group_) {
    for (auto& group : groups_) {
      if (group) group->PrepareBlock(input, intra);
    }
    // The trials code on copies and only measure the size; the winner's is
    // then kept. All share the quantizer-independent part.
    auto payload_at = [&](int g, int index) {
      if (const Trial* t = trial_at(g, index)) {
        payloads[g] = t->payload;
        return;
      }
      std::unique_ptr<GroupEncoder> copy;
      if (trial_pool_[g].empty()) {
        copy = std::make_unique<GroupEncoder>(*groups_[g]);
      } else {
        copy = std::move(trial_pool_[g].back());
        trial_pool_[g].pop_back();
        copy->AssignForBlockTrial(*groups_[g]);
      }
      copy->EncodeBlock(input, intra, index, nullptr, &payloads[g]);
      trials[g].push_back({index, std::move(copy), payloads[g]});
    };
    if (stream_rate_) {
      const int index = BlockIndex(
          *stream_rate_, first, frames, &last_block_index_[kNumJointGroups],
          [&](int index) {
            for (int g = 0; g < kNumJointGroups; ++g) {
              if (groups_[g]) payload_at(g, index);
            }
            return BuildPacket(intra, short_frames, payloads).size() * 8.0;
          });
      encode_at(index);
    } else {
      // Per-group targets: each group's payload (and its length byte, as
      // AccountPacket counts it) against its own controller.
      for (int g = 0; g < kNumJointGroups; ++g) {
        if (!groups_[g] || !group_rate_[g]) continue;
        BlockIndex(
            *group_rate_[g], first, frames, &last_block_index_[g],
            [&](int index) {
              payload_at(g, index);
              return (payloads[g].size() + (payloads[g].empty() ? 0 : 1)) * 8.0;
            });
      }
      encode_at(-1);
    }
  } else {
    encode_at(-1);
  }
  for (int g = 0; g < kNumJointGroups; ++g) {
    for (Trial& t : trials[g]) trial_pool_[g].push_back(std::move(t.encoder));
  }
  packet.packet.first_frame = first;
  packet.packet.num_frames = frames;
  packet.packet.intra = intra;
  packet.packet.bytes = BuildPacket(intra, short_frames, payloads);
  block_fill_ = 0;
  AccountPacket(packet.packet, payloads);
  out->push_back(std::move(packet));
}

void StreamEncoder::Flush(std::vector<EncodedPacket>* out) {
  if (header_.mode == CodecMode::kBlock) EmitBlock(out);
  // The end of the stream has the last word on reach (EndOfStream may
  // report a clip too short for a window, or withdraw a report whose mean
  // landed): the report is of the first controller out of reach then.
  if (stream_rate_) stream_rate_->EndOfStream();
  for (const std::unique_ptr<RateController>& rate : group_rate_) {
    if (rate) rate->EndOfStream();
  }
  warning_group_ = kNoWarning;
  NoteReach();
}

}  // namespace mocast::codec
