#include "server/cluster/cluster_relay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "cluster.pb.h"
#include "codec/stream_header.h"
#include "motion/status_macros.h"
#include "server/subscriber.h"
#include "server/wire_convert.h"

namespace mocast::server::cluster {

namespace wire = ::mocast::cluster::v1;
namespace {

constexpr char kBeatPrefix[] = "mocast.beat.";
constexpr char kTierPrefix[] = "mocast.tier.";
constexpr char kIntraPrefix[] = "mocast.intra.";
constexpr char kStatsPrefix[] = "mocast.stats.";

int64_t Millis(double seconds) {
  return static_cast<int64_t>(std::llround(seconds * 1000));
}

std::string NatsError(absl::string_view what, natsStatus status) {
  return absl::StrCat(what, ": ", natsStatus_GetText(status));
}

// The tokens after `prefix` of a subject ("mocast.intra.KEY.TIER").
std::vector<std::string> SubjectTokens(absl::string_view subject,
                                       absl::string_view prefix) {
  if (!absl::StartsWith(subject, prefix)) return {};
  subject.remove_prefix(prefix.size());
  return absl::StrSplit(subject, '.');
}

std::string NewLease(const std::string& node) {
  static std::atomic<uint64_t> counter{0};
  std::random_device device;
  const uint64_t random =
      (static_cast<uint64_t>(device()) << 32) ^ device() ^ counter.fetch_add(1);
  return absl::StrCat(node, "/", absl::Hex(random, absl::kZeroPad16));
}

std::optional<double> OrNullopt(double value) {
  if (std::isnan(value)) return std::nullopt;
  return value;
}

metrics::WindowedQuality QualityFromProto(const v1::GroupQuality& proto) {
  metrics::WindowedQuality quality;
  quality.window.psnr_db = OrNullopt(proto.psnr_db());
  quality.window.vpsnr_db = OrNullopt(proto.vpsnr_db());
  quality.window.vmse = proto.vmse();
  quality.window.mse = proto.mse();
  quality.total.psnr_db = OrNullopt(proto.total_psnr_db());
  quality.total.vpsnr_db = OrNullopt(proto.total_vpsnr_db());
  quality.total.vmse = proto.total_vmse();
  quality.total.mse = proto.total_mse();
  quality.still = proto.still();
  return quality;
}

// The origin's statistics as the hub's type: what a proxy reports of them.
StreamStats StatsFromProto(const v1::StreamStats& proto,
                           const wire::OriginStats& origin) {
  StreamStats stats;
  stats.stream = proto.stream();
  stats.origin_node = proto.origin_node();
  stats.frames_ingested = proto.frames_ingested();
  for (int i = 0; i < proto.tiers_size(); ++i) {
    const v1::TierStats& t = proto.tiers(i);
    TierStats tier;
    tier.bitrate_bps = t.bitrate_bps();
    tier.measured_bitrate_bps = t.measured_bitrate_bps();
    tier.rate_warning = t.rate_warning();
    if (i < origin.frames_measured_size()) {
      tier.frames_measured = origin.frames_measured(i);
    }
    for (const v1::GroupQuality& g : t.groups()) {
      for (motion::JointGroup group : motion::kAllJointGroups) {
        if (motion::JointGroupName(group) == g.group()) {
          tier.groups.push_back({group, QualityFromProto(g)});
        }
      }
    }
    tier.all = QualityFromProto(t.all());
    stats.tiers.push_back(std::move(tier));
  }
  return stats;
}

}  // namespace

// The relay's subscription to one tier of a local stream: each packet it is
// given goes out on the tier's subject at once (nats.c buffers; nothing
// waits), so the write completes inside WriteMessage.
class RelayTap final : public SubscriberSink {
 public:
  RelayTap(ClusterRelay* relay, const std::string& stream, double bitrate_bps,
           std::string subject)
      : relay_(relay), subject_(std::move(subject)) {
    SubscribeOptions options;
    options.stream = stream;
    options.target_bitrate_bps = bitrate_bps;
    options.groups = codec::kAllGroups;
    options.format = DeliveryFormat::kEncoded;
    options.relay = true;
    subscriber_ = std::make_shared<Subscriber>(std::move(options), this);
  }

  const std::shared_ptr<Subscriber>& subscriber() const { return subscriber_; }

  size_t WriteMessage(const OutboundMessage& message) override {
    size_t bytes = 0;
    auto publish = [&](const OutboundPacket& packet) {
      wire::TierPacket out;
      out.set_data(packet.data);
      out.set_intra(packet.intra);
      for (uint64_t s : packet.sequences) out.add_sequences(s);
      for (int64_t t : packet.capture_times_us) out.add_capture_times_us(t);
      out.set_index(next_index_++);
      const std::string wire = out.SerializeAsString();
      relay_->Publish(subject_, wire);
      relay_->CountPublishedPacket(wire.size());
      bytes += wire.size();
    };
    if (message.kind == OutboundMessage::Kind::kPacket) {
      publish(*message.packet);
    } else if (message.kind == OutboundMessage::Kind::kBatch) {
      for (const auto& packet : message.batch) publish(*packet);
    }
    subscriber_->OnWriteDone(true);
    return bytes;
  }

  void FinishCall(const absl::Status&) override { subscriber_->OnDone(); }

