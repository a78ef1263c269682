// RateController: picks the quantizer index, packet by packet, under a leaky
// bucket: a target R (bit/s) with a buffer of S seconds, so that for every
// interval of the stream the bits sent are at most R x (its length + S), and
// the mean lands on R. One loop: a model of the bits per frame at the current
// index (predicted packets averaged over `average_s`, intra packets over the
// intra packets, mixed at the intra interval; one index unit scales them by
// 2^(-1/gain), gain = 8 x bits per channel-sample) moves a fractional index
// over `correct_s` towards the index at which the model spends the wanted
// rate: R less the loop's error paid back over S seconds (or what is left of
// a file, if shorter). The error is the debt (bits sent less R x time) less
// its anchor: a file's is 0, then the debt at S seconds, so that the mean
// after them lands; a live stream's follows the debt over 30 s, so that the
// mean lands over every 30 s and an old underspend is not paid back for ever.
// The bucket's fullness above 3/4 of R x S is the error when it is the
// larger: room for an intra packet on demand. The bucket's edge is CapBits():
// the encoder codes a packet that would spend more coarser (a predicted
// low-delay packet: not at all), so the bound holds whatever the model says.
// Encoder-only; not thread-safe.
#ifndef MOCAST_CODEC_RATE_CONTROLLER_H_
#define MOCAST_CODEC_RATE_CONTROLLER_H_

#include <array>
#include <cstdint>
#include <functional>

namespace mocast::codec {

// The first frame of calendar second `second` (frame n is at n / rate
// seconds), and the calendar second frame `frame` falls in.
int64_t FirstFrameOfSecond(int64_t second, double sample_rate_hz);
int64_t SecondOfFrame(int64_t frame, double sample_rate_hz);

// A range of packet sizes in bits.
struct BitsWindow {
  double lo = 0;
  double hi = 0;
};

// The index nearest `anchor` at which `bits_at` (falling with the index)
// lies within `window`: `anchor` itself if it does; otherwise it steps
// towards the window's near edge by as many units as the rate curve
// measured so far says it takes (1/8 of a halving per unit before the
// second trial) until a trial lands inside or beyond, then bisects down to
// the index next to the last one outside. If no index lands inside (a
// window narrower than one index step, or beyond the range), the index of
// the nearest size found.
int NearestIndexWithin(int anchor, BitsWindow window,
                       const std::function<double(int)>& bits_at);

// The buffer S the bucket allows, in seconds.
inline constexpr double kMinRateBufferS = 0.25;
inline constexpr double kMaxRateBufferS = 10.0;

// Time constants of the loop, in seconds.
struct RateControllerTiming {
  double average_s;  // of the bits per predicted frame
  double correct_s;  // of the index's move towards its aim
  // One packet per frame, and a packet per block.
  static RateControllerTiming LowDelay();
  static RateControllerTiming Block();
};

class RateController {
 public:
  // `frames_per_intra`: frames between periodic intra packets (a huge number
  // for none). `channels`: the channels coded under this controller (sets
  // the gain). `buffer_s`: S, in [kMinRateBufferS, kMaxRateBufferS].
  RateController(double target_bps, double sample_rate_hz, int frames_per_intra,
                 int channels, double buffer_s, RateControllerTiming timing);

  int step_index() const { return index_; }
  double target_bps() const { return target_bps_; }
  double buffer_s() const { return buffer_s_; }

  // The channels under this controller whose input moved in the last second
  // (at least 1), for the gain: a still channel spends nothing at any
  // quantizer (per-group targets: a hand that barely moves).
  void SetGainChannels(int channels);

  // The stream ends after frame `end_frame` - 1 (a file; <= 0: a live
  // stream): after the first S seconds the loop lands the mean.
  void SetEndFrame(int64_t end_frame);

  // The stream's first frame is its reference pose (EncoderConfig::
  // reference_pose), so its first intra packet costs almost nothing: the
  // intra model learns from the next one.
  void SetFirstIntraIsReference() { first_intra_is_reference_ = true; }

  // The most bits the next packet, of `frames` frames, may spend:
  // R x (S + its length) less the bucket's fullness.
  double CapBits(int frames) const;
  // The bucket's fullness in bits: the most, over every interval ending
  // with the last packet, of its bits less R x its length (at least 0).
  double fullness_bits() const { return fullness_; }
  // The bits per frame the loop wants spent now.
  double wanted_bits_per_frame() const { return wanted_bits_per_frame_; }
  // Whether the stream's known end is within S seconds: the loop then pays
  // its debt back over what is left.
  bool NearTheEnd() const {
    return end_frame_ > 0 && static_cast<double>(end_frame_ - total_frames_) <=
                                 buffer_s_ * sample_rate_hz_;
  }
  // The next packet is coded at `index` (a block's search, or a packet the
  // cap made coarser); the loop's own index is left alone, and the index
  // after the next Update is the loop's again.
  void CodeNextAt(int index);

