#include "client/codec_commands.h"

#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/commands.h"
#include "codec/byte_io.h"
#include "codec/mcs_file.h"
#include "codec/rate_controller.h"
#include "codec/stream_encoder.h"
#include "metrics/clip_quality.h"
#include "motion/bvh.h"
#include "motion/status_macros.h"

namespace mocast::client {

absl::StatusOr<EncodeSummary> EncodeClipToFile(
    const motion::Clip& clip, const codec::EncoderConfig& config,
    const std::string& out_path) {
  // A file's length is known before its first frame: the rate control
  // lands the mean of a short clip with it (EncoderConfig::total_frames).
  codec::EncoderConfig with_length = config;
  if (with_length.total_frames <= 0) {
    with_length.total_frames = clip.num_frames();
  }
  // Intra frames are coded relative to the clip's first frame (sent once,
  // in the header): EncoderConfig::reference_pose.
  if (with_length.reference_pose.empty()) {
    with_length.reference_pose = codec::FirstFrameReference(clip);
  }
  ASSIGN_OR_RETURN(std::unique_ptr<codec::StreamEncoder> encoder,
                   codec::StreamEncoder::Create(
                       clip.skeleton, clip.sample_rate_hz, with_length));
  motion::Clip decoded;
  decoded.skeleton = clip.skeleton;
  decoded.sample_rate_hz = clip.sample_rate_hz;
  decoded.frames.setZero(clip.num_frames(), clip.num_channels());
  std::vector<codec::Packet> packets;
  std::vector<codec::EncodedPacket> out;
  auto take = [&] {
    for (codec::EncodedPacket& p : out) {
      decoded.frames.middleRows(p.packet.first_frame, p.packet.num_frames) =
          p.reconstruction;
      packets.push_back(std::move(p.packet));
    }
    out.clear();
  };
  for (int f = 0; f < clip.num_frames(); ++f) {
    RETURN_IF_ERROR(
        encoder->Encode(absl::Span<const double>(clip.frames.row(f).data(),
                                                 clip.num_channels()),
                        &out));
    take();
  }
  encoder->Flush(&out);
  take();
  const std::string file = codec::WriteMcs(encoder->header(), packets);
  std::ofstream stream(out_path, std::ios::binary | std::ios::trunc);
  stream.write(file.data(), static_cast<std::streamsize>(file.size()));
  stream.close();
  if (!stream) {
    return absl::PermissionDeniedError(
        absl::StrCat(out_path, ": cannot write"));
  }
  EncodeSummary s;
  s.frames = clip.num_frames();
  const int64_t first_counted =
      codec::FirstFrameOfSecond(1, clip.sample_rate_hz);
  int64_t bytes_after_1s = 0;
  for (const codec::Packet& p : packets) {
    s.packet_bytes += static_cast<int64_t>(p.bytes.size());
    s.empty_packets += p.bytes.empty();
    if (p.first_frame >= first_counted) {
      bytes_after_1s += static_cast<int64_t>(p.bytes.size());
    }
  }
  if (clip.num_frames() > first_counted) {
    s.bps_after_1s = bytes_after_1s * 8.0 * clip.sample_rate_hz /
                     static_cast<double>(clip.num_frames() - first_counted);
  }
  s.file_bytes = static_cast<int64_t>(file.size());
  s.bps = clip.duration_s() > 0 ? s.packet_bytes * 8 / clip.duration_s() : 0;
  s.rate_warning = encoder->rate_warning();
  ASSIGN_OR_RETURN(metrics::ClipQuality q,
                   metrics::MeasureClipQuality(clip, decoded));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  s.psnr_db = q.stream.rotation.psnr_db.value_or(kInf);
  s.vpsnr_db = q.stream.rotation.vpsnr_db.value_or(kInf);
  s.translation_psnr_db = q.stream.translation.psnr_db.value_or(kInf);
  s.translation_vpsnr_db = q.stream.translation.vpsnr_db.value_or(kInf);
  std::string coded_names;
  std::vector<int> coded_rotations;
  bool left_out = false;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    const std::vector<int>& channels = clip.skeleton.group_channels(g);
    if (!codec::HasGroup(config.groups, g)) {
      left_out |= !channels.empty();
      continue;
    }
    if (channels.empty()) continue;
    absl::StrAppend(&coded_names, coded_names.empty() ? "" : ",",
                    motion::JointGroupName(g));
    for (int c : channels) {
      if (motion::IsRotation(clip.skeleton.channel(c).type)) {
        coded_rotations.push_back(c);
      }
    }
  }
  if (left_out) {
    const metrics::PooledErrors coded =
        metrics::PoolDofErrors(q.dofs, coded_rotations);
    s.coded_groups = coded_names;
    s.coded_psnr_db = coded.psnr_db.value_or(kInf);
    s.coded_vpsnr_db = coded.vpsnr_db.value_or(kInf);
    s.coded_still = coded.still;
  }
  return s;
}