 private:
  ClusterRelay* const relay_;
  const std::string subject_;
  std::shared_ptr<Subscriber> subscriber_;
  uint64_t next_index_ = 0;  // writes are one at a time (Subscriber)
};

// What a proxy tier's subscription delivers to.
struct TierFeed {
  ClusterRelay* relay;
  std::weak_ptr<Tier> tier;
  std::atomic<uint64_t>* bytes_received;
  // Used by the subscription's delivery thread only.
  std::optional<uint64_t> last_index;
  bool resync = false;  // a packet was lost: wait for an intra
};

absl::StatusOr<std::shared_ptr<ClusterRelay>> ClusterRelay::Start(
    const ClusterOptions& options, StreamHub* hub) {
  RETURN_IF_ERROR(ValidateClusterOptions(options));
  std::shared_ptr<ClusterRelay> relay(new ClusterRelay(options, hub));
  RETURN_IF_ERROR(relay->Connect());
  relay->worker_ = std::thread([r = relay.get()] { r->Run(); });
  return relay;
}

ClusterRelay::ClusterRelay(ClusterOptions options, StreamHub* hub)
    : options_(std::move(options)), hub_(hub) {}

ClusterRelay::~ClusterRelay() { Stop(); }

absl::Status ClusterRelay::Connect() {
  natsOptions* opts = nullptr;
  if (natsOptions_Create(&opts) != NATS_OK) {
    return absl::InternalError("cannot create the NATS options");
  }
  nats_options_ = opts;
  std::vector<const char*> servers;
  for (const std::string& url : options_.urls) servers.push_back(url.c_str());
  natsStatus s = natsOptions_SetServers(opts, servers.data(),
                                        static_cast<int>(servers.size()));
  if (s != NATS_OK) {
    return absl::InvalidArgumentError(NatsError("--cluster", s));
  }
  natsOptions_SetName(opts, absl::StrCat("mocastd ", options_.node).c_str());
  // Forever, quickly: a NATS server of the cluster that dies is replaced
  // by another of the list within a reconnect wait.
  natsOptions_SetMaxReconnect(opts, -1);
  natsOptions_SetReconnectWait(opts, 100);
  natsOptions_SetTimeout(opts, Millis(options_.request_timeout_s * 2));
  natsOptions_SetPingInterval(opts, 1000);
  natsOptions_SetMaxPingsOut(opts, 2);
  natsOptions_SetNoEcho(opts, true);
  // In the order given: a node lists its nearest NATS server first.
  natsOptions_SetNoRandomize(opts, true);
  // A pool of delivery threads, not one per subscription.
  natsOptions_UseGlobalMessageDelivery(opts, true);
  natsOptions_SetDisconnectedCB(opts, &ClusterRelay::OnDisconnected, this);
  natsOptions_SetReconnectedCB(opts, &ClusterRelay::OnReconnected, this);
  natsOptions_SetRetryOnFailedConnect(opts, true, &ClusterRelay::OnReconnected,
                                      this);
  if (!options_.creds_file.empty()) {
    s = natsOptions_SetUserCredentialsFromFiles(
        opts, options_.creds_file.c_str(), nullptr);
    if (s != NATS_OK) {
      return absl::InvalidArgumentError(
          NatsError(absl::StrCat("--cluster-creds ", options_.creds_file), s));
    }
  }
  if (!options_.tls_ca_file.empty()) {
    natsOptions_SetSecure(opts, true);
    s = natsOptions_LoadCATrustedCertificates(opts,
                                              options_.tls_ca_file.c_str());
    if (s != NATS_OK) {
      return absl::InvalidArgumentError(NatsError(
          absl::StrCat("--cluster-tls-ca ", options_.tls_ca_file), s));
    }
  }
  s = natsConnection_Connect(&nc_, opts);
  if (s != NATS_OK && s != NATS_NOT_YET_CONNECTED) {
    return absl::UnavailableError(NatsError("cannot reach NATS", s));
  }
  if (s == NATS_OK) SetConnected(true);
  s = natsConnection_Subscribe(&beat_sub_, nc_,
                               absl::StrCat(kBeatPrefix, ">").c_str(),
                               &ClusterRelay::OnBeat, this);
  if (s != NATS_OK) {
    return absl::UnavailableError(NatsError("cannot subscribe to beats", s));
  }
  return absl::OkStatus();
}

void ClusterRelay::SetConnectionListener(std::function<void(bool)> listener) {
  absl::MutexLock lock(&listener_mu_);
  listener_ = std::move(listener);
  if (listener_) listener_(connected_.load());
}

void ClusterRelay::SetConnected(bool connected) {
  connected_.store(connected);
  absl::MutexLock lock(&listener_mu_);
  if (listener_) listener_(connected);
}

void ClusterRelay::OnDisconnected(natsConnection*, void* closure) {
  auto* relay = static_cast<ClusterRelay*>(closure);
  if (relay->connected_.load()) {
    std::fprintf(stderr, "mocastd: cluster: lost NATS; reconnecting\n");
  }
  relay->SetConnected(false);
}

void ClusterRelay::OnReconnected(natsConnection* nc, void* closure) {
  auto* relay = static_cast<ClusterRelay*>(closure);
  char url[256] = "";
  natsConnection_GetConnectedUrl(nc, url, sizeof(url));
  std::fprintf(stderr, "mocastd: cluster: connected to %s\n", url);
  relay->SetConnected(true);
}

void ClusterRelay::Stop() {
  if (stopped_.exchange(true)) return;
  {
    absl::MutexLock lock(&tasks_mu_);
    stopping_ = true;
  }
  if (worker_.joinable()) worker_.join();
  std::vector<std::string> proxies;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [key, proxy] : proxies_) proxies.push_back(key);
  }
  for (const std::string& key : proxies) {
    EndProxy(key, absl::UnavailableError("the server is shutting down"), false);
  }
  std::vector<std::pair<std::string, std::string>> locals;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [name, local] : locals_) {
      locals.emplace_back(name, local.lease);
    }
  }
  for (const auto& [name, claim] : locals) {
    ReleaseLocal(name, claim,
                 absl::UnavailableError("the server is shutting down"));
  }
  if (nc_ != nullptr) {
    natsConnection_FlushTimeout(nc_, Millis(options_.request_timeout_s));
    if (beat_sub_ != nullptr) {
      natsSubscription_Unsubscribe(beat_sub_);
      natsSubscription_Destroy(beat_sub_);
      beat_sub_ = nullptr;
    }
    natsConnection_Close(nc_);
  }
  {
    absl::MutexLock lock(&kv_mu_);
    if (kv_ != nullptr) kvStore_Destroy(kv_);
    if (js_ != nullptr) jsCtx_Destroy(js_);
    kv_ = nullptr;
    js_ = nullptr;
  }
  if (nc_ != nullptr) natsConnection_Destroy(nc_);
  nc_ = nullptr;
  if (nats_options_ != nullptr) natsOptions_Destroy(nats_options_);
  nats_options_ = nullptr;
  SetConnected(false);
}

