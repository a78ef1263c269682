#include "server/stream.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "motion/status_macros.h"

namespace mocast::server {
namespace {

codec::GroupMask SkeletonGroups(const motion::Skeleton& skeleton) {
  codec::GroupMask mask = 0;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    if (!skeleton.group_channels(g).empty()) mask |= codec::GroupBit(g);
  }
  return mask;
}

}  // namespace

absl::StatusOr<std::shared_ptr<Stream>> Stream::Create(
    proto::StreamDescription description, const StreamOptions& options,
    EndCallback on_end) {
  std::vector<double> ladder = description.tier_bitrates_bps.empty()
                                   ? options.default_tiers_bps
                                   : description.tier_bitrates_bps;
  std::sort(ladder.begin(), ladder.end());
  ladder.erase(std::unique(ladder.begin(), ladder.end()), ladder.end());
  if (ladder.empty()) {
    return absl::InvalidArgumentError("the stream has no rate tier");
  }
  if (static_cast<int>(ladder.size()) > options.max_tiers) {
    return absl::InvalidArgumentError(
        absl::StrCat("stream \"", description.name, "\": ", ladder.size(),
                     " rate tiers, more than the server's limit of ",
                     options.max_tiers, " (--max-tiers-per-stream)"));
  }
  auto shared =
      std::make_shared<const proto::StreamDescription>(std::move(description));
  std::shared_ptr<Stream> stream(
      new Stream(std::move(shared), options, std::move(on_end)));
  absl::MutexLock lock(&stream->mu_);
  for (double bps : ladder) {
    ASSIGN_OR_RETURN(std::shared_ptr<Tier> tier, stream->NewTier(bps));
    stream->tiers_.push_back(std::move(tier));
  }
  return stream;
}

absl::StatusOr<std::shared_ptr<Stream>> Stream::CreateRelayed(
    proto::StreamDescription description, const StreamOptions& options,
    std::string origin_node, const std::vector<RelayedTierSpec>& tiers,
    std::function<void(double bitrate_bps)> request_intra, EndCallback on_end) {
  if (tiers.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "relayed stream \"", description.name, "\" has no rate tier"));
  }
  if (static_cast<int>(tiers.size()) > options.max_tiers) {
    return absl::InvalidArgumentError(absl::StrCat(
        "relayed stream \"", description.name, "\": ", tiers.size(),
        " rate tiers, more than the limit of ", options.max_tiers,
        " (--max-tiers-per-stream)"));
  }
  auto shared =
      std::make_shared<const proto::StreamDescription>(std::move(description));
  std::shared_ptr<Stream> stream(
      new Stream(std::move(shared), options, std::move(on_end)));
  stream->relayed_ = true;
  stream->origin_node_ = std::move(origin_node);
  stream->request_intra_ = std::move(request_intra);
  for (const RelayedTierSpec& spec : tiers) {
    RETURN_IF_ERROR(stream->AddRelayedTier(spec));
  }
  return stream;
}

absl::StatusOr<std::shared_ptr<Tier>> Stream::NewRelayedTier(
    const RelayedTierSpec& spec) {
  const double bitrate = spec.bitrate_bps;
  return Tier::CreateRelayed(description_, bitrate, spec.header, options_.tier,
                             send_latency_, version_,
                             [request = request_intra_, bitrate] {
                               if (request) request(bitrate);
                             });
}

absl::Status Stream::AddRelayedTier(const RelayedTierSpec& spec) {
  absl::MutexLock lock(&mu_);
  for (const auto& tier : tiers_) {
    if (tier->bitrate_bps() == spec.bitrate_bps) return absl::OkStatus();
  }
  if (static_cast<int>(tiers_.size()) >= options_.max_tiers) {
    return absl::InvalidArgumentError(absl::StrCat(
        "relayed stream \"", name(), "\": more rate tiers than the limit of ",
        options_.max_tiers, " (--max-tiers-per-stream)"));
  }
  ASSIGN_OR_RETURN(std::shared_ptr<Tier> tier, NewRelayedTier(spec));
  auto pos = std::upper_bound(
      tiers_.begin(), tiers_.end(), spec.bitrate_bps,
      [](double t, const auto& x) { return t < x->bitrate_bps(); });
  tiers_.insert(pos, std::move(tier));
  version_->fetch_add(1);
  return absl::OkStatus();
}

std::shared_ptr<Tier> Stream::FindTier(double bitrate_bps) const {
  absl::MutexLock lock(&mu_);
  for (const auto& tier : tiers_) {
    if (tier->bitrate_bps() == bitrate_bps) return tier;
  }
  return nullptr;
}

std::vector<std::shared_ptr<Tier>> Stream::Tiers() const {
  absl::MutexLock lock(&mu_);
  return tiers_;
}

void Stream::SetOriginStats(const StreamStats& stats) {
  frames_ingested_.store(stats.frames_ingested);
  for (const TierStats& tier_stats : stats.tiers) {
    if (std::shared_ptr<Tier> tier = FindTier(tier_stats.bitrate_bps)) {
      tier->SetOriginStats(tier_stats);
    }
  }
}

void Stream::SetStatsReadHook(std::function<void()> hook) {
  absl::MutexLock lock(&mu_);
  stats_read_hook_ = std::move(hook);
}

Stream::Stream(std::shared_ptr<const proto::StreamDescription> description,
               const StreamOptions& options, EndCallback on_end)
    : description_(std::move(description)),
      options_(options),
      groups_(SkeletonGroups(description_->skeleton)),
      send_latency_(std::make_shared<LatencyHistogram>()),
      version_(std::make_shared<std::atomic<uint64_t>>(0)),
      last_frame_ticks_(
          std::chrono::steady_clock::now().time_since_epoch().count()),
      origin_node_(options.node),
      on_end_(std::move(on_end)) {}

