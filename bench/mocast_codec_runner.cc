#include "bench/mocast_codec_runner.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "codec/packet.h"
#include "codec/rate_controller.h"
#include "codec/stream_decoder.h"
#include "codec/stream_encoder.h"
#include "metrics/clip_quality.h"
#include "motion/status_macros.h"

namespace mocast::bench {

absl::StatusOr<CodecRun> RunMocastCodec(const motion::Clip& clip,
                                        const codec::EncoderConfig& config) {
  // The stream's first frame as the reference pose, as `mocast encode` and
  // `mocast ingest` give it: known when the stream starts.
  codec::EncoderConfig with_reference = config;
  if (with_reference.reference_pose.empty()) {
    with_reference.reference_pose = codec::FirstFrameReference(clip);
  }
  ASSIGN_OR_RETURN(std::unique_ptr<codec::StreamEncoder> encoder,
                   codec::StreamEncoder::Create(
                       clip.skeleton, clip.sample_rate_hz, with_reference));
  ASSIGN_OR_RETURN(std::unique_ptr<codec::StreamDecoder> decoder,
                   codec::StreamDecoder::Create(encoder->header()));
  CodecRun run;
  run.decoded.skeleton = clip.skeleton;
  run.decoded.sample_rate_hz = clip.sample_rate_hz;
  run.decoded.frames.setZero(clip.num_frames(), clip.num_channels());
  // The first frame of calendar second 1 (the rate promise's seconds).
  const int64_t first_second =
      codec::FirstFrameOfSecond(1, clip.sample_rate_hz);
  int64_t bytes_after_1s = 0;
  std::array<double, motion::kNumJointGroups> group_bits{};  // every packet
  std::vector<codec::EncodedPacket> packets;
  motion::FrameMatrix decoded;
  auto drain = [&]() -> absl::Status {
    for (const codec::EncodedPacket& p : packets) {
      run.bytes += static_cast<int64_t>(p.packet.bytes.size());
      const size_t second =
          static_cast<size_t>(p.packet.first_frame / clip.sample_rate_hz);
      if (run.bits_per_second.size() <= second) {
        run.bits_per_second.resize(second + 1, 0.0);
      }
      run.bits_per_second[second] += p.packet.bytes.size() * 8.0;
      run.packets.push_back({p.packet.first_frame,
                             static_cast<int64_t>(p.packet.bytes.size()),
                             p.packet.intra});
      if (absl::StatusOr<codec::PacketView> view =
              codec::ParsePacket(codec::AsBytes(p.packet.bytes));
          view.ok()) {
        int64_t payload = 0;
        for (int g = 0; g < motion::kNumJointGroups; ++g) {
          const auto& span = view->payloads[g];
          payload += static_cast<int64_t>(span.size());
          run.payloads += !span.empty();
          if (span.empty()) continue;
          group_bits[g] += 8.0 * (span.size() + 1);
          if (p.packet.first_frame >= first_second) {
            run.group_bps_after_1s[g] += 8.0 * (span.size() + 1);
          }
        }
        run.framing_bytes +=
            static_cast<int64_t>(p.packet.bytes.size()) - payload;
      }
      if (p.packet.first_frame >= first_second) {
        bytes_after_1s += static_cast<int64_t>(p.packet.bytes.size());
      }
      RETURN_IF_ERROR(
          decoder->Decode(codec::AsBytes(p.packet.bytes), &decoded));
      if (decoded.rows() != p.reconstruction.rows() ||
          (decoded.array() != p.reconstruction.array()).any()) {
        return absl::InternalError(absl::StrCat(
            "decoder output differs from the encoder's reconstruction at "
            "frame ",
            p.packet.first_frame));
      }
      run.decoded.frames.middleRows(p.packet.first_frame, decoded.rows()) =
          decoded;
    }
    packets.clear();
    return absl::OkStatus();
  };
  for (int f = 0; f < clip.num_frames(); ++f) {
    RETURN_IF_ERROR(
        encoder->Encode(absl::Span<const double>(clip.frames.row(f).data(),
                                                 clip.num_channels()),
                        &packets));
    RETURN_IF_ERROR(drain());
  }
  encoder->Flush(&packets);
  RETURN_IF_ERROR(drain());
  run.bps = run.bytes * 8.0 / clip.duration_s();
  const double rest_s =
      (clip.num_frames() - first_second) / clip.sample_rate_hz;
  run.bps_after_1s = rest_s > 0 ? bytes_after_1s * 8.0 / rest_s : run.bps;
  // A clip of 1 s or less has nothing after its first second: the whole
  // clip, as for the stream.
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    double& bps = run.group_bps_after_1s[g];
    bps = rest_s > 0 ? bps / rest_s : group_bits[g] / clip.duration_s();
  }
  run.rate_warning = encoder->rate_warning();
  ASSIGN_OR_RETURN(metrics::ClipQuality quality,
                   metrics::MeasureClipQuality(clip, run.decoded));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  run.psnr_db = quality.stream.rotation.psnr_db.value_or(kInf);
  run.vpsnr_db = quality.stream.rotation.vpsnr_db.value_or(kInf);
  run.translation_vpsnr_db = quality.stream.translation.vpsnr_db.value_or(kInf);
  return run;
}

}  // namespace mocast::bench
