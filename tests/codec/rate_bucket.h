// The rate promise of a stream's packets, measured exactly: the leaky
// bucket's bound over every interval, and the mean after the first S seconds.
#ifndef MOCAST_TESTS_CODEC_RATE_BUCKET_H_
#define MOCAST_TESTS_CODEC_RATE_BUCKET_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "codec/packet.h"

namespace mocast::codec {

// What the bound may be over by: the rounding of the sums (the packets are
// whole bytes).
inline constexpr double kBucketSlackBits = 1e-6;

// The bits a packet counts against a target (the whole packet's by default).
using PacketBits = std::function<double(const Packet&)>;
inline double WholePacketBits(const Packet& p) { return 8.0 * p.bytes.size(); }

// The most, over every interval of consecutive packets, of its bits less
// target x (its length + buffer_s): at most 0 (kBucketSlackBits) where the
// bound holds. Packet
// k spans frames [first_frame, first_frame + num_frames), at frame / fs
// seconds. O(n): with D(j) = bits of packets 0..j less target x the end of
// packet j (D = 0 before the first), an interval i+1..j spends D(j) - D(i),
// so the worst interval ending with j starts after the running minimum.
inline double BucketExcessBits(const std::vector<Packet>& packets, double fs,
                               double target_bps, double buffer_s,
                               const PacketBits& bits = WholePacketBits) {
  double prefix = 0, min_d = 0;
  double worst = -std::numeric_limits<double>::infinity();
  for (const Packet& p : packets) {
    prefix += bits(p);
    const double d =
        prefix -
        target_bps * static_cast<double>(p.first_frame + p.num_frames) / fs;
    worst = std::max(worst, d - min_d - target_bps * buffer_s);
    min_d = std::min(min_d, d);
  }
  return worst;
}

// The mean rate, in bit/s, of the packets that start at or after `from_s`
// seconds, over the frames from there to `frames`.
inline double MeanAfter(const std::vector<Packet>& packets, double fs,
                        int64_t frames, double from_s,
                        const PacketBits& bits = WholePacketBits) {
  const auto first = static_cast<int64_t>(std::ceil(from_s * fs - 1e-9));
  double sum = 0;
  for (const Packet& p : packets) {
    if (p.first_frame >= first) sum += bits(p);
  }
  return frames > first ? sum * fs / static_cast<double>(frames - first) : 0.0;
}

}  // namespace mocast::codec

#endif  // MOCAST_TESTS_CODEC_RATE_BUCKET_H_
