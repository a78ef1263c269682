#include "server/web/ws_framing.h"

#include <cstring>

namespace mocast::server::web {
namespace {

template <typename T>
void AppendLittleEndian(T value, std::string* out) {
  uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof(T));
  for (size_t i = 0; i < sizeof(T); ++i) {
    out->push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
  }
}

}  // namespace

uint16_t CloseCodeForStatus(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
    case absl::StatusCode::kCancelled:
      return kCloseNormal;
    case absl::StatusCode::kUnavailable:
      return kCloseGoingAway;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kFailedPrecondition:
      return kClosePolicyViolation;
    case absl::StatusCode::kUnauthenticated:
      return kCloseUnauthenticated;
    case absl::StatusCode::kPermissionDenied:
      return kClosePermissionDenied;
    case absl::StatusCode::kNotFound:
      return kCloseNotFound;
    case absl::StatusCode::kResourceExhausted:
      return kCloseResourceExhausted;
    default:
      return kCloseInternalError;
  }
}

std::string ClosePayload(uint16_t code, absl::string_view reason) {
  if (reason.size() > kMaxCloseReasonBytes) {
    size_t end = kMaxCloseReasonBytes;
    // Back off continuation bytes (10xxxxxx) so that no character is cut.
    while (end > 0 &&
           (static_cast<unsigned char>(reason[end]) & 0xc0) == 0x80) {
      --end;
    }
    reason = reason.substr(0, end);
  }
  std::string payload;
  payload.push_back(static_cast<char>(code >> 8));
  payload.push_back(static_cast<char>(code & 0xff));
  payload.append(reason.data(), reason.size());
  return payload;
}

std::string EncodeFramesMessage(const OutboundPacket& packet) {
  const int frames = packet.num_frames();
  const int channels = static_cast<int>(packet.frames.cols());
  std::string out;
  out.reserve(kFramesHeaderBytes + 16 * static_cast<size_t>(frames) +
              4 * static_cast<size_t>(frames) * channels);
  out.append(kFramesMagic, sizeof(kFramesMagic));
  AppendLittleEndian<uint16_t>(kProtocolVersion, &out);
  AppendLittleEndian<uint16_t>(packet.intra ? kFlagIntra : 0, &out);
  AppendLittleEndian<uint32_t>(static_cast<uint32_t>(frames), &out);
  AppendLittleEndian<uint32_t>(static_cast<uint32_t>(channels), &out);
  AppendLittleEndian<uint64_t>(frames > 0 ? packet.first_sequence() : 0, &out);
  AppendLittleEndian<int64_t>(packet.server_time_us, &out);
  for (uint64_t sequence : packet.sequences) {
    AppendLittleEndian<uint64_t>(sequence, &out);
  }
  for (int64_t time_us : packet.capture_times_us) {
    AppendLittleEndian<int64_t>(time_us, &out);
  }
  for (int i = 0; i < frames; ++i) {
    for (int c = 0; c < channels; ++c) {
      AppendLittleEndian<float>(static_cast<float>(packet.frames(i, c)), &out);
    }
  }
  return out;
}

}  // namespace mocast::server::web
