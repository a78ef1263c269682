// libFuzzer target: ContainerReader on arbitrary bytes. Checks that the
// reader terminates, that every span it returns lies inside the input, and
// that a file read cleanly (at the writer's version) is reproduced byte for
// byte by ContainerWriter from what was read.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <vector>

#include "absl/types/span.h"
#include "codec/container.h"

namespace {

bool Inside(absl::Span<const uint8_t> part, const uint8_t* data, size_t size) {
  return part.empty() ||
         (part.data() >= data && part.data() + part.size() <= data + size);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using mocast::codec::ContainerReader;
  ContainerReader::Options options;
  options.max_blob_bytes = 1 << 20;
  const absl::Span<const uint8_t> file(data, size);
  ContainerReader reader(file, options);
  absl::StatusOr<mocast::codec::ContainerHeader> header = reader.ReadHeader();
  if (!header.ok()) return 0;
  if (!Inside(header->blob, data, size)) abort();
  std::vector<absl::Span<const uint8_t>> packets;
  bool clean = false;
  // Each packet takes at least 5 bytes, so this bound is never reached.
  for (size_t guard = 0; guard <= size; ++guard) {
    absl::StatusOr<std::optional<absl::Span<const uint8_t>>> packet =
        reader.NextPacket();
    if (!packet.ok()) break;
    if (!packet->has_value()) {
      clean = true;
      break;
    }
    if (!Inside(**packet, data, size) || (*packet)->empty()) abort();
    packets.push_back(**packet);
    if (guard == size) abort();  // did not terminate
  }
  if (!clean ||
      header->minor_version != mocast::codec::kContainerMinorVersion) {
    return 0;
  }
  std::vector<uint8_t> rewritten;
  mocast::codec::ContainerWriter writer(&rewritten);
  if (!writer.WriteHeader(header->blob, header->flags).ok()) abort();
  for (absl::Span<const uint8_t> p : packets) {
    if (!writer.WritePacket(p).ok()) abort();
  }
  if (!writer.Finish().ok()) abort();
  if (rewritten != std::vector<uint8_t>(data, data + size)) abort();
  return 0;
}
