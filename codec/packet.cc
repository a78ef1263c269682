#include "codec/packet.h"

#include <bit>
#include <vector>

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
  if (intra || short_block_frames > 0 || present == 0) {
    // Escape: a zero first byte, then the flags.
    PutFixed8(&out, 0);
    uint8_t flags = intra ? kPacketIntra : 0;
    if (short_block_frames > 0) flags |= kPacketShortBlock;
    PutFixed8(&out, flags);
    if (short_block_frames > 0) {
      PutVarint64(&out, static_cast<uint64_t>(short_block_frames));
    }
  }
  PutFixed8(&out, present);
  // The lengths of every present payload but the last (which runs to the
  // end): 4-bit values two to a byte, high nibble first; 0 means "too long
  // for a nibble", and such lengths follow as varints.
  const int last = present == 0 ? -1 : 7 - std::countl_zero(present);
  std::vector<size_t> lengths;
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    if ((present >> g & 1) && g != last) lengths.push_back(payloads[g].size());
  }
  for (size_t i = 0; i < lengths.size(); i += 2) {
    auto nibble = [](size_t n) { return n < 16 ? static_cast<uint8_t>(n) : 0; };
    const uint8_t hi = nibble(lengths[i]);
    const uint8_t lo = i + 1 < lengths.size() ? nibble(lengths[i + 1]) : 0;
    PutFixed8(&out, static_cast<uint8_t>(hi << 4 | lo));
  }
  for (size_t n : lengths) {
    if (n >= 16) PutVarint64(&out, n);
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
  if (bytes[0] == 0) {
    in.ReadFixed8().IgnoreError();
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
    if (in.AtEnd()) return view;  // flags only: no payloads
  }
  ASSIGN_OR_RETURN(view.present, in.ReadFixed8());
  const GroupMask present = view.present;
  if (present == 0) {
    if (!in.AtEnd()) return absl::DataLossError("bytes after an empty mask");
    return view;
  }
  const int last = 7 - std::countl_zero(present);
  std::array<uint64_t, motion::kNumJointGroups> sizes{};
  // The groups with a coded length, on the stack: parsing allocates
  // nothing (decoding a packet must not, codec/c_api.h).
  std::array<int, motion::kNumJointGroups> sized_groups;
  size_t num_sized = 0;
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    if ((present >> g & 1) && g != last) sized_groups[num_sized++] = g;
  }
  const absl::Span<const int> sized(sized_groups.data(), num_sized);
  for (size_t i = 0; i < sized.size(); i += 2) {
    ASSIGN_OR_RETURN(uint8_t pair, in.ReadFixed8());
    sizes[sized[i]] = pair >> 4;
    if (i + 1 < sized.size()) sizes[sized[i + 1]] = pair & 0x0F;
  }
  for (int g : sized) {
    if (sizes[g] == 0) {
      ASSIGN_OR_RETURN(sizes[g], in.ReadVarint64());
      if (sizes[g] < 16 || sizes[g] > bytes.size()) {
        return absl::DataLossError("bad group payload length");
      }
    }
  }
  for (int g : sized) {
    ASSIGN_OR_RETURN(view.payloads[g], in.ReadBytes(sizes[g]));
  }
  if (in.AtEnd()) return absl::DataLossError("empty last group payload");
  view.payloads[last] = in.Rest();
  return view;
}

absl::StatusOr<std::string> SelectGroups(absl::Span<const uint8_t> bytes,
                                         GroupMask keep) {
  ASSIGN_OR_RETURN(PacketView view, ParsePacket(bytes));
  return Assemble(view.intra, view.short_block_frames,
                  static_cast<GroupMask>(view.present & keep), view.payloads);
}

}  // namespace mocast::codec
