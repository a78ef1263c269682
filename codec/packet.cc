#include "codec/packet.h"

#include <bit>

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "motion/status_macros.h"

namespace mocast::codec {

namespace {

std::string Assemble(bool intra, int short_block_frames, GroupMask present,
                     const std::array<absl::Span<const uint8_t>,
                                      motion::kNumJointGroups>& payloads) {
  std::string out;
  if (!intra && short_block_frames == 0 && present == 0) return out;
  uint8_t flags = intra ? kPacketIntra : 0;
  if (short_block_frames > 0) flags |= kPacketShortBlock;
  PutFixed8(&out, flags);
  if (short_block_frames > 0) {
    PutVarint64(&out, static_cast<uint64_t>(short_block_frames));
  }
  PutFixed8(&out, present);
  // Every present payload but the last is length-prefixed; the last runs to
  // the end of the packet.
  const int last = present == 0 ? -1 : 7 - std::countl_zero(present);
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    if ((present >> g & 1) && g != last) {
      PutVarint64(&out, payloads[g].size());
    }
  }
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    if (present >> g & 1) out.append(payloads[g].begin(), payloads[g].end());
  }
  return out;
}

}  // namespace

std::string BuildPacket(
    bool intra, int short_block_frames,
    const std::array<std::string, motion::kNumJointGroups>& payloads) {
  GroupMask present = 0;
  std::array<absl::Span<const uint8_t>, motion::kNumJointGroups> spans;
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    spans[g] = AsBytes(payloads[g]);
    if (!payloads[g].empty()) present |= static_cast<GroupMask>(1u << g);
  }
  return Assemble(intra, short_block_frames, present, spans);
}

absl::StatusOr<PacketView> ParsePacket(absl::Span<const uint8_t> bytes) {
  PacketView view;
  if (bytes.empty()) return view;
  ByteReader in(bytes);
  ASSIGN_OR_RETURN(uint8_t flags, in.ReadFixed8());
  if (flags & ~kPacketKnownFlags) {
    return absl::DataLossError(
        absl::StrCat("packet has unknown flags 0x", absl::Hex(flags)));
  }
  view.intra = flags & kPacketIntra;
  if (flags & kPacketShortBlock) {
    ASSIGN_OR_RETURN(uint64_t frames, in.ReadVarint64());
    if (frames < 1 || frames > (1 << 16)) {
      return absl::DataLossError(absl::StrCat("bad block length ", frames));
    }
    view.short_block_frames = static_cast<int>(frames);
  }
  if (in.AtEnd()) return view;  // [flags] alone: no payloads
  ASSIGN_OR_RETURN(view.present, in.ReadFixed8());
  const GroupMask present = view.present;
  const int last = present == 0 ? -1 : 7 - std::countl_zero(present);
  std::array<uint64_t, motion::kNumJointGroups> sizes{};
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    if ((present >> g & 1) && g != last) {
      ASSIGN_OR_RETURN(sizes[g], in.ReadVarint64());
      if (sizes[g] == 0 || sizes[g] > bytes.size()) {
        return absl::DataLossError("bad group payload length");
      }
    }
  }
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    if (!(present >> g & 1)) continue;
    if (g == last) {
      if (in.AtEnd()) return absl::DataLossError("empty last group payload");
      view.payloads[g] = in.Rest();
      break;
    }
    ASSIGN_OR_RETURN(view.payloads[g], in.ReadBytes(sizes[g]));
  }
  return view;
}

absl::StatusOr<std::string> SelectGroups(absl::Span<const uint8_t> bytes,
                                         GroupMask keep) {
  ASSIGN_OR_RETURN(PacketView view, ParsePacket(bytes));
  return Assemble(view.intra, view.short_block_frames,
                  static_cast<GroupMask>(view.present & keep), view.payloads);
}

}  // namespace mocast::codec
