// Rejections: how many calls or messages the server refused, by reason,
// for the metrics endpoint (mocast_rejected_total{reason}). The reasons
// are a fixed list (kRejectionReasons), so the label set stays bounded.
//
// Thread-safe: counters are atomics.
#ifndef MOCAST_SERVER_REJECTIONS_H_
#define MOCAST_SERVER_REJECTIONS_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace mocast::server {

// Every reason label. "malformed": a value that fails validation
// (INVALID_ARGUMENT); "other": a reason missing from this list.
inline constexpr std::array<absl::string_view, 17> kRejectionReasons = {
    "streams",
    "subscribers_per_stream",
    "subscribers",
    "waiting_subscribers",
    "channels",
    "joints",
    "frames_per_batch",
    "frame_rate",
    "tiers",
    "publisher_idle",
    "malformed",
    "unauthenticated",
    "permission_denied",
    "token_withdrawn",
    "message_size",
    "calls",
    "other"};

class Rejections {
 public:
  Rejections() = default;
  Rejections(const Rejections&) = delete;
  Rejections& operator=(const Rejections&) = delete;

  // Counts one rejection; a reason not in kRejectionReasons counts as
  // "other".
  void Count(absl::string_view reason);
  // Count(reason), then `status`, for `return rejections.Reject(...)`.
  absl::Status Reject(absl::string_view reason, absl::Status status);

  uint64_t count(absl::string_view reason) const;
  // (reason, count) for every reason, in kRejectionReasons order.
  std::vector<std::pair<absl::string_view, uint64_t>> Snapshot() const;

 private:
  static size_t Index(absl::string_view reason);

  std::array<std::atomic<uint64_t>, kRejectionReasons.size()> counts_{};
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_REJECTIONS_H_