void ClusterRelay::Post(std::function<void()> task) {
  absl::MutexLock lock(&tasks_mu_);
  if (stopping_) return;
  tasks_.push_back(std::move(task));
}

void ClusterRelay::Run() {
  const absl::Duration beat = absl::Seconds(options_.beat_interval_s);
  const absl::Duration renew = absl::Seconds(options_.lease_ttl_s / 4);
  absl::Time next_beat = absl::Now();
  absl::Time next_renew = absl::Now() + renew;
  absl::Time next_open = absl::Now();
  absl::Time next_check = absl::Now();
  while (true) {
    std::function<void()> task;
    {
      absl::MutexLock lock(&tasks_mu_);
      auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(tasks_mu_) {
        return !tasks_.empty() || stopping_;
      };
      tasks_mu_.AwaitWithTimeout(absl::Condition(&ready),
                                 absl::Milliseconds(50));
      if (!tasks_.empty()) {
        task = std::move(tasks_.front());
        tasks_.pop_front();
      } else if (stopping_) {
        return;
      }
    }
    if (task) task();
    const absl::Time now = absl::Now();
    bool open;
    {
      absl::MutexLock lock(&kv_mu_);
      open = kv_ != nullptr;
    }
    if (!open && now >= next_open) {
      OpenDirectory();
      next_open = now + absl::Milliseconds(500);
    }
    if (now >= next_beat) {
      Beat();
      next_beat = now + beat;
    }
    if (now >= next_renew) {
      RenewLeases();
      next_renew = now + renew;
    }
    if (now >= next_check) {
      TapNewTiers();
      CheckOrigins();
      SyncInterest();
      RefreshStats();
      next_check = now + absl::Milliseconds(100);
    }
  }
}

void ClusterRelay::OpenDirectory() {
  if (!connected()) return;
  absl::MutexLock lock(&kv_mu_);
  if (js_ == nullptr) {
    jsOptions js_options;
    jsOptions_Init(&js_options);
    js_options.Wait = Millis(options_.request_timeout_s);
    if (natsConnection_JetStream(&js_, nc_, &js_options) != NATS_OK) {
      js_ = nullptr;
      return;
    }
  }
  natsStatus s = js_KeyValue(&kv_, js_, options_.bucket.c_str());
  if (s == NATS_OK) return;
  kv_ = nullptr;
  kvConfig config;
  kvConfig_Init(&config);
  config.Bucket = options_.bucket.c_str();
  config.Description = "mocast stream directory: one lease per live stream";
  config.History = 1;
  config.TTL = Millis(options_.lease_ttl_s) * 1000000;  // nanoseconds
  config.StorageType = js_MemoryStorage;
  config.Replicas = options_.replicas;
  s = js_CreateKeyValue(&kv_, js_, &config);
  if (s != NATS_OK) {
    kv_ = nullptr;
    static std::atomic<int> failures{0};
    if (failures.fetch_add(1) % 20 == 0) {
      std::fprintf(stderr,
                   "mocastd: cluster: the stream directory (JetStream "
                   "bucket %s, %d replicas) is not ready: %s\n",
                   options_.bucket.c_str(), options_.replicas,
                   nats_GetLastError(nullptr));
    }
  }
}

