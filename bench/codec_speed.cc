// codec_speed: encode and decode throughput of mocast's codec on one core,
// in channel-samples per second (frames * channels / second), for each mode:
// low-delay and block at a mid rate, and lossless. The clip (default: the
// bundled tests/data/cmu-max_131_01.bvh) is looped, as a stream that
// restarts, until each measurement has used at least --seconds of CPU time.
// Passes over the clip's frames (StreamEncoder::Encode, keeping the packet
// bytes) and over the packets (StreamDecoder::Decode) are timed, by the
// thread's CPU time (the throughput on one core, whatever else the machine
// runs) and by std::chrono::steady_clock. bench/README.md describes it.
//
//   codec_speed [--seconds S] [--target-bps R] [CLIP.bvh]
#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "codec/codec_config.h"
#include "codec/stream_decoder.h"
#include "codec/stream_encoder.h"
#include "motion/bvh.h"
#include "motion/clip.h"
#include "motion/status_macros.h"

namespace mocast::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kEncodeTarget = 5e6;  // channel-samples per second
constexpr double kDecodeTarget = 10e6;

// Elapsed wall time (std::chrono::steady_clock) and CPU time of the calling
// thread (so that other processes on a shared machine do not count).
struct Timer {
  Clock::time_point wall = Clock::now();
  double cpu = ThreadCpuSeconds();

  static double ThreadCpuSeconds() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
  }
};

struct Elapsed {
  double wall_s = 0;
  double cpu_s = 0;
  void Add(const Timer& since) {
    wall_s += std::chrono::duration<double>(Clock::now() - since.wall).count();
    cpu_s += Timer::ThreadCpuSeconds() - since.cpu;
  }
};

struct Speed {
  int64_t frames_encoded = 0;
  Elapsed encode;
  int64_t frames_decoded = 0;
  Elapsed decode;
  double bps = 0;  // the rate the encoder reached
};

// Encodes the looped clip, one timed pass over its frames at a time, until
// the encoder has used `min_seconds` of CPU time, keeping the packets; then
// decodes those packets again and again (a new decoder per pass: the first
// packet is intra) until the decoder has too.
absl::StatusOr<Speed> Measure(const motion::Clip& clip,
                              const codec::EncoderConfig& config,
                              double min_seconds) {
  // The first frame as the reference pose, as `mocast encode` gives it.
  codec::EncoderConfig with_reference = config;
  with_reference.reference_pose = codec::FirstFrameReference(clip);
  ASSIGN_OR_RETURN(std::unique_ptr<codec::StreamEncoder> encoder,
                   codec::StreamEncoder::Create(
                       clip.skeleton, clip.sample_rate_hz, with_reference));
  Speed speed;
  std::vector<std::string> packets;
  std::vector<codec::EncodedPacket> out;
  int64_t bytes = 0;
  auto keep = [&]() {
    for (codec::EncodedPacket& p : out) {
      bytes += static_cast<int64_t>(p.packet.bytes.size());
      packets.push_back(std::move(p.packet.bytes));
    }
    out.clear();
  };
  while (speed.encode.cpu_s < min_seconds) {
    const Timer pass;
    for (int f = 0; f < clip.num_frames(); ++f) {
      RETURN_IF_ERROR(
          encoder->Encode(absl::Span<const double>(clip.frames.row(f).data(),
                                                   clip.num_channels()),
                          &out));
      keep();
    }
    speed.encode.Add(pass);
    speed.frames_encoded += clip.num_frames();
  }
  const Timer flush;
  encoder->Flush(&out);
  keep();
  speed.encode.Add(flush);
  speed.bps = bytes * 8.0 * clip.sample_rate_hz / speed.frames_encoded;

  motion::FrameMatrix frames;
  while (speed.decode.cpu_s < min_seconds) {
    const Timer pass;
    ASSIGN_OR_RETURN(std::unique_ptr<codec::StreamDecoder> decoder,
                     codec::StreamDecoder::Create(encoder->header()));
    int64_t frames_out = 0;
    for (const std::string& p : packets) {
      RETURN_IF_ERROR(decoder->Decode(codec::AsBytes(p), &frames));
      frames_out += frames.rows();
    }
    speed.decode.Add(pass);
    if (frames_out != speed.frames_encoded) {
      return absl::InternalError(absl::StrCat(
          "decoded ", frames_out, " frames of ", speed.frames_encoded));
    }
    speed.frames_decoded += frames_out;
  }
  return speed;
}

