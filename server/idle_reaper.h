// IdleReaper: the one thread that ends the streams of idle publishers
// (StreamHub::EndIdleStreams) every `period`, so that no stream needs a
// timer of its own.
//
// Thread-safe; the hub must outlive the reaper.
#ifndef MOCAST_SERVER_IDLE_REAPER_H_
#define MOCAST_SERVER_IDLE_REAPER_H_

#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/stream_hub.h"

namespace mocast::server {

class IdleReaper {
 public:
  // Starts the thread.
  IdleReaper(StreamHub* hub, absl::Duration period);
  // Stop()s.
  ~IdleReaper();

  IdleReaper(const IdleReaper&) = delete;
  IdleReaper& operator=(const IdleReaper&) = delete;

  // Joins the thread. Idempotent.
  void Stop();

 private:
  void Run();

  StreamHub* const hub_;
  const absl::Duration period_;
  absl::Mutex mu_;
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_IDLE_REAPER_H_
