// libFuzzer target for the stream decoders: the input is tried as a stream
// header blob (ParseStreamHeader), as a whole .mcs file (ReadMcs +
// DecodeMcs; .ci/run seeds the corpus with the golden files of tests/data,
// without which the file path was never reached: 0 of DecodeMcs's 69 edges
// in 60 s) and as a sequence of packets, each
// prefixed by one length byte, for a low-delay, a block and a lossless
// stream of a small skeleton, and a low-delay and a block stream with a
// reference pose near +-180 degrees and far from the offsets. Every outcome is
// fine except a crash, a hang or a sanitizer report.
#include <cstddef>
#include <cstdint>
#include <memory>

#include "codec/mcs_file.h"
#include "codec/stream_decoder.h"
#include "codec/stream_header.h"

namespace {

using mocast::codec::CodecMode;

mocast::codec::StreamHeader MakeHeader(CodecMode mode, bool reference = false) {
  std::vector<mocast::motion::Joint> joints(3);
  joints[0].name = "Hips";
  joints[0].channels = {mocast::motion::ChannelType::kXPosition,
                        mocast::motion::ChannelType::kYPosition,
                        mocast::motion::ChannelType::kZRotation};
  joints[1].name = "LeftUpLeg";
  joints[1].parent = 0;
  joints[1].offset = {1, -1, 0};
  joints[1].channels = {mocast::motion::ChannelType::kXRotation,
                        mocast::motion::ChannelType::kZRotation};
  joints[2].name = "LeftHand";
  joints[2].parent = 0;
  joints[2].offset = {2, 3, 0};
  joints[2].channels = {mocast::motion::ChannelType::kYRotation};
  mocast::codec::StreamHeader h;
  h.skeleton = mocast::motion::Skeleton::Create(joints).value();
  h.sample_rate_hz = 30;
  h.mode = mode;
  h.block_frames = mode == CodecMode::kBlock ? 8 : 1;
  if (reference) h.reference_pose = {1e6, -3, 179.5, -179.9, 90, -90};
  return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::Span<const uint8_t> bytes(data, size);
  mocast::codec::ParseStreamHeader(bytes).IgnoreError();
  absl::StatusOr<mocast::codec::McsFile> file = mocast::codec::ReadMcs(bytes);
  if (file.ok()) {
    absl::Status damage;
    mocast::codec::DecodeMcs(*file, &damage);
  }
  static const mocast::codec::StreamHeader headers[] = {
      MakeHeader(CodecMode::kLowDelay), MakeHeader(CodecMode::kBlock),
      MakeHeader(CodecMode::kLossless), MakeHeader(CodecMode::kLowDelay, true),
      MakeHeader(CodecMode::kBlock, true)};
  for (const auto& header : headers) {
    auto decoder = mocast::codec::StreamDecoder::Create(header).value();
    mocast::motion::FrameMatrix frames;
    size_t pos = 0;
    while (pos < size) {
      const size_t n = std::min<size_t>(data[pos], size - pos - 1);
      decoder->Decode(bytes.subspan(pos + 1, n), &frames).IgnoreError();
      pos += 1 + n;
    }
  }
  return 0;
}