int Main(int argc, char** argv) {
  CLI::App app{
      "codec_speed: mocast codec throughput on one core, in channel-samples "
      "per second (bench/README.md)"};
  std::string path = MOCAST_DEFAULT_SPEED_CLIP;
  double min_seconds = 2;
  double target_bps = 16000;
  std::string only;
  app.add_option("clip", path,
                 "BVH clip to loop (default: " MOCAST_DEFAULT_SPEED_CLIP ")");
  app.add_option("--seconds", min_seconds,
                 "minimum timed seconds per measurement")
      ->check(CLI::PositiveNumber);
  app.add_option("--target-bps", target_bps,
                 "target rate of the low-delay and block modes")
      ->check(CLI::PositiveNumber);
  app.add_option("--mode", only,
                 "measure only this mode (low-delay, block or lossless)")
      ->check([](const std::string& m) {
        return codec::ParseCodecMode(m) ? std::string()
                                        : "low-delay, block or lossless";
      });
  CLI11_PARSE(app, argc, argv);

  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(path);
  if (!clip.ok()) {
    std::fprintf(stderr, "codec_speed: %s\n",
                 std::string(clip.status().message()).c_str());
    return 1;
  }
  std::printf("codec_speed: %s, %d frames, %d channels, %.6g Hz; one core\n",
              path.c_str(), clip->num_frames(), clip->num_channels(),
              clip->sample_rate_hz);
  std::printf("%-10s %11s %11s %9s %-9s %11s %9s %s\n", "mode", "rate bit/s",
              "encode M/s", "(wall)", "target", "decode M/s", "(wall)",
              "target");
  bool all_met = true;
  for (codec::CodecMode mode :
       {codec::CodecMode::kLowDelay, codec::CodecMode::kBlock,
        codec::CodecMode::kLossless}) {
    if (!only.empty() && codec::ParseCodecMode(only) != mode) continue;
    codec::EncoderConfig config;
    config.mode = mode;
    config.target_bps = target_bps;
    absl::StatusOr<Speed> speed = Measure(*clip, config, min_seconds);
    const std::string name(codec::CodecModeName(mode));
    if (!speed.ok()) {
      std::fprintf(stderr, "codec_speed: %s: %s\n", name.c_str(),
                   std::string(speed.status().message()).c_str());
      return 1;
    }
    const double encoded =
        speed->frames_encoded * static_cast<double>(clip->num_channels());
    const double decoded =
        speed->frames_decoded * static_cast<double>(clip->num_channels());
    const double encode = encoded / speed->encode.cpu_s;
    const double decode = decoded / speed->decode.cpu_s;
    const bool encode_met = encode >= kEncodeTarget;
    const bool decode_met = decode >= kDecodeTarget;
    all_met &= encode_met && decode_met;
    std::printf("%-10s %11.0f %11.2f %9.2f %-9s %11.2f %9.2f %s\n",
                name.c_str(), speed->bps, encode / 1e6,
                encoded / speed->encode.wall_s / 1e6,
                encode_met ? ">=5 met" : ">=5 NOT", decode / 1e6,
                decoded / speed->decode.wall_s / 1e6,
                decode_met ? ">=10 met" : ">=10 NOT");
  }
  std::printf(
      "M/s: millions of channel-samples (frames x channels) per second of "
      "this thread's CPU time;\n(wall): the same per second of wall-clock "
      "time, equal on an idle machine. %s\n",
      all_met ? "All targets met." : "Not all targets met.");
  return 0;
}

}  // namespace
}  // namespace mocast::bench

int main(int argc, char** argv) { return mocast::bench::Main(argc, argv); }
