// `mocast monitor` and `mocast streams`: the text tables of stream
// statistics (StreamStats of mocast.proto) and StatsWatchers, which keeps
// one WatchStats call open per live stream and holds the latest statistics
// each one delivered.
//
// The Format* functions are pure. StatsWatchers is thread-safe; its stub is
// borrowed and must outlive it.
#ifndef MOCAST_CLIENT_MONITOR_H_
#define MOCAST_CLIENT_MONITOR_H_

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/types/span.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "mocast/v1/mocast.pb.h"

namespace mocast::client {

// A quality in dB as the tables print it: one decimal, "inf" for an exact
// reconstruction, "-" for NaN (not defined yet).
std::string FormatDb(double db);

// A rate in bit/s as kbit/s with two decimals ("4.00").
std::string FormatKbps(double bps);

// The monitor table: one row per tier of each stream (the stream's name,
// frames ingested and subscribers on its first row), with the tier's target
// and measured rate, subscribers, PSNR and VPSNR of the whole stream over
// the window and in total, and frames skipped by slow subscribers. A stream
// without tiers gets one row with "-" for the tier columns; no streams give
// a "(no live streams)" line under the header. per_group: after each tier,
// one row per joint group with its PSNR and VPSNR. A group (or stream) whose
// channels are all still (GroupQuality.still) reads "still" there.
std::string FormatStatsTable(absl::Span<const v1::StreamStats> streams,
                             bool per_group = false);

// The `mocast streams` list: name, frames ingested, subscribers and the
// tiers' target rates in kbit/s.
std::string FormatStreamList(absl::Span<const v1::StreamStats> streams);

// Keeps one WatchStats call per tracked stream, each on its own thread.
class StatsWatchers {
 public:
  // `stub` is borrowed. interval_s: the WatchStats interval.
  StatsWatchers(v1::MotionService::StubInterface* stub, double interval_s);
  StatsWatchers(const StatsWatchers&) = delete;
  StatsWatchers& operator=(const StatsWatchers&) = delete;
  // Cancels every call and joins its thread.
  ~StatsWatchers();

  // Watches every stream in `names` (starting a call for a new name, or
  // again for one whose call ended) and stops watching the others.
  void Track(const std::vector<std::string>& names);

  // The latest statistics WatchStats delivered for `name`; nullopt before
  // the first message or for an untracked name.
  std::optional<v1::StreamStats> Latest(const std::string& name) const;

 private:
  struct Watch {
    grpc::ClientContext context;
    std::thread thread;
    std::optional<v1::StreamStats> latest;  // guarded by mu_
    bool ended = false;                     // guarded by mu_
  };
  void Run(const std::string& name, Watch* watch);
  // Cancels and joins; mu_ must not be held.
  static void Stop(Watch* watch);

  v1::MotionService::StubInterface* const stub_;
  const double interval_s_;
  std::mutex track_mu_;  // serializes Track and the destructor
  mutable std::mutex mu_;
  std::map<std::string, std::unique_ptr<Watch>> watches_;  // guarded by mu_
};

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_MONITOR_H_