absl::StatusOr<std::shared_ptr<Tier>> Stream::NewTier(double bitrate_bps) {
  return Tier::Create(description_, bitrate_bps, options_.tier, send_latency_,
                      version_);
}

absl::Status Stream::Ingest(const FrameBatch& batch) {
  if (relayed_) {
    return absl::FailedPreconditionError(absl::StrCat(
        "stream \"", name(), "\" is published at node \"", origin_node_, "\""));
  }
  std::optional<uint64_t> last = last_sequence_;
  for (int i = 0; i < batch.num_frames(); ++i) {
    const uint64_t sequence = batch.sequences[i];
    if (last.has_value() && sequence <= *last) {
      return absl::InvalidArgumentError(absl::StrCat(
          "stream \"", name(), "\": frame ", i, " of the batch has sequence ",
          sequence, ", not greater than the previous frame's ", *last));
    }
    last = sequence;
  }
  std::vector<std::shared_ptr<Tier>> tiers;
  {
    absl::MutexLock lock(&mu_);
    if (end_status_.has_value()) {
      return end_status_->ok() ? absl::FailedPreconditionError(absl::StrCat(
                                     "stream \"", name(), "\" has ended"))
                               : *end_status_;
    }
    tiers = tiers_;
  }
  if (batch.num_frames() == 0) return absl::OkStatus();
  for (const std::shared_ptr<Tier>& tier : tiers) {
    RETURN_IF_ERROR(tier->Encode(batch));
  }
  last_sequence_ = last;
  last_frame_ticks_.store(
      std::chrono::steady_clock::now().time_since_epoch().count());
  frames_ingested_.fetch_add(static_cast<uint64_t>(batch.num_frames()));
  return absl::OkStatus();
}

absl::Status Stream::AddSubscriber(
    const std::shared_ptr<Subscriber>& subscriber, int max_subscribers) {
  const SubscribeOptions& options = subscriber->options();
  const codec::GroupMask groups = options.groups & groups_;
  if (groups == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "stream \"", name(), "\" has no channel in the requested groups (",
        absl::StrJoin(proto::GroupNames(options.groups), ","), ")"));
  }
  const double target = options.target_bitrate_bps;
  std::shared_ptr<Tier> tier;
  {
    absl::MutexLock lock(&mu_);
    if (end_status_.has_value()) {
      return absl::NotFoundError(
          absl::StrCat("stream \"", name(), "\" has ended"));
    }
    if (max_subscribers > 0 && NumSubscribersLocked() >= max_subscribers) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "stream \"", name(), "\" already has ", max_subscribers,
          " subscribers, its limit (--max-subscribers-per-stream)"));
    }
    if (target == 0) {
      tier = tiers_.back();
    } else {
      auto exact = std::find_if(
          tiers_.begin(), tiers_.end(),
          [target](const auto& t) { return t->bitrate_bps() == target; });
      if (exact != tiers_.end()) {
        tier = *exact;
      } else if (!relayed_ &&
                 static_cast<int>(tiers_.size()) < options_.max_tiers) {
        ASSIGN_OR_RETURN(tier, NewTier(target));
        auto pos = std::upper_bound(
            tiers_.begin(), tiers_.end(), target,
            [](double t, const auto& x) { return t < x->bitrate_bps(); });
        tiers_.insert(pos, tier);
        version_->fetch_add(1);
      } else {
        tier = tiers_.front();
        for (const auto& t : tiers_) {
          if (t->bitrate_bps() <= target) tier = t;
        }
      }
    }
    // Under the stream's lock, so that End() cannot miss the subscriber.
    tier->AddSubscriber(subscriber, groups, options.format);
  }
  return absl::OkStatus();
}

int Stream::num_subscribers() const {
  absl::MutexLock lock(&mu_);
  return NumSubscribersLocked();
}

int Stream::NumSubscribersLocked() const {
  int count = 0;
  for (const auto& tier : tiers_) count += tier->num_subscribers();
  return count;
}

void Stream::End(const absl::Status& status) {
  std::vector<std::shared_ptr<Tier>> tiers;
  EndCallback on_end;
  {
    absl::MutexLock lock(&mu_);
    if (end_status_.has_value()) return;
    end_status_ = status;
    tiers = tiers_;
    on_end = std::move(on_end_);
    on_end_ = nullptr;
  }
  for (const auto& tier : tiers) tier->EndSubscribers(status);
  version_->fetch_add(1);
  if (on_end) on_end(status);
}

bool Stream::ended() const {
  absl::MutexLock lock(&mu_);
  return end_status_.has_value();
}

std::optional<absl::Status> Stream::end_status() const {
  absl::MutexLock lock(&mu_);
  return end_status_;
}

void Stream::RefreshStats() {
  std::vector<std::shared_ptr<Tier>> tiers;
  {
    absl::MutexLock lock(&mu_);
    tiers = tiers_;
  }
  for (const auto& tier : tiers) tier->RefreshReport();
}

StreamStats Stream::Stats(StatsFreshness freshness) const {
  std::vector<std::shared_ptr<Tier>> tiers;
  std::function<void()> hook;
  {
    absl::MutexLock lock(&mu_);
    tiers = tiers_;
    hook = stats_read_hook_;
  }
  if (hook) hook();
  StreamStats stats;
  stats.stream = name();
  stats.origin_node = origin_node_;
  stats.frames_ingested = frames_ingested_.load();
  for (const auto& tier : tiers) {
    stats.tiers.push_back(tier->Stats(freshness));
    stats.subscribers += stats.tiers.back().subscribers;
  }
  stats.send_latency = send_latency_->Read();
  return stats;
}

}  // namespace mocast::server
