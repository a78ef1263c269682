// The binary framing and the close codes of mocastd's WebSocket endpoint,
// protocol version 1 (README, "Web viewer"). A decoded packet travels as one
// binary message: a 32-byte header, the frames' sequence numbers and capture
// times, then the values as float32, all little-endian:
//
//   offset  size  field
//        0     4  magic "MCWF"
//        4     2  version (1)
//        6     2  flags (bit 0: the packet is an intra packet)
//        8     4  frame count F
//       12     4  channel count C
//       16     8  first sequence number (uint64)
//       24     8  server time of the fan-out, microseconds (int64)
//       32    8F  sequence number of each frame (uint64)
//    32+8F    8F  capture time of each frame, microseconds (int64)
//   32+16F   4FC  values, frame after frame, channels in skeleton order
//                 (float32; channels of groups not subscribed are 0)
//
// Bad input and the end of a session are answered with a close frame: the
// code (close codes below) and a reason of at most 123 bytes.
//
// Plain functions, no state: safe from any thread.
#ifndef MOCAST_SERVER_WEB_WS_FRAMING_H_
#define MOCAST_SERVER_WEB_WS_FRAMING_H_

#include <cstddef>
#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "server/delivery.h"

namespace mocast::server::web {

inline constexpr char kFramesMagic[4] = {'M', 'C', 'W', 'F'};
inline constexpr uint16_t kProtocolVersion = 1;
inline constexpr size_t kFramesHeaderBytes = 32;
inline constexpr uint16_t kFlagIntra = 1;

// Close codes (RFC 6455 section 7.4, and 4000 + an HTTP status for the
// application's own).
enum CloseCode : uint16_t {
  kCloseNormal = 1000,             // the stream ended
  kCloseGoingAway = 1001,          // the server is shutting down
  kCloseProtocolError = 1002,      // a reserved opcode or bit, a bad frame
  kCloseUnsupportedData = 1003,    // binary or fragmented where JSON is due
  kClosePolicyViolation = 1008,    // a request that is not valid
  kCloseMessageTooBig = 1009,      // a message over kMaxRequestBytes
  kCloseInternalError = 1011,      // anything else
  kCloseUnauthenticated = 4401,    // no or a wrong token
  kClosePermissionDenied = 4403,   // the token does not allow it
  kCloseNotFound = 4404,           // no such stream
  kCloseResourceExhausted = 4429,  // a server limit
};

// Longest close reason: a control frame's payload is at most 125 bytes.
inline constexpr size_t kMaxCloseReasonBytes = 123;

// The close code that tells a client `status`: OK and CANCELLED 1000,
// UNAVAILABLE 1001, INVALID_ARGUMENT and FAILED_PRECONDITION 1008,
// UNAUTHENTICATED 4401, PERMISSION_DENIED 4403, NOT_FOUND 4404,
// RESOURCE_EXHAUSTED 4429, others 1011.
uint16_t CloseCodeForStatus(const absl::Status& status);

// A close frame's payload: the code (big-endian) and `reason` cut to
// kMaxCloseReasonBytes on a UTF-8 character boundary.
std::string ClosePayload(uint16_t code, absl::string_view reason);

// The binary message of a decoded packet (the layout above).
std::string EncodeFramesMessage(const OutboundPacket& packet);

}  // namespace mocast::server::web

#endif  // MOCAST_SERVER_WEB_WS_FRAMING_H_