absl::StatusOr<std::string> ClusterRelay::Claim(
    const proto::StreamDescription& description) {
  const std::string& name = description.name;
  if (!connected()) {
    return absl::UnavailableError(absl::StrCat(
        "stream \"", name,
        "\": this node has lost the cluster (NATS), so it cannot claim the "
        "name"));
  }
  wire::DirectoryEntry entry;
  entry.set_origin_node(options_.node);
  entry.set_lease(NewLease(options_.node));
  *entry.mutable_header() = proto::StreamHeaderToProto(description);
  const std::string value = entry.SerializeAsString();
  const std::string key = StreamKey(name);
  uint64_t revision = 0;
  {
    absl::MutexLock lock(&kv_mu_);
    if (kv_ == nullptr) {
      return absl::UnavailableError(absl::StrCat(
          "stream \"", name,
          "\": the cluster's stream directory (NATS JetStream) is not "
          "ready"));
    }
    natsStatus s = kvStore_Create(&revision, kv_, key.c_str(), value.data(),
                                  static_cast<int>(value.size()));
    if (s != NATS_OK) {
      const std::string create_error = nats_GetLastError(nullptr);
      kvEntry* current = nullptr;
      s = kvStore_Get(&current, kv_, key.c_str());
      if (s != NATS_OK) {
        return absl::UnavailableError(
            absl::StrCat("stream \"", name,
                         "\": the cluster's stream directory: ", create_error));
      }
      wire::DirectoryEntry held;
      held.ParseFromArray(kvEntry_Value(current), kvEntry_ValueLen(current));
      const uint64_t last = kvEntry_Revision(current);
      kvEntry_Destroy(current);
      bool dead;
      {
        absl::MutexLock l(&mu_);
        dead = dead_leases_.count(held.lease()) > 0;
        // This node's own lease of a stream that has ended here (its
        // release may still be on its way) is free too.
        if (held.origin_node() == options_.node) {
          auto it = locals_.find(name);
          std::shared_ptr<Stream> live =
              it == locals_.end() ? nullptr : it->second.stream.lock();
          dead |= it == locals_.end() || it->second.lease != held.lease() ||
                  live == nullptr || live->ended();
        }
      }
      // An origin that stopped beating has lost its subscribers already:
      // its name is taken over without waiting for its lease to expire.
      if (!dead ||
          kvStore_Update(&revision, kv_, key.c_str(), value.data(),
                         static_cast<int>(value.size()), last) != NATS_OK) {
        return absl::AlreadyExistsError(
            absl::StrCat("stream \"", name,
                         "\" already has a publisher, at "
                         "cluster node \"",
                         held.origin_node(), "\""));
      }
    }
  }
  absl::MutexLock lock(&mu_);
  Local& local = locals_[name];
  if (!local.lease.empty()) {
    // The stream this node published under the name before, ended but not
    // released yet: its last beat goes out now; the key is the new claim's.
    Post([this, old = local] {
      EndLocal(old, absl::UnavailableError("published again"), false);
    });
  }
  local = Local{};
  local.key = key;
  local.lease = entry.lease();
  local.entry = value;
  local.revision = revision;
  local.renewed = absl::Now();
  return entry.lease();
}

void ClusterRelay::Opened(const std::shared_ptr<Stream>& stream,
                          const std::string& claim) {
  const std::string key = StreamKey(stream->name());
  natsSubscription* intra = nullptr;
  natsSubscription* stats = nullptr;
  natsConnection_Subscribe(&intra, nc_,
                           absl::StrCat(kIntraPrefix, key, ".*").c_str(),
                           &ClusterRelay::OnIntraRequest, this);
  natsConnection_Subscribe(&stats, nc_, absl::StrCat(kStatsPrefix, key).c_str(),
                           &ClusterRelay::OnStatsRequest, this);
  {
    absl::MutexLock lock(&mu_);
    auto it = locals_.find(stream->name());
    if (it != locals_.end() && it->second.lease == claim) {
      it->second.stream = stream;
      it->second.intra_sub = intra;
      it->second.stats_sub = stats;
      intra = nullptr;
      stats = nullptr;
    }
  }
  for (natsSubscription* sub : {intra, stats}) {
    if (sub != nullptr) {
      natsSubscription_Unsubscribe(sub);
      natsSubscription_Destroy(sub);
    }
  }
  Post([this] { TapNewTiers(); });
}

void ClusterRelay::Release(const std::string& name, const std::string& claim,
                           const absl::Status& status) {
  Post([this, name, claim, status] { ReleaseLocal(name, claim, status); });
}

void ClusterRelay::ReleaseLocal(const std::string& name,
                                const std::string& claim,
                                const absl::Status& status) {
  Local local;
  {
    absl::MutexLock lock(&mu_);
    auto it = locals_.find(name);
    if (it == locals_.end() || it->second.lease != claim) return;
    local = std::move(it->second);
    locals_.erase(it);
  }
  EndLocal(local, status, true);
}

void ClusterRelay::EndLocal(const Local& local, const absl::Status& status,
                            bool delete_key) {
  wire::Beat beat;
  beat.set_lease(local.lease);
  beat.set_ended(true);
  beat.set_end_code(static_cast<int>(status.code()));
  beat.set_end_message(std::string(status.message()));
  Publish(absl::StrCat(kBeatPrefix, local.key), beat.SerializeAsString());
  for (natsSubscription* sub : {local.intra_sub, local.stats_sub}) {
    if (sub != nullptr) {
      natsSubscription_Unsubscribe(sub);
      natsSubscription_Destroy(sub);
    }
  }
  if (!delete_key) return;
  absl::MutexLock lock(&kv_mu_);
  if (kv_ == nullptr) return;
  // Only a lease still ours: a node may have taken the name over.
  kvEntry* current = nullptr;
  if (kvStore_Get(&current, kv_, local.key.c_str()) != NATS_OK) return;
  const bool ours = kvEntry_Revision(current) == local.revision;
  kvEntry_Destroy(current);
  if (ours) kvStore_Delete(kv_, local.key.c_str());
}

