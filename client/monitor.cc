#include "client/monitor.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/grpc_channel.h"

namespace mocast::client {
namespace {

constexpr size_t kMaxNameWidth = 40;

// The name cut to `width` characters ("..." marks a cut).
std::string FitName(const std::string& name, size_t width) {
  if (name.size() <= width) return name;
  return absl::StrCat(name.substr(0, width - 3), "...");
}

size_t NameWidth(absl::Span<const v1::StreamStats> streams) {
  size_t width = 6;  // "stream"
  for (const v1::StreamStats& s : streams) {
    width = std::max(width, std::min(s.stream().size(), kMaxNameWidth));
  }
  return width;
}

// The columns after the stream's: tier, measured, subs, 4 qualities,
// skipped.
std::string TierColumns(const std::string& tier, const std::string& measured,
                        const std::string& subscribers,
                        const v1::GroupQuality& q, const std::string& skipped) {
  auto db = [&q](double value) {
    return q.still() ? std::string("still") : FormatDb(value);
  };
  return absl::StrFormat("%-12s %9s %5s %7s %7s %8s %9s %8s", tier, measured,
                         subscribers, db(q.psnr_db()), db(q.vpsnr_db()),
                         db(q.total_psnr_db()), db(q.total_vpsnr_db()),
                         skipped);
}

}  // namespace

std::string FormatDb(double db) {
  if (std::isnan(db)) return "-";
  if (std::isinf(db)) return db > 0 ? "inf" : "-inf";
  return absl::StrFormat("%.1f", db);
}

std::string FormatKbps(double bps) {
  return absl::StrFormat("%.2f", bps / 1000.0);
}

std::string FormatStatsTable(absl::Span<const v1::StreamStats> streams,
                             bool per_group) {
  const int width = static_cast<int>(NameWidth(streams));
  std::string out = absl::StrFormat(
      "%-*s %9s %5s | %-12s %9s %5s %7s %7s %8s %9s %8s\n", width, "stream",
      "frames", "subs", "tier kbit/s", "measured", "subs", "PSNR", "VPSNR",
      "PSNR tot", "VPSNR tot", "skipped");
  out += absl::StrFormat("%-*s %9s %5s | %-12s %9s %5s %7s %7s %8s %9s %8s\n",
                         width, "", "", "", "", "kbit/s", "", "dB", "dB", "dB",
                         "dB", "frames");
  if (streams.empty()) {
    out += "(no live streams)\n";
    return out;
  }
  for (const v1::StreamStats& s : streams) {
    const std::string stream_columns =
        absl::StrFormat("%-*s %9d %5d", width, FitName(s.stream(), width),
                        s.frames_ingested(), s.subscribers());
    const std::string blank(stream_columns.size(), ' ');
    if (s.tiers().empty()) {
      v1::GroupQuality none;
      none.set_psnr_db(NAN);
      none.set_vpsnr_db(NAN);
      none.set_total_psnr_db(NAN);
      none.set_total_vpsnr_db(NAN);
      absl::StrAppend(&out, stream_columns, " | ",
                      TierColumns("-", "-", "-", none, "-"), "\n");
      continue;
    }
    bool first = true;
    for (const v1::TierStats& tier : s.tiers()) {
      absl::StrAppend(&out, first ? stream_columns : blank, " | ",
                      TierColumns(FormatKbps(tier.bitrate_bps()),
                                  FormatKbps(tier.measured_bitrate_bps()),
                                  absl::StrCat(tier.subscribers()), tier.all(),
                                  absl::StrCat(tier.frames_skipped())),
                      "\n");
      first = false;
      if (!tier.rate_warning().empty()) {
        absl::StrAppend(&out, blank, " |   out of reach: ", tier.rate_warning(),
                        "\n");
      }
      if (!per_group) continue;
      for (const v1::GroupQuality& group : tier.groups()) {
        absl::StrAppend(
            &out, blank, " | ",
            TierColumns(absl::StrCat("  ", group.group()), "", "", group, ""),
            "\n");
      }
    }
  }
  return out;
}

std::string FormatStreamList(absl::Span<const v1::StreamStats> streams) {
  const int width = static_cast<int>(NameWidth(streams));
  std::string out = absl::StrFormat("%-*s %10s %11s  %s\n", width, "stream",
                                    "frames", "subscribers", "tiers (kbit/s)");
  if (streams.empty()) {
    out += "(no live streams)\n";
    return out;
  }
  for (const v1::StreamStats& s : streams) {
    std::vector<std::string> tiers;
    for (const v1::TierStats& tier : s.tiers()) {
      tiers.push_back(absl::StrFormat("%g", tier.bitrate_bps() / 1000.0));
    }
    absl::StrAppendFormat(&out, "%-*s %10d %11d  %s\n", width,
                          FitName(s.stream(), width), s.frames_ingested(),
                          s.subscribers(),
                          tiers.empty() ? "-" : absl::StrJoin(tiers, ", "));
  }
  return out;
}

StatsWatchers::StatsWatchers(v1::MotionService::StubInterface* stub,
                             double interval_s)
    : stub_(stub), interval_s_(interval_s) {}

StatsWatchers::~StatsWatchers() {
  std::lock_guard<std::mutex> track_lock(track_mu_);
  std::map<std::string, std::unique_ptr<Watch>> watches;
  {
    std::lock_guard<std::mutex> lock(mu_);
    watches.swap(watches_);
  }
  for (auto& [name, watch] : watches) watch->context.TryCancel();
  for (auto& [name, watch] : watches) Stop(watch.get());
}

void StatsWatchers::Track(const std::vector<std::string>& names) {
  std::lock_guard<std::mutex> track_lock(track_mu_);
  const std::set<std::string> wanted(names.begin(), names.end());
  std::vector<std::unique_ptr<Watch>> stopped;
  std::vector<std::pair<std::string, Watch*>> started;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto it = watches_.begin(); it != watches_.end();) {
      if (wanted.count(it->first) == 0 || it->second->ended) {
        stopped.push_back(std::move(it->second));
        it = watches_.erase(it);
      } else {
        ++it;
      }
    }
    for (const std::string& name : wanted) {
      if (watches_.count(name) != 0) continue;
      auto watch = std::make_unique<Watch>();
      started.emplace_back(name, watch.get());
      watches_.emplace(name, std::move(watch));
    }
  }
  // Joined outside mu_: a watcher thread takes mu_ to store its stats.
  for (auto& watch : stopped) Stop(watch.get());
  for (auto& [name, watch] : started) {
    watch->thread = std::thread(&StatsWatchers::Run, this, name, watch);
  }
}

std::optional<v1::StreamStats> StatsWatchers::Latest(
    const std::string& name) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = watches_.find(name);
  if (it == watches_.end()) return std::nullopt;
  return it->second->latest;
}

void StatsWatchers::Run(const std::string& name, Watch* watch) {
  v1::WatchStatsRequest request;
  request.set_stream(name);
  request.set_interval_s(interval_s_);
  std::unique_ptr<grpc::ClientReaderInterface<v1::StreamStats>> reader =
      stub_->WatchStats(&watch->context, request);
  v1::StreamStats stats;
  while (reader->Read(&stats)) {
    std::lock_guard<std::mutex> lock(mu_);
    watch->latest = stats;
  }
  // The stream ended (or was cancelled); Track starts a new call if the name
  // is still listed.
  static_cast<void>(reader->Finish());
  std::lock_guard<std::mutex> lock(mu_);
  watch->ended = true;
}

void StatsWatchers::Stop(Watch* watch) {
  watch->context.TryCancel();
  if (watch->thread.joinable()) watch->thread.join();
}

}  // namespace mocast::client
