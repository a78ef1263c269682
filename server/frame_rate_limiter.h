// FrameRateLimiter: a token bucket of stream time against wall time, for one
// publisher. The bucket holds at most `burst_s` seconds of stream time and
// starts full; it refills at `factor` seconds of stream time per second of
// wall time. A batch of n frames at `sample_rate_hz` takes n / rate seconds
// of stream time, all or nothing: a publisher may send a burst at once, then
// at most `factor` times its declared rate.
//
// Not thread-safe: the publisher's reactor owns it.
#ifndef MOCAST_SERVER_FRAME_RATE_LIMITER_H_
#define MOCAST_SERVER_FRAME_RATE_LIMITER_H_

#include <algorithm>
#include <chrono>

namespace mocast::server {

class FrameRateLimiter {
 public:
  using Clock = std::chrono::steady_clock;

  // factor 0 admits everything. sample_rate_hz > 0, burst_s >= 0.
  FrameRateLimiter(double sample_rate_hz, double factor, double burst_s,
                   Clock::time_point now)
      : rate_hz_(sample_rate_hz),
        factor_(factor),
        burst_s_(burst_s),
        tokens_s_(burst_s),
        last_(now) {}

  // Takes `frames` frames' stream time at `now`; false (nothing taken) when
  // the bucket holds less.
  bool Admit(int frames, Clock::time_point now) {
    if (factor_ <= 0) return true;
    const double elapsed_s = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    tokens_s_ =
        std::min(burst_s_, tokens_s_ + factor_ * std::max(0.0, elapsed_s));
    const double need_s = frames / rate_hz_;
    if (need_s > tokens_s_) return false;
    tokens_s_ -= need_s;
    return true;
  }

 private:
  const double rate_hz_;
  const double factor_;
  const double burst_s_;
  double tokens_s_;
  Clock::time_point last_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_FRAME_RATE_LIMITER_H_