void ClusterRelay::TapNewTiers() {
  std::vector<std::pair<std::shared_ptr<Stream>, std::shared_ptr<RelayTap>>>
      joins;
  {
    absl::MutexLock lock(&mu_);
    for (auto& [name, local] : locals_) {
      std::shared_ptr<Stream> stream = local.stream.lock();
      if (stream == nullptr || stream->version() == local.tiers_version) {
        continue;
      }
      local.tiers_version = stream->version();
      for (const std::shared_ptr<Tier>& tier : stream->Tiers()) {
        const double rate = tier->bitrate_bps();
        const bool tapped = std::any_of(
            local.taps.begin(), local.taps.end(), [rate](const auto& tap) {
              return tap->subscriber()->options().target_bitrate_bps == rate;
            });
        if (tapped) continue;
        auto tap = std::make_shared<RelayTap>(
            this, name, rate,
            absl::StrCat(kTierPrefix, local.key, ".", TierToken(rate)));
        local.taps.push_back(tap);
        joins.emplace_back(stream, std::move(tap));
      }
    }
  }
  for (const auto& [stream, tap] : joins) {
    // Joins the tier of exactly its rate (Stream::AddSubscriber), outside
    // the subscriber limits: the relay stands for a whole node.
    if (absl::Status status = stream->AddSubscriber(tap->subscriber(), 0);
        !status.ok()) {
      std::fprintf(stderr, "mocastd: cluster: cannot relay stream %s: %s\n",
                   stream->name().c_str(), status.ToString().c_str());
    }
  }
}

void ClusterRelay::Beat() {
  std::vector<std::pair<std::string, std::string>> beats;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [name, local] : locals_) {
      std::shared_ptr<Stream> stream = local.stream.lock();
      if (stream == nullptr) continue;
      wire::Beat beat;
      beat.set_lease(local.lease);
      beat.set_frames_ingested(stream->frames_ingested());
      for (const auto& tier : stream->Tiers()) {
        beat.add_tier_bitrates_bps(tier->bitrate_bps());
      }
      beats.emplace_back(absl::StrCat(kBeatPrefix, local.key),
                         beat.SerializeAsString());
    }
  }
  for (const auto& [subject, data] : beats) Publish(subject, data);
}

void ClusterRelay::RenewLeases() {
  struct Renewal {
    std::string name, key, entry;
    uint64_t revision;
  };
  std::vector<Renewal> renewals;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [name, local] : locals_) {
      renewals.push_back({name, local.key, local.entry, local.revision});
    }
  }
  if (renewals.empty() || !connected()) return;
  absl::MutexLock kv_lock(&kv_mu_);
  if (kv_ == nullptr) return;
  for (Renewal& renewal : renewals) {
    uint64_t revision = 0;
    const natsStatus s = kvStore_Update(
        &revision, kv_, renewal.key.c_str(), renewal.entry.data(),
        static_cast<int>(renewal.entry.size()), renewal.revision);
    if (s != NATS_OK) {
      std::fprintf(stderr,
                   "mocastd: cluster: cannot renew the lease of stream %s: "
                   "%s\n",
                   renewal.name.c_str(), nats_GetLastError(nullptr));
      continue;
    }
    absl::MutexLock lock(&mu_);
    auto it = locals_.find(renewal.name);
    if (it != locals_.end() && it->second.revision == renewal.revision) {
      it->second.revision = revision;
      it->second.renewed = absl::Now();
    }
  }
}

void ClusterRelay::OnBeat(natsConnection*, natsSubscription*, natsMsg* msg,
                          void* closure) {
  auto* relay = static_cast<ClusterRelay*>(closure);
  const std::vector<std::string> tokens =
      SubjectTokens(natsMsg_GetSubject(msg), kBeatPrefix);
  wire::Beat beat;
  const bool parsed =
      tokens.size() == 1 &&
      beat.ParseFromArray(natsMsg_GetData(msg), natsMsg_GetDataLength(msg));
  natsMsg_Destroy(msg);
  if (!parsed || relay->stopped_.load()) return;
  const std::string& key = tokens[0];
  absl::MutexLock lock(&relay->mu_);
  for (const auto& [name, local] : relay->locals_) {
    if (local.key == key) return;  // ours
  }
  auto it = relay->proxies_.find(key);
  if (beat.ended()) {
    if (it != relay->proxies_.end() && it->second.lease == beat.lease()) {
      const absl::Status status(static_cast<absl::StatusCode>(beat.end_code()),
                                beat.end_message());
      relay->Post([relay, key, status] {
        // The stream's last packets come on other subscriptions: give them
        // a moment to arrive before the end.
        absl::SleepFor(absl::Milliseconds(200));
        relay->EndProxy(key, status, false);
      });
    }
    return;
  }
  if (it != relay->proxies_.end() && it->second.lease == beat.lease()) {
    Proxy& proxy = it->second;
    proxy.last_beat = absl::Now();
    proxy.stream->SetOriginFramesIngested(beat.frames_ingested());
    std::vector<double> rates(beat.tier_bitrates_bps().begin(),
                              beat.tier_bitrates_bps().end());
    if (rates != proxy.rates) {
      proxy.rates = std::move(rates);
      relay->Post([relay, key] { relay->FetchStats(key); });
    }
    return;
  }
  if (relay->discovering_.insert(key).second) {
    relay->Post(
        [relay, key, lease = beat.lease()] { relay->Discover(key, lease); });
  }
}