  // Accounts for one packet of `bits` covering `frames` frames. `still`:
  // its input frames repeat the frame before on every channel coded here (a
  // held pose): its bits count, but it says nothing of the rate curve of the
  // motion, so a still predicted packet moves neither the model nor the
  // index (a held pose spends nothing at any index: the loop would run to
  // the finest quantizer and spend a burst where the motion resumes).
  void Update(int64_t bits, int frames, bool intra, bool still = false);

  // Out of reach: a packet at the coarsest quantizer went over CapBits, or
  // over a window of 2 s (judged from 1 s on), the packets, coded within 4
  // units of the coarsest quantizer on average, spent over 5 % more than the
  // target, or at the finest over 5 % less. kHeldStill:
  // the mean after the first second ended over 5 % under the target, with no
  // other report, on input that held still (Update's `still`) for long
  // enough that, had the held frames spent the target, the mean would have
  // landed. kMissed: a file's mean after the first S seconds (judged over at
  // least S seconds) missed the target by over 5 %, for none of these
  // reasons: the loop did not find the index in time.
  enum class Reach {
    kWithin,
    kBelowCoarsest,
    kAboveFinest,
    kHeldStill,
    kMissed
  };
  Reach reach() const { return reach_; }
  // The stream has ended: a last window of at least kLastReachWindowS is
  // judged, against the mean too; a report is withdrawn if the mean after
  // the first second landed within 5 % and the bucket held.
  void EndOfStream();
  static constexpr double kLastReachWindowS = 0.5;
  bool out_of_reach() const { return reach_ != Reach::kWithin; }
  // The deciding window's rate in bit/s and its length in seconds.
  double edge_bps() const { return edge_bps_; }
  double edge_window_s() const { return edge_window_s_; }
  // The rate after the first second once there is one, else from the start.
  double measured_bps() const;
  // A file's mean after the first S seconds, in bit/s (0 before them).
  double mean_after_buffer_bps() const;
  // Seconds of still input after the first second.
  double still_seconds() const {
    return static_cast<double>(still_frames_after_first_) / sample_rate_hz_;
  }

 private:
  void UpdateModel(int64_t bits, int frames, bool intra_model);
  void UpdateWanted();
  // Moves index_ to `index`, moving the bit models along the rate curve.
  void Rescale(int index);
  void UpdateReach(int64_t bits, double seconds, int coded_at);

  RateControllerTiming timing_;
  double target_bps_;
  double sample_rate_hz_;
  double buffer_s_;
  int frames_per_intra_;
  int channels_;
  int gain_channels_;
  double wanted_bits_per_frame_;
  double index_f_;  // the loop's index
  int index_;       // the next packet's, where the models are

  int64_t end_frame_ = -1;
  int64_t total_frames_ = 0;
  int64_t total_bits_ = 0;
  double fullness_ = 0;      // the bucket
  double debt_bits_ = 0;     // bits less R x time
  double anchor_bits_ = 0;   // the debt the loop holds
  bool counted_ = false;     // a file's packets after its first S seconds
  bool overflowed_ = false;  // a packet went over CapBits (out of reach)
  bool first_intra_is_reference_ = false;
  bool seen_intra_ = false;
  double occupancy_ = 1;    // fraction of predicted packets with bits
  double inter_bits_ = -1;  // bits per predicted frame at index_
  double intra_bits_ = -1;  // bits per intra packet at index_

  int64_t bits_after_buffer_ = 0;  // of packets starting after the first S
  int64_t frames_after_buffer_ = 0;
  int64_t bits_after_first_ = 0;  // of packets starting after the first 1 s
  int64_t frames_after_first_ = 0;
  int64_t still_frames_after_first_ = 0;
  // The 2 s windows of the out-of-reach test, the second opening 1 s after
  // the first: seconds (negative: opens in -s), bits, index x seconds.
  struct ReachWindow {
    double s = 0;
    double bits = 0;
    double index_s = 0;
  };
  std::array<ReachWindow, 2> windows_ = {ReachWindow{}, ReachWindow{-1.0}};
  void JudgeReach(const ReachWindow& w, double bps);
  Reach reach_ = Reach::kWithin;
  double edge_bps_ = 0;
  double edge_window_s_ = 0;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_RATE_CONTROLLER_H_