absl::StatusOr<motion::Clip> DecodeFile(const std::string& path,
                                        absl::Status* damage) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string bytes = buffer.str();
  absl::StatusOr<codec::McsFile> file = codec::ReadMcs(codec::AsBytes(bytes));
  if (!file.ok()) {
    return absl::Status(file.status().code(),
                        absl::StrCat(path, ": ", file.status().message()));
  }
  return codec::DecodeMcs(*file, damage);
}

namespace {

void Fail(const char* command, const absl::Status& status) {
  std::fprintf(stderr, "mocast %s: %s\n", command,
               std::string(status.message()).c_str());
  CommandResult() = 1;
}

}  // namespace

void AddEncodeCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "encode",
      "Encode a BVH clip into a .mcs file with the mocast codec at a target "
      "rate; prints the rate reached (every packet byte, and the mean after "
      "the first second, which the rate promise is about) and the stream "
      "PSNR and VPSNR of the reconstruction, and says so when a target lies "
      "out of reach (below what the coarsest quantizer spends or above what "
      "the finest does, so that the mean after the first second missed 5 % "
      "or a second after the first two missed 25 %).");
  static std::string in, out, mode = "low-delay", groups = "all", group_rates;
  static double rate = 4000, intra_s = 0, step = 0, rate_buffer_s = 2.0;
  cmd->add_option("IN", in, "BVH file")->required();
  cmd->add_option("-o,--out", out, ".mcs file to write")->required();
  cmd->add_option("--rate", rate,
                  "Target rate of the whole stream in bit/s (lossy modes)")
      ->capture_default_str();
  cmd->add_option("--step", step,
                  "Constant quality instead of a target rate (lossy modes): "
                  "the rotation quantizer step in degrees, rounded to the "
                  "codec's steps of 2^(1/8) (translations: the same step "
                  "scaled to the skeleton's size); the rate then follows the "
                  "motion and --rate is ignored. 0: use --rate")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  cmd->add_option("--mode", mode,
                  "low-delay (one packet per frame, no delay), block "
                  "(transform over 0.5 s blocks) or lossless (float32 "
                  "values back bit for bit)")
      ->capture_default_str();
  cmd->add_option("--groups", groups,
                  "Comma-separated joint groups to code (root_torso, "
                  "neck_head, left_arm, left_hand, right_arm, right_hand, "
                  "left_leg, right_leg) or all. The others decode as 0; the "
                  "quality of the coded groups alone is printed too")
      ->capture_default_str();
  cmd->add_option("--group-rates", group_rates,
                  "Per-group targets instead of --rate (lossy modes): "
                  "comma-separated GROUP=BPS, e.g. "
                  "left_hand=2000,right_hand=2000; each group gets its own "
                  "rate control, and coded groups without a target the "
                  "coarsest quantizer (leave them out with --groups)");
  cmd->add_option("--rate-buffer", rate_buffer_s,
                  "The rate's buffer S in seconds (0.25 to 10): every "
                  "interval of the stream spends at most the target x (its "
                  "length + S), and the mean after the first S seconds lands "
                  "on the target")
      ->capture_default_str();
  cmd->add_option("--intra-interval", intra_s,
                  "Seconds between intra frames (where decoding can start, "
                  "for seeking); 0: only the first frame")
      ->capture_default_str();
  cmd->callback([] {
    codec::EncoderConfig config;
    std::optional<codec::CodecMode> m = codec::ParseCodecMode(mode);
    if (!m) {
      return Fail("encode", absl::InvalidArgumentError(absl::StrCat(
                                "unknown mode '", mode,
                                "' (low-delay, block or lossless)")));
    }
    config.mode = *m;
    std::string error;
    std::optional<codec::GroupMask> mask =
        codec::ParseGroupList(groups, &error);
    if (!mask) return Fail("encode", absl::InvalidArgumentError(error));
    config.groups = *mask;
    config.target_bps = rate;
    if (!group_rates.empty() &&
        !codec::ParseGroupRates(group_rates, &config.group_target_bps,
                                &error)) {
      return Fail("encode", absl::InvalidArgumentError(
                                absl::StrCat("--group-rates: ", error)));
    }
    if (step > 0) config.fixed_step_index = codec::IndexForStep(step);
    config.intra_interval_s = intra_s;
    config.rate_buffer_s = rate_buffer_s;
    absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(in);
    if (!clip.ok()) return Fail("encode", clip.status());
    absl::StatusOr<EncodeSummary> s = EncodeClipToFile(*clip, config, out);
    if (!s.ok()) return Fail("encode", s.status());
    if (!s->rate_warning.empty()) {
      std::fprintf(stderr, "mocast encode: %s\n", s->rate_warning.c_str());
    }
    const std::string setting =
        config.mode == codec::CodecMode::kLossless ? std::string("bit for bit")
        : step > 0
            ? absl::StrFormat("step %.4g degrees",
                              codec::StepForIndex(config.fixed_step_index))
        : !group_rates.empty() ? absl::StrCat("group targets ", group_rates)
                               : absl::StrFormat("target %.0f bit/s", rate);
    std::printf(
        "%s: %lld frames, mode %s, %s\n"
        "rate:        %.1f bit/s (%lld packet bytes, %lld packets of 0 bytes; "
        "file %lld bytes)\n"
        "after 1 s:   %.1f bit/s\n"
        "stream PSNR: %.2f dB   VPSNR: %.2f dB\n"
        "translation: PSNR %.2f dB   VPSNR %.2f dB\n",
        out.c_str(), static_cast<long long>(s->frames), mode.c_str(),
        setting.c_str(), s->bps, static_cast<long long>(s->packet_bytes),
        static_cast<long long>(s->empty_packets),
        static_cast<long long>(s->file_bytes), s->bps_after_1s, s->psnr_db,
        s->vpsnr_db, s->translation_psnr_db, s->translation_vpsnr_db);
    if (!s->coded_groups.empty() && s->coded_still) {
      std::printf("coded groups (%s): still (no rotation DOF moves: no PSNR)\n",
                  s->coded_groups.c_str());
    } else if (!s->coded_groups.empty()) {
      std::printf(
          "coded groups (%s): PSNR %.2f dB   VPSNR %.2f dB (rotations; the "
          "stream measures above count the groups left out, decoded as 0)\n",
          s->coded_groups.c_str(), s->coded_psnr_db, s->coded_vpsnr_db);
    }
  });
}

void AddDecodeCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "decode",
      "Decode a .mcs file to BVH. A damaged file decodes up to the damage, "
      "writes those frames, says where the damage is and exits 1.");
  static std::string in, out;
  cmd->add_option("IN", in, ".mcs file")->required();
  cmd->add_option("-o,--out", out, "BVH file to write")->required();
  cmd->callback([] {
    absl::Status damage;
    absl::StatusOr<motion::Clip> clip = DecodeFile(in, &damage);
    if (!clip.ok()) return Fail("decode", clip.status());
    if (absl::Status s = motion::WriteBvhFile(*clip, out); !s.ok()) {
      return Fail("decode", s);
    }
    std::printf("%s: %d frames at %.6g Hz\n", out.c_str(), clip->num_frames(),
                clip->sample_rate_hz);
    if (!damage.ok()) {
      Fail("decode", absl::DataLossError(absl::StrCat(
                         in, ": damaged after frame ", clip->num_frames(), ": ",
                         damage.message())));
    }
  });
}

}  // namespace mocast::client
