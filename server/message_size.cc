#include "server/message_size.h"

#include <algorithm>
#include <limits>

#include "absl/strings/str_cat.h"

namespace mocast::server {

int TransportReceiveLimit(const Limits& limits) {
  const int64_t cap = 2 * static_cast<int64_t>(limits.max_message_bytes);
  return static_cast<int>(
      std::min<int64_t>(cap, std::numeric_limits<int>::max()));
}

absl::Status CheckMessageSize(absl::string_view what, size_t bytes,
                              const Limits& limits, Rejections& rejections) {
  if (bytes <= static_cast<size_t>(limits.max_message_bytes)) {
    return absl::OkStatus();
  }
  return rejections.Reject(
      "message_size",
      absl::ResourceExhaustedError(absl::StrCat(
          "the ", what, " message has ", bytes,
          " bytes, more than the limit of ", limits.max_message_bytes,
          " bytes (--max-message-bytes)")));
}

}  // namespace mocast::server