void ClusterRelay::Discover(const std::string& key, const std::string& lease) {
  auto done = [this, &key] {
    absl::MutexLock lock(&mu_);
    discovering_.erase(key);
  };
  wire::DirectoryEntry entry;
  {
    absl::MutexLock lock(&kv_mu_);
    kvEntry* current = nullptr;
    if (kv_ == nullptr || kvStore_Get(&current, kv_, key.c_str()) != NATS_OK) {
      done();
      return;
    }
    entry.ParseFromArray(kvEntry_Value(current), kvEntry_ValueLen(current));
    kvEntry_Destroy(current);
  }
  if (entry.lease() != lease) {
    done();
    return;
  }
  natsMsg* reply = nullptr;
  wire::OriginStats origin;
  if (natsConnection_Request(
          &reply, nc_, absl::StrCat(kStatsPrefix, key).c_str(), nullptr, 0,
          Millis(options_.request_timeout_s)) != NATS_OK) {
    done();
    return;
  }
  origin.ParseFromArray(natsMsg_GetData(reply), natsMsg_GetDataLength(reply));
  natsMsg_Destroy(reply);
  absl::StatusOr<proto::StreamDescription> description =
      proto::StreamHeaderFromProto(entry.header());
  std::vector<RelayedTierSpec> tiers;
  for (int i = 0;
       i < origin.stats().tiers_size() && i < origin.codec_headers_size();
       ++i) {
    const std::string& bytes = origin.codec_headers(i);
    absl::StatusOr<codec::StreamHeader> header =
        codec::ParseStreamHeader(absl::MakeConstSpan(
            reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    if (!header.ok()) continue;
    tiers.push_back({origin.stats().tiers(i).bitrate_bps(), *header});
  }
  if (!description.ok() || origin.lease() != lease || tiers.empty()) {
    if (!description.ok()) {
      std::fprintf(stderr, "mocastd: cluster: a bad directory entry: %s\n",
                   description.status().ToString().c_str());
    }
    done();
    return;
  }
  bool replace = false;
  {
    absl::MutexLock lock(&mu_);
    auto it = proxies_.find(key);
    replace = it != proxies_.end() && it->second.lease != lease;
  }
  if (replace) {
    EndProxy(key,
             absl::UnavailableError(absl::StrCat("stream \"", description->name,
                                                 "\" is published again, at "
                                                 "cluster node \"",
                                                 entry.origin_node(), "\"")),
             false);
  }
  const std::string name = description->name;
  absl::StatusOr<std::shared_ptr<Stream>> stream = hub_->CreateRelayedStream(
      *std::move(description), entry.origin_node(), tiers,
      [this, key](double bitrate_bps) {
        Post([this, key, bitrate_bps] { AskIntra(key, bitrate_bps); });
      });
  if (!stream.ok()) {
    std::fprintf(stderr, "mocastd: cluster: cannot relay stream %s: %s\n",
                 name.c_str(), stream.status().ToString().c_str());
    done();
    return;
  }
  (*stream)->SetOriginStats(StatsFromProto(origin.stats(), origin));
  (*stream)->SetStatsReadHook([this, key] {
    absl::MutexLock lock(&mu_);
    auto it = proxies_.find(key);
    if (it != proxies_.end()) it->second.stats_read = absl::Now();
  });
  absl::MutexLock lock(&mu_);
  discovering_.erase(key);
  Proxy& proxy = proxies_[key];
  proxy.name = name;
  proxy.lease = lease;
  proxy.origin = entry.origin_node();
  proxy.stream = *stream;
  proxy.last_beat = absl::Now();
  proxy.stats_fetched = absl::Now();
  for (const RelayedTierSpec& spec : tiers) {
    proxy.rates.push_back(spec.bitrate_bps);
  }
}

void ClusterRelay::FetchStats(const std::string& key) {
  std::shared_ptr<Stream> stream;
  std::string lease;
  {
    absl::MutexLock lock(&mu_);
    auto it = proxies_.find(key);
    if (it == proxies_.end()) return;
    stream = it->second.stream;
    lease = it->second.lease;
    it->second.stats_fetched = absl::Now();
  }
  natsMsg* reply = nullptr;
  if (natsConnection_Request(
          &reply, nc_, absl::StrCat(kStatsPrefix, key).c_str(), nullptr, 0,
          Millis(options_.request_timeout_s)) != NATS_OK) {
    return;
  }
  wire::OriginStats origin;
  const bool parsed = origin.ParseFromArray(natsMsg_GetData(reply),
                                            natsMsg_GetDataLength(reply));
  natsMsg_Destroy(reply);
  if (!parsed || origin.lease() != lease) return;
  for (int i = 0;
       i < origin.stats().tiers_size() && i < origin.codec_headers_size();
       ++i) {
    const double rate = origin.stats().tiers(i).bitrate_bps();
    if (stream->FindTier(rate) != nullptr) continue;
    const std::string& bytes = origin.codec_headers(i);
    absl::StatusOr<codec::StreamHeader> header =
        codec::ParseStreamHeader(absl::MakeConstSpan(
            reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    if (header.ok()) stream->AddRelayedTier({rate, *header}).IgnoreError();
  }
  stream->SetOriginStats(StatsFromProto(origin.stats(), origin));
}

void ClusterRelay::RefreshStats() {
  const absl::Time now = absl::Now();
  std::vector<std::string> keys;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [key, proxy] : proxies_) {
      // While someone reads them, at most once a second.
      if (proxy.stats_read > proxy.stats_fetched &&
          now - proxy.stats_fetched >= absl::Seconds(1)) {
        keys.push_back(key);
      }
    }
  }
  for (const std::string& key : keys) FetchStats(key);
}

void ClusterRelay::CheckOrigins() {
  const absl::Time now = absl::Now();
  const absl::Duration timeout = absl::Seconds(options_.origin_timeout_s);
  std::vector<std::pair<std::string, std::string>> dead;  // key, status text
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [key, proxy] : proxies_) {
      if (now - proxy.last_beat > timeout) {
        dead.emplace_back(
            key, absl::StrCat("stream \"", proxy.name,
                              "\": its origin, "
                              "cluster node \"",
                              proxy.origin, "\", has not been heard for ",
                              absl::FormatDuration(now - proxy.last_beat)));
      }
    }
  }
  for (const auto& [key, message] : dead) {
    EndProxy(key, absl::UnavailableError(message), true);
  }
}

