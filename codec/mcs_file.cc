#include "codec/mcs_file.h"

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "codec/container.h"
#include "codec/stream_decoder.h"
#include "motion/status_macros.h"

namespace mocast::codec {

namespace {
constexpr uint8_t kEmptyPacket[2] = {0, 0};
}  // namespace

std::string WriteMcs(const StreamHeader& header,
                     const std::vector<Packet>& packets) {
  std::string out;
  ContainerWriter writer(&out);
  const std::string blob = SerializeStreamHeader(header);
  writer.WriteHeader(AsBytes(blob)).IgnoreError();
  for (const Packet& p : packets) {
    if (p.bytes.empty()) {
      writer.WritePacket(absl::Span<const uint8_t>(kEmptyPacket, 2))
          .IgnoreError();
    } else {
      writer.WritePacket(AsBytes(p.bytes)).IgnoreError();
    }
  }
  writer.Finish().IgnoreError();
  return out;
}

absl::StatusOr<McsFile> ReadMcs(absl::Span<const uint8_t> bytes) {
  ContainerReader reader(bytes);
  ASSIGN_OR_RETURN(ContainerHeader container, reader.ReadHeader());
  McsFile file;
  ASSIGN_OR_RETURN(file.header, ParseStreamHeader(container.blob));
  while (true) {
    absl::StatusOr<std::optional<absl::Span<const uint8_t>>> packet =
        reader.NextPacket();
    if (!packet.ok()) {
      file.damage = packet.status();
      break;
    }
    if (!packet->has_value()) break;
    file.packets.emplace_back((*packet)->begin(), (*packet)->end());
  }
  return file;
}

motion::Clip DecodeMcs(const McsFile& file, absl::Status* damage) {
  motion::Clip clip;
  clip.skeleton = file.header.skeleton;
  clip.sample_rate_hz = file.header.sample_rate_hz;
  *damage = file.damage;
  absl::StatusOr<std::unique_ptr<StreamDecoder>> decoder =
      StreamDecoder::Create(file.header);
  if (!decoder.ok()) {
    *damage = decoder.status();
    return clip;
  }
  std::vector<motion::FrameMatrix> chunks;
  int64_t total = 0;
  motion::FrameMatrix frames;
  for (size_t i = 0; i < file.packets.size(); ++i) {
    absl::Status s = (*decoder)->Decode(AsBytes(file.packets[i]), &frames);
    if (!s.ok()) {
      *damage = absl::Status(s.code(), absl::StrCat("packet ", i, " (frame ",
                                                    total, "): ", s.message()));
      break;
    }
    total += frames.rows();
    chunks.push_back(frames);
  }
  clip.frames.resize(total, clip.skeleton.num_channels());
  int64_t row = 0;
  for (const motion::FrameMatrix& c : chunks) {
    clip.frames.middleRows(row, c.rows()) = c;
    row += c.rows();
  }
  return clip;
}

}  // namespace mocast::codec
