#include "server/stream_hub.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "motion/status_macros.h"

namespace mocast::server {
namespace {

absl::Status ShutDownError() {
  return absl::UnavailableError("the server is shutting down");
}

}  // namespace

StreamHub::StreamHub(HubOptions options) : options_(std::move(options)) {}

absl::Status StreamHub::CheckSkeletonSize(absl::string_view stream, int joints,
                                          int channels) {
  const Limits& limits = options_.limits;
  if (joints > limits.max_joints) {
    return rejections_.Reject(
        "joints", absl::ResourceExhaustedError(
                      absl::StrCat("stream \"", stream, "\": the skeleton has ",
                                   joints, " joints, more than the limit of ",
                                   limits.max_joints, " (--max-joints)")));
  }
  if (channels > limits.max_channels) {
    return rejections_.Reject(
        "channels", absl::ResourceExhaustedError(absl::StrCat(
                        "stream \"", stream, "\": the skeleton has ", channels,
                        " channels, more than the limit of ",
                        limits.max_channels, " (--max-channels)")));
  }
  return absl::OkStatus();
}

void StreamHub::SetDirectory(StreamDirectory* directory) {
  directory_ = directory;
}

absl::StatusOr<std::shared_ptr<Stream>> StreamHub::CreateStream(
    proto::StreamDescription description, Stream::EndCallback on_end) {
  RETURN_IF_ERROR(CheckSkeletonSize(description.name,
                                    description.skeleton.num_joints(),
                                    description.skeleton.num_channels()));
  const std::string name = description.name;
  if (directory_ == nullptr) {
    return Register(name, false, [&]() {
      return Stream::Create(std::move(description), options_.stream,
                            std::move(on_end));
    });
  }
  if (std::shared_ptr<Stream> live = Find(name);
      live != nullptr && !live->relayed()) {
    return absl::AlreadyExistsError(
        absl::StrCat("stream \"", name, "\" already has a publisher"));
  }
  ASSIGN_OR_RETURN(const std::string claim, directory_->Claim(description));
  StreamDirectory* directory = directory_;
  absl::StatusOr<std::shared_ptr<Stream>> stream = Register(name, true, [&]() {
    return Stream::Create(std::move(description), options_.stream,
                          [directory, name, claim,
                           on_end = std::move(on_end)](const absl::Status& s) {
                            directory->Release(name, claim, s);
                            if (on_end) on_end(s);
                          });
  });
  if (!stream.ok()) {
    directory_->Release(name, claim, stream.status());
    return stream;
  }
  directory_->Opened(*stream, claim);
  return stream;
}

absl::StatusOr<std::shared_ptr<Stream>> StreamHub::CreateRelayedStream(
    proto::StreamDescription description, std::string origin_node,
    const std::vector<RelayedTierSpec>& tiers,
    std::function<void(double bitrate_bps)> request_intra) {
  const std::string name = description.name;
  return Register(name, false, [&]() {
    return Stream::CreateRelayed(std::move(description), options_.stream,
                                 std::move(origin_node), tiers,
                                 std::move(request_intra));
  });
}

absl::StatusOr<std::shared_ptr<Stream>> StreamHub::Register(
    const std::string& name, bool replace_relayed,
    const std::function<absl::StatusOr<std::shared_ptr<Stream>>()>& create) {
  std::vector<std::shared_ptr<Subscriber>> waiters;
  std::shared_ptr<Stream> stream;
  std::shared_ptr<Stream> replaced;
  {
    absl::MutexLock lock(&mu_);
    if (shut_down_) return ShutDownError();
    if (auto it = streams_.find(name); it != streams_.end()) {
      if (!replace_relayed || !it->second->relayed()) {
        return absl::AlreadyExistsError(
            absl::StrCat("stream \"", name, "\" already has a publisher"));
      }
      replaced = it->second;
      streams_.erase(it);
    }
    if (static_cast<int>(streams_.size()) >= options_.max_streams) {
      return rejections_.Reject("streams",
                                absl::ResourceExhaustedError(absl::StrCat(
                                    "the server already has ", streams_.size(),
                                    " streams, its limit (--max-streams)")));
    }
    absl::StatusOr<std::shared_ptr<Stream>> created = create();
    if (!created.ok()) {
      rejections_.Count(absl::IsInvalidArgument(created.status()) ? "tiers"
                                                                  : "other");
      return created.status();
    }
    stream = *std::move(created);
    streams_.emplace(stream->name(), stream);
    auto [first, last] = waiting_.equal_range(stream->name());
    for (auto it = first; it != last; ++it) waiters.push_back(it->second);
    waiting_.erase(first, last);
    joining_ += static_cast<int>(waiters.size());
  }
  if (replaced != nullptr) {
    replaced->End(absl::UnavailableError(absl::StrCat(
        "stream \"", name, "\" is published again, at this node")));
  }
  for (const std::shared_ptr<Subscriber>& subscriber : waiters) {
    if (absl::Status status = stream->AddSubscriber(
            subscriber, options_.limits.max_subscribers_per_stream);
        !status.ok()) {
      if (absl::IsResourceExhausted(status)) {
        rejections_.Count("subscribers_per_stream");
      }
      subscriber->End(status);
    }
  }
  {
    absl::MutexLock lock(&mu_);
    joining_ -= static_cast<int>(waiters.size());
  }
  return stream;
}

void StreamHub::EndStream(const std::shared_ptr<Stream>& stream,
                          const absl::Status& status) {
  {
    absl::MutexLock lock(&mu_);
    auto it = streams_.find(stream->name());
    if (it != streams_.end() && it->second == stream) streams_.erase(it);
  }
  stream->End(status);
}

absl::Status StreamHub::Subscribe(
    const std::shared_ptr<Subscriber>& subscriber) {
  const SubscribeOptions& options = subscriber->options();
  if (!(options.target_bitrate_bps >= 0) ||
      !std::isfinite(options.target_bitrate_bps)) {
    return rejections_.Reject("malformed",
                              absl::InvalidArgumentError(absl::StrCat(
                                  "target rate ", options.target_bitrate_bps,
                                  " bit/s is not finite and non-negative")));
  }
  std::shared_ptr<Stream> stream;
  {
    absl::MutexLock lock(&mu_);
    if (shut_down_) return ShutDownError();
    // Counted at the join: calls ending meanwhile free their place a
    // little later (their reactors' OnDone). A subscription between this
    // check and its tier holds a place in joining_, so that racing ones
    // cannot both take the last.
    int subscribers = static_cast<int>(waiting_.size()) + joining_;
    for (const auto& [name, live] : streams_) {
      subscribers += live->num_subscribers();
    }
    if (subscribers >= options_.limits.max_subscribers) {
      return rejections_.Reject(
          "subscribers", absl::ResourceExhaustedError(absl::StrCat(
                             "the server already has ", subscribers,
                             " subscribers, its limit (--max-subscribers)")));
    }
    auto it = streams_.find(options.stream);
    if (it != streams_.end()) {
      stream = it->second;
      ++joining_;
    } else if (!options.wait_for_stream) {
      return absl::NotFoundError(
          absl::StrCat("no live stream \"", options.stream, "\""));
    } else if (static_cast<int>(waiting_.size()) >= options_.max_waiting) {
      return rejections_.Reject("waiting_subscribers",
                                absl::ResourceExhaustedError(absl::StrCat(
                                    "too many subscriptions (", waiting_.size(),
                                    ") wait for streams")));
    } else {
      const Subscriber* key = subscriber.get();
      if (subscriber->Attach(nullptr, nullptr,
                             [this, key] { RemoveWaiter(key); })) {
        waiting_.emplace(options.stream, subscriber);
      }
      return absl::OkStatus();
    }
  }
  absl::Status status = stream->AddSubscriber(
      subscriber, options_.limits.max_subscribers_per_stream);
  {
    absl::MutexLock lock(&mu_);
    --joining_;
  }
  if (absl::IsResourceExhausted(status)) {
    rejections_.Count("subscribers_per_stream");
  }
  return status;
}

void StreamHub::RemoveWaiter(const Subscriber* subscriber) {
  absl::MutexLock lock(&mu_);
  for (auto it = waiting_.begin(); it != waiting_.end(); ++it) {
    if (it->second.get() == subscriber) {
      waiting_.erase(it);
      return;
    }
  }
}

std::shared_ptr<Stream> StreamHub::Find(const std::string& name) const {
  absl::MutexLock lock(&mu_);
  auto it = streams_.find(name);
  return it == streams_.end() ? nullptr : it->second;
}

std::vector<std::shared_ptr<Stream>> StreamHub::Streams() const {
  absl::MutexLock lock(&mu_);
  std::vector<std::shared_ptr<Stream>> streams;
  for (const auto& [name, stream] : streams_) streams.push_back(stream);
  return streams;
}

int StreamHub::EndIdleStreams(std::chrono::steady_clock::time_point now) {
  const double timeout_s = options_.limits.publisher_idle_timeout_s;
  if (!(timeout_s > 0)) return 0;
  const auto timeout = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(timeout_s));
  std::vector<std::shared_ptr<Stream>> idle;
  for (const std::shared_ptr<Stream>& stream : Streams()) {
    // A relayed stream's idleness is its origin's to judge.
    if (!stream->relayed() && now - stream->last_frame_time() >= timeout) {
      idle.push_back(stream);
    }
  }
  for (const std::shared_ptr<Stream>& stream : idle) {
    rejections_.Count("publisher_idle");
    EndStream(stream,
              absl::ResourceExhaustedError(absl::StrCat(
                  "stream \"", stream->name(), "\": no frame for ", timeout_s,
                  " s, the idle limit (--publisher-idle-timeout)")));
  }
  return static_cast<int>(idle.size());
}

void StreamHub::Shutdown() {
  std::map<std::string, std::shared_ptr<Stream>> streams;
  std::multimap<std::string, std::shared_ptr<Subscriber>> waiting;
  {
    absl::MutexLock lock(&mu_);
    shut_down_ = true;
    streams.swap(streams_);
    waiting.swap(waiting_);
  }
  // Each subscriber gets what is queued for it, then UNAVAILABLE (the gRPC
  // server's grace period bounds the wait for a slow one): dropping the
  // queues lost the last packets of subscribers that were behind (mocastd's
  // SIGTERM test, on a loaded machine: 89 of 100).
  for (const auto& [name, stream] : streams) stream->End(ShutDownError());
  for (const auto& [name, subscriber] : waiting) {
    subscriber->Abort(ShutDownError());
  }
}

bool StreamHub::shut_down() const {
  absl::MutexLock lock(&mu_);
  return shut_down_;
}

}  // namespace mocast::server