void ClusterRelay::EndProxy(const std::string& key, const absl::Status& status,
                            bool origin_dead) {
  Proxy proxy;
  {
    absl::MutexLock lock(&mu_);
    auto it = proxies_.find(key);
    if (it == proxies_.end()) return;
    proxy = std::move(it->second);
    proxies_.erase(it);
    if (origin_dead) {
      if (dead_leases_.size() > 1024) dead_leases_.clear();
      dead_leases_.insert(proxy.lease);
    }
    for (auto& [rate, feed] : proxy.feeds) retired_feeds_.push_back(feed);
  }
  for (auto& [rate, sub] : proxy.subscribed) {
    natsSubscription_Unsubscribe(sub);
    natsSubscription_Destroy(sub);
  }
  hub_->EndStream(proxy.stream, status);
}

void ClusterRelay::AskIntra(const std::string& key, double bitrate_bps) {
  SyncInterest();
  natsMsg* reply = nullptr;
  const std::string subject =
      absl::StrCat(kIntraPrefix, key, ".", TierToken(bitrate_bps));
  if (natsConnection_Request(&reply, nc_, subject.c_str(), nullptr, 0,
                             Millis(options_.request_timeout_s)) == NATS_OK) {
    natsMsg_Destroy(reply);
  }
}

void ClusterRelay::SyncInterest() {
  absl::MutexLock lock(&mu_);
  for (auto& [key, proxy] : proxies_) {
    for (const std::shared_ptr<Tier>& tier : proxy.stream->Tiers()) {
      const double rate = tier->bitrate_bps();
      const bool wanted = tier->num_subscribers() > 0;
      auto it = proxy.subscribed.find(rate);
      if (wanted && it == proxy.subscribed.end()) {
        auto feed = std::make_shared<TierFeed>();
        feed->relay = this;
        feed->tier = tier;
        feed->bytes_received = &packet_bytes_received_;
        natsSubscription* sub = nullptr;
        const std::string subject =
            absl::StrCat(kTierPrefix, key, ".", TierToken(rate));
        if (natsConnection_Subscribe(&sub, nc_, subject.c_str(),
                                     &ClusterRelay::OnPacket,
                                     feed.get()) != NATS_OK) {
          continue;
        }
        // A live stream's queue is the subscribers'; NATS only hands on.
        natsSubscription_SetPendingLimits(sub, 65536, 64 * 1024 * 1024);
        proxy.subscribed[rate] = sub;
        proxy.feeds[rate] = std::move(feed);
      } else if (!wanted && it != proxy.subscribed.end()) {
        natsSubscription_Unsubscribe(it->second);
        natsSubscription_Destroy(it->second);
        proxy.subscribed.erase(it);
        retired_feeds_.push_back(proxy.feeds[rate]);
        proxy.feeds.erase(rate);
      }
    }
  }
  if (!proxies_.empty()) {
    // Makes the interest known to the server before any intra request.
    natsConnection_FlushTimeout(nc_, Millis(options_.request_timeout_s));
  }
}

void ClusterRelay::OnPacket(natsConnection*, natsSubscription*, natsMsg* msg,
                            void* closure) {
  auto* feed = static_cast<TierFeed*>(closure);
  const int length = natsMsg_GetDataLength(msg);
  wire::TierPacket in;
  const bool parsed = in.ParseFromArray(natsMsg_GetData(msg), length);
  natsMsg_Destroy(msg);
  feed->bytes_received->fetch_add(static_cast<uint64_t>(length),
                                  std::memory_order_relaxed);
  std::shared_ptr<Tier> tier = feed->tier.lock();
  if (!parsed || tier == nullptr) return;
  if (feed->last_index.has_value() && in.index() != *feed->last_index + 1 &&
      !feed->resync) {
    feed->resync = true;
    tier->RequestIntra();
  }
  feed->last_index = in.index();
  if (feed->resync && !in.intra()) return;
  feed->resync = false;
  RelayedPacket packet;
  packet.data = std::move(*in.mutable_data());
  packet.intra = in.intra();
  packet.sequences.assign(in.sequences().begin(), in.sequences().end());
  packet.capture_times_us.assign(in.capture_times_us().begin(),
                                 in.capture_times_us().end());
  packet.received = std::chrono::steady_clock::now();
  tier->Forward(packet).IgnoreError();
}

void ClusterRelay::OnIntraRequest(natsConnection* nc, natsSubscription*,
                                  natsMsg* msg, void* closure) {
  auto* relay = static_cast<ClusterRelay*>(closure);
  const std::vector<std::string> tokens =
      SubjectTokens(natsMsg_GetSubject(msg), kIntraPrefix);
  const std::string reply =
      natsMsg_GetReply(msg) == nullptr ? "" : natsMsg_GetReply(msg);
  natsMsg_Destroy(msg);
  std::string answer = "unknown";
  if (tokens.size() == 2) {
    std::shared_ptr<Stream> stream;
    {
      absl::MutexLock lock(&relay->mu_);
      for (const auto& [name, local] : relay->locals_) {
        if (local.key == tokens[0]) stream = local.stream.lock();
      }
    }
    if (stream != nullptr) {
      for (const std::shared_ptr<Tier>& tier : stream->Tiers()) {
        if (TierToken(tier->bitrate_bps()) == tokens[1]) {
          tier->RequestIntra();
          answer = "ok";
        }
      }
    }
  }
  if (!reply.empty())
    natsConnection_PublishString(nc, reply.c_str(), answer.c_str());
}

