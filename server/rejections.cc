#include "server/rejections.h"

namespace mocast::server {

size_t Rejections::Index(absl::string_view reason) {
  for (size_t i = 0; i < kRejectionReasons.size(); ++i) {
    if (kRejectionReasons[i] == reason) return i;
  }
  return kRejectionReasons.size() - 1;  // "other"
}

void Rejections::Count(absl::string_view reason) {
  counts_[Index(reason)].fetch_add(1, std::memory_order_relaxed);
}

absl::Status Rejections::Reject(absl::string_view reason, absl::Status status) {
  Count(reason);
  return status;
}

uint64_t Rejections::count(absl::string_view reason) const {
  return counts_[Index(reason)].load(std::memory_order_relaxed);
}

std::vector<std::pair<absl::string_view, uint64_t>> Rejections::Snapshot()
    const {
  std::vector<std::pair<absl::string_view, uint64_t>> out;
  for (size_t i = 0; i < kRejectionReasons.size(); ++i) {
    out.emplace_back(kRejectionReasons[i],
                     counts_[i].load(std::memory_order_relaxed));
  }
  return out;
}

}  // namespace mocast::server