void ClusterRelay::OnStatsRequest(natsConnection* nc, natsSubscription*,
                                  natsMsg* msg, void* closure) {
  auto* relay = static_cast<ClusterRelay*>(closure);
  const std::vector<std::string> tokens =
      SubjectTokens(natsMsg_GetSubject(msg), kStatsPrefix);
  const std::string reply =
      natsMsg_GetReply(msg) == nullptr ? "" : natsMsg_GetReply(msg);
  natsMsg_Destroy(msg);
  if (tokens.size() != 1 || reply.empty()) return;
  std::shared_ptr<Stream> stream;
  std::string lease;
  {
    absl::MutexLock lock(&relay->mu_);
    for (const auto& [name, local] : relay->locals_) {
      if (local.key == tokens[0]) {
        stream = local.stream.lock();
        lease = local.lease;
      }
    }
  }
  if (stream == nullptr) return;
  const StreamStats stats = stream->Stats();
  wire::OriginStats out;
  out.set_lease(lease);
  StatsToProto(stats, out.mutable_stats());
  for (const TierStats& tier_stats : stats.tiers) {
    std::shared_ptr<Tier> tier = stream->FindTier(tier_stats.bitrate_bps);
    out.add_codec_headers(
        tier == nullptr ? "" : codec::SerializeStreamHeader(tier->header()));
    out.add_frames_measured(tier_stats.frames_measured);
  }
  const std::string data = out.SerializeAsString();
  natsConnection_Publish(nc, reply.c_str(), data.data(),
                         static_cast<int>(data.size()));
}

void ClusterRelay::Publish(const std::string& subject,
                           const std::string& data) {
  if (nc_ == nullptr) return;
  natsConnection_Publish(nc_, subject.c_str(), data.data(),
                         static_cast<int>(data.size()));
}

void ClusterRelay::CountPublishedPacket(size_t bytes) {
  packet_bytes_published_.fetch_add(bytes, std::memory_order_relaxed);
}

ClusterCounters ClusterRelay::Counters() const {
  ClusterCounters counters;
  counters.connected = connected();
  counters.packet_bytes_received = packet_bytes_received_.load();
  counters.packet_bytes_published = packet_bytes_published_.load();
  if (nc_ != nullptr && !stopped_.load()) {
    natsStatistics* stats = nullptr;
    if (natsStatistics_Create(&stats) == NATS_OK) {
      if (natsConnection_GetStats(nc_, stats) == NATS_OK) {
        natsStatistics_GetCounts(stats, &counters.in_msgs, &counters.in_bytes,
                                 &counters.out_msgs, &counters.out_bytes,
                                 &counters.reconnects);
      }
      natsStatistics_Destroy(stats);
    }
  }
  absl::MutexLock lock(&mu_);
  counters.remote_streams = static_cast<int>(proxies_.size());
  for (const auto& [key, proxy] : proxies_) {
    counters.remote_tiers_subscribed +=
        static_cast<int>(proxy.subscribed.size());
  }
  return counters;
}

std::vector<prometheus::MetricFamily> ClusterRelay::Collect() const {
  const ClusterCounters c = Counters();
  std::vector<prometheus::MetricFamily> families;
  auto add = [&families](const char* name, const char* help,
                         prometheus::MetricType type, double value) {
    prometheus::MetricFamily family;
    family.name = name;
    family.help = help;
    family.type = type;
    prometheus::ClientMetric metric;
    if (type == prometheus::MetricType::Counter) {
      metric.counter.value = value;
    } else {
      metric.gauge.value = value;
    }
    family.metric.push_back(std::move(metric));
    families.push_back(std::move(family));
  };
  using prometheus::MetricType;
  add("mocast_cluster_connected",
      "1 while this node is connected to its NATS cluster, 0 while it is not "
      "(its local streams are served either way)",
      MetricType::Gauge, c.connected ? 1 : 0);
  add("mocast_cluster_received_bytes_total",
      "NATS payload bytes this node received (packets, beats, replies)",
      MetricType::Counter, static_cast<double>(c.in_bytes));
  add("mocast_cluster_sent_bytes_total", "NATS payload bytes this node sent",
      MetricType::Counter, static_cast<double>(c.out_bytes));
  add("mocast_cluster_reconnects_total", "NATS reconnections of this node",
      MetricType::Counter, static_cast<double>(c.reconnects));
  add("mocast_cluster_packet_received_bytes_total",
      "bytes of tier packets received for this node's relayed streams",
      MetricType::Counter, static_cast<double>(c.packet_bytes_received));
  add("mocast_cluster_packet_published_bytes_total",
      "bytes of tier packets this node published for its own streams",
      MetricType::Counter, static_cast<double>(c.packet_bytes_published));
  add("mocast_cluster_remote_streams",
      "streams published at other nodes, relayed here", MetricType::Gauge,
      c.remote_streams);
  add("mocast_cluster_remote_tiers_subscribed",
      "tiers of remote streams this node subscribes to (those with a local "
      "subscriber)",
      MetricType::Gauge, c.remote_tiers_subscribed);
  return families;
}

std::string StreamKey(const std::string& name) {
  return absl::BytesToHexString(name);
}

std::string TierToken(double bitrate_bps) {
  return absl::StrReplaceAll(absl::StrCat(bitrate_bps), {{".", "_"}});
}

}  // namespace mocast::server::cluster
