// RateController: picks the quantizer index, packet by packet, so that the
// bits spent track a target rate: the mean within 5 % and every calendar
// second (frames [ceil(s fs), ceil((s + 1) fs))) within 25 %. Encoder-only.
//
// Model: at the current index the coder spends `inter` bits per predicted
// frame (averaged over `average_s`, and over at least 4 packets that carry
// bits) and `intra` bits per intra packet (averaged over intra packets);
// the expected rate is their mix at the configured intra interval. One index
// unit scales the bits by 2^(-1/gain), gain = 8 x bits per channel-sample
// (6..64; for intra packets from their own bits; with per-group targets the
// channels counted are those that moved, SetGainChannels). When the index
// moves, the averages are moved to the new index along that curve
// (integrated over the move, so that a move there and back returns the same
// bits; per-group low-delay targets keep the scale by the gain at the
// start, Rescale in the .cc), so bits measured at different indices stay
// comparable. (Scaled by
// the gain at the start of each move, a model that moved finer at a small
// gain and back at the larger gain it had grown to came back larger: where
// the packets sent nothing, the guard's and the rescue's moves finer and
// back grew it without end, and the index stuck at the coarsest: the
// Bandai Namco dance with its first frame held 3 s at 500 bit/s spent 313
// bit/s after the first second, reported below the coarsest quantizer's
// reach; iclone-cmu_005_02 so held at 30 Hz and 1500 bit/s, 850.)
//
// The index starts where the target's bits per channel-sample put the
// median development clip (1 bit at a 1 degree step, 14 index units finer per
// doubling), and the first second adapts three times faster.
//
// Two loops set the index:
//  - the rate loop moves a fractional index towards the index at which the
//    model spends the rate wanted (the target corrected by the bits over or
//    under budget so far: a bucket that drains over `drain_s`, emptied once
//    after the first second), over `correct_s`;
//  - the guard on the current calendar second: when the bits spent in it
//    plus what its remaining frames (and any intra packet due in it) would
//    spend at the rate loop's index end outside +-18 % of its budget, the
//    packets of the rest of the second use the index that ends it on that
//    edge instead. The guard bends the index for its second only; the rate
//    loop's own index is left alone. Its estimate of the remaining
//    predicted packets is the model scaled by what the second's predicted
//    packets spent against it (kMismatchPackets in the .cc).
// Within a second the index moves by at most 4 units per packet towards
// coarser steps and 3 towards finer ones, unless (low delay) even at that
// speed the second would end outside +-21 %: then it jumps to the index that
// ends it on that edge. The packet that opens a second goes back towards the
// rate loop's index by up to 16 units.
// Last, the low-delay encoder codes a predicted packet that would take its
// second over +23 % (CapBits) coarser, or not at all. With the guard
// keeping the seconds, the quantizer stays steady: the quality for the bits is
// best at a constant quantizer (measured on the development clips,
// `bench/rate_control_loss.py`: the rate at equal VPSNR relative to a fixed
// quantizer, 1.86x with a 0.1 s loop and no guard, 1.53x with a guard that
// moved the loop's own index, 1.45x with this one).
//
// Not thread-safe.
#ifndef MOCAST_CODEC_RATE_CONTROLLER_H_
#define MOCAST_CODEC_RATE_CONTROLLER_H_

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>

namespace mocast::codec {

// The first frame of calendar second `second` (frame n is at n / rate
// seconds): the seconds every rate promise is kept in.
int64_t FirstFrameOfSecond(int64_t second, double sample_rate_hz);
// The calendar second frame `frame` falls in.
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
// the nearest size found. (Taking the first trial inside instead cost
// block mode 1.2 % in bench/rate_control_loss.py: the index moves less.)
int NearestIndexWithin(int anchor, BitsWindow window,
                       const std::function<double(int)>& bits_at);

// Time constants of the rate loop, in seconds.
struct RateControllerTiming {
  double average_s;  // of the bits per predicted frame
  double correct_s;  // of the index correction
  double drain_s;    // of the bucket
  // Whether the index may jump past its speed limit to save a second
  // (RescueIndex: reasoned for one packet per frame; block mode has its
  // block search, and a block at 120 Hz ended a second 34 % under with it).
  bool rescue;
  // Whether, with a known end (SetEndFrame), the bucket drains over what is
  // left of the stream once that is less than drain_s, so that the last
  // blocks spend what the earlier ones saved (block mode, whose blocks aim
  // at wanted_bits_per_frame(): on the 54 variants of bench/clip_variants.py
  // rate_control_loss.py block went from 1.297 and 16 of 540 means outside
  // 5 % to 1.244 and 7; low delay has its end guard, and with this measured
  // 1.304 and 17 of 540 against 1.299 and 15 on the development clips and
  // the variants).
  bool drain_to_end;

  // One packet per frame: a slow, steady loop (the guard keeps the seconds).
  static RateControllerTiming LowDelay();
  // A packet per block, each tried at several indices against
  // wanted_bits_per_frame(): the fast loop that search was tuned with.
  static RateControllerTiming Block();
};

class RateController {
 public:
  // `frames_per_intra`: frames between intra packets.
  // `channels`: the channels coded under this controller (sets the gain).
  RateController(double target_bps, double sample_rate_hz, int frames_per_intra,
                 int channels, RateControllerTiming timing);

  int step_index() const { return index_; }
  // The rate loop's own index, which the guard and the rescue bend for
  // the rest of a second (step_index()).
  double loop_index() const { return index_f_; }
  // The bit models at step_index(): bits per predicted frame and per intra
  // packet (negative before the first).
  double inter_bits() const { return inter_long_; }
  double intra_bits() const { return intra_bits_; }
  double target_bps() const { return target_bps_; }

  // The channels under this controller whose input moved in the last second
  // (at least 1), for the gain's bits per channel-sample: a still channel
  // spends nothing at any quantizer. Counting the still channels of a hand
  // that barely moves (a per-group target) made the model assume the hand's
  // bits double every 6 index units finer; the model inflated itself each
  // time the index moved finer and held the hand at a coarse quantizer far
  // under its target. Used for per-group targets only: for the stream
  // target it measured worse at 45 dB (codec_rd --quick low-delay / P at
  // 30 Hz 1.291 -> 1.314).
  void SetGainChannels(int channels) { gain_channels_ = std::max(channels, 1); }

  // Per-group targets in low-delay mode: when the index moves, the model of
  // predicted packets is rescaled by Scale^e instead of by Scale, e the
  // fraction of them that carried bits over the last second, at least
  // kSparseRescaleFloor. A hand that barely moves spends its bits on intra
  // packets at every quantizer; its predicted packets sent nothing, yet
  // each index unit finer grew their model by up to 2^(1/6), so the loop saw
  // the hand over budget and held it coarse: cmu-daz_13_14 at 30 Hz, left
  // hand at 200 / 300 / 400 bit/s, 13 / 25 / 34 % under (live), now +1.1 /
  // -1.8 / -2.3 %. Without the floor (e = the fraction) the index ran so fine
  // at 120 Hz that a burst of a few bits set the second's guard off: the
  // right hand at 150 / 300 bit/s 9 % under (+1.9 / +0.4 % before, +1.6 /
  // +2.2 % with the floor of 0.25; 0.1 and 0.5 left one of these 7 to 11 %
  // off). Moving groups at 300 bit/s (five clips, 30 Hz and native): 25 ->
  // 12 seconds outside 25 %, every mean within 5 % both ways. The stream's
  // controller keeps the full rescale: a whole skeleton is not that still,
  // and at 500 to 1000 bit/s the fraction measured worse there
  // (rate_control_loss.py 1.482 -> 1.496, one target reported out of reach
  // that was not).
  void SetSparseRescale(bool on) { sparse_rescale_ = on; }
  static constexpr double kSparseRescaleFloor = 0.25;

  // The stream ends after frame `end_frame` - 1 (a file: its length is known
  // before the first packet; a live stream never calls this; <= 0: unknown).
  // The last calendar second is then budgeted for the frames it has, and in
  // the last drain_s a second guard holds the rest of the stream so that its
  // mean after the first second ends within kEndBand of the target (the
  // second's guard still has the last word, except in a last, partial
  // second: that is not a whole second, the promise does not cover it, and
  // there the end guard alone holds the index, without the rescue towards
  // coarser steps, and the cap is the mean's, kEndCapBand over the target
  // (CapBits)). Without the end guard a clip of a
  // few seconds missed its mean by up to 10 %: the intra packet that opens
  // its last, partial second is a third to half of that part's bits at low
  // rates. Guarding that part like a whole second, its intra packet alone
  // could fill the part's budget and the part's last frames went at the
  // coarsest step: the Bandai Namco respond clip cut to its last 2.1 s at
  // 3000 / 6000 / 12000 bit/s ended 8.0 / 8.9 / 5.3 % under (now 4.7 / 2.9
  // / 1.8 %). The guards are reasoned for one packet per frame (low
  // delay): block mode picks each block's index by trials (the guards only
  // move the loop's index it starts from in the first second), and told
  // the end, its bucket drains into the frames left (drain_to_end).
  void SetEndFrame(int64_t end_frame);
  static constexpr double kEndBand = 0.03;
  // The cap of a last, partial second: the mean after the first second at
  // most this much over the target. Without it (no cap there) the bundled
  // clip cut to 2.8 s at 24 Hz and 175 bit/s ended 9.7 % over, near the
  // coarsest quantizer's reach; on 54 variants of the development clips
  // (bench/clip_variants.py) 0.03 / 0.045 / 0.049 gave rate_control_loss.py
  // ratios of 1.325 / 1.312 / 1.310 and 16 / 15 / 15 means outside 5 %.
  static constexpr double kEndCapBand = 0.045;
  // The frame after the last of calendar second `second`: the first of the
  // next, or the end of the stream if that comes first (and has not been
  // passed: frames past a known end are budgeted as a live stream's).
  int64_t EndOfSecond(int64_t second) const;
  // Whether calendar second `second` ends at the known end of the stream
  // before it is whole.
  bool IsLastPartialSecond(int64_t second) const;

  // Whether the current calendar second is on course to spend `fraction`
  // of its budget: the bits spent in it plus what its other frames would
  // spend at the current index at least that. True where there is no
  // second to guard (the first, or before a packet of the second).
  bool OnCourse(double fraction) const;

  // Accounts for one packet of `bits` covering `frames` frames. `still`:
  // the packet's input frames equal the frame before on every channel this
  // controller codes (a held pose, a paused or frozen source). Such a
  // packet says little of the rate curve of the motion: a predicted packet
  // of it spends nothing at the index the pose was coded at (a finer one
  // only refines the pose, once). Its bits count (the budget, the second,
  // the mean), but a still predicted packet moves neither the bit model nor
  // the index, and the out-of-reach windows skip it; a still intra packet
  // teaches the intra model and, if it spends more than the bits wanted for
  // the frames up to the next intra packet, moves the loop's index coarser
  // with the weight of the still stretch so far (it is the stretch's whole
  // rate), never finer. Without this the loop
  // took the empty packets of a held pose for a rate curve that spends
  // nothing and ran its index to the finest quantizer: cmu_01_01 (120 Hz)
  // with its first frame held 3 s, at 1500 bit/s, then spent a predicted
  // packet of 3080 bits at index 0 where the motion starts, jumped to the
  // coarsest, and its rescaled models (2^38 apart) held it there: 1722
  // bit/s after the first second, 11 of 23 seconds over 25 %, and a false
  // report of the coarsest quantizer's reach.
  void Update(int64_t bits, int frames, bool intra, bool still = false);

  // The stream's first frame is its reference pose (EncoderConfig::
  // reference_pose), so the first intra packet codes almost nothing but
  // the block or frame's motion: the model counts it as a predicted packet
  // and learns the cost of intra packets from the second on. (Learned from
  // the first, the model took the next intra packet for a fifth of its
  // cost: the bundled clip cut to 2.1 s at 30 Hz and 3000 bit/s ended 5.2 %
  // over the target after its first second.)
  void SetFirstIntraIsReference() { first_intra_is_reference_ = true; }

  // The bits per frame the controller wants spent now (the target corrected
  // by the bucket), for encoders that can try several indices on a packet.
  double wanted_bits_per_frame() const { return wanted_bits_per_frame_; }
  // Overrides the index (after such a trial); Update() continues from it.
  void SetIndex(int index);
  // Block mode, the last block of a calendar second after the first: the
  // bits it may spend so that its second ends within kLastBlockBand of the
  // target plus whatever the bits over or under budget so far need (the
  // bucket paid back whole), and within the guard band (18 %) anyway. The
  // encoder keeps the index of the block before when that lands inside: the
  // quality for the bits is best at a constant quantizer, and a block search
  // aiming every block at its own share of the rate moved the index between
  // the halves of a second by 8 units and more (bench/codec_oracle: one
  // index per second spending the same bits would have needed 1.09x the
  // constant-quality rate, the encoder needed 1.23x). `frames`: the block's.
  BitsWindow LastBlockWindow(int64_t first_frame, int frames) const;
  static constexpr double kLastBlockBand = 0.10;
  // Block mode, the other blocks after the first second: they keep the
  // index of the block before while they spend the bits wanted
  // (wanted_bits_per_frame() x their frames) within this fraction. (A
  // symmetric band: the search it replaced accepted 95 to 110 %, and
  // five-sample-rate means drifted over. Measured while the first second
  // still used that search, rate_control_loss.py block at five rates: 3, 5,
  // 7 and 10 % gave 1.222, 1.216, 1.209, 1.203 with 0, 0, 7 and 10 of 225
  // means outside 5 %.)
  static constexpr double kBlockShareBand = 0.05;

  // The bits the packet starting at `frame` may spend without taking its
  // calendar second over the cap (+23 %, inside the promised 25 %), counting
  // what the second has spent; infinity in the first second, which holds no
  // promise. In a last, partial second (no promise of its own) the bits that
  // take the stream's mean after the first second kEndCapBand over the
  // target.
  double CapBits(int64_t frame) const;
  // The next packet is coded at `index` instead of step_index() (a packet
  // that would have broken the cap): Update() accounts its bits there and
  // the index returns from there at its speed limit. The rate loop's own
  // index is left alone.
  void CodeNextAt(int index);

  // Out of reach: packets coded at (or, as the guard nudges, within 4 units
  // of) the coarsest quantizer on average over 2 s still spent over 5 %
  // more than the target, or at the finest over 5 % less (float32 input
  // has only so many bits: the bundled clips at 30 Hz need under 50 kbit/s
  // at the finest quantizer). The last such window decides; EndOfStream
  // confirms it against the mean.
  // kHeldStill: the mean after the first second ended over 5 % under the
  // target, with no other report, on input that held still after its
  // first second (Update's `still`) for long enough that, had the held
  // frames spent the target, the mean would have landed: those frames
  // cannot spend it.
  enum class Reach { kWithin, kBelowCoarsest, kAboveFinest, kHeldStill };
  Reach reach() const { return reach_; }
  // The stream has ended: the last window, if it is shorter than 1 s (a
  // window is judged from 1 s on) but at least kLastReachWindowS long, is
  // judged now (a clip under 2 s had no window judged: the bundled
  // cmu-daz_16_36, 1.6 s, at 30 Hz and 64 kbit/s spent 45.6 kbit/s after
  // its first second at the finest quantizer without a report). Then a
  // report is withdrawn if the promise was kept after all (the mean after
  // the first second within 5 % of the target, every whole second after the
  // first two within 25 %): a last window opens with an intra packet, a
  // third to half of its budget at low rates (the Bandai Namco respond clip,
  // 3.5 s, at 24 Hz and 500 bit/s was reported below the coarsest quantizer
  // with its mean 1 % under), and near the coarsest quantizer's reach a 2 s
  // window can spend over 5 % too much while the promise holds (the bundled
  // clip cut to 2.8 to 7.9 s at 24, 25 and 30 Hz and 175 to 275 bit/s: 44
  // reports with the mean within 5 %). Conversely, with no report, a mean
  // after the first second over 5 % off the target while a window of at
  // least kLastReachWindowS sat at the edge (mean index within 4 units of
  // it) is out of reach: each window of a short clip can open with an intra
  // packet that lifts its bits over 95 % of the target (the bundled clip at
  // 10 Hz cut to 2.9 s, 6 % over the finest quantizer's mean: 12 % under,
  // and nothing said).
  void EndOfStream();
  static constexpr double kLastReachWindowS = 0.5;
  bool out_of_reach() const { return reach_ != Reach::kWithin; }
  // What the window that found the edge of the range (kBelowCoarsest,
  // kAboveFinest) spent there, in bit/s, and its length in seconds: a
  // report stands when a second ended outside 25 %, so the mean alone can
  // fall on the other side of the target (iclone-cmu_005_02 at 60 Hz and
  // 500 bit/s, live: 2 s at the coarsest quantizer spent 560 bit/s, one
  // second ended 33 % under, the mean 491 bit/s).
  double edge_bps() const { return edge_bps_; }
  double edge_window_s() const { return edge_window_s_; }
  // The rate spent so far, in bit/s: after the first second once there is
  // one (what the promise covers; the first second finds the operating
  // point, and counting it, a report of the finest quantizer's reach said
  // 13148 bit/s where that quantizer spends 15865 after the first second),
  // else from the start.
  double measured_bps() const;
  // Seconds of still input after the first second (Update's `still`).
  double still_seconds() const {
    return static_cast<double>(still_frames_after_first_) / sample_rate_hz_;
  }

 private:
  // The rest of the current calendar second, if there is one to guard.
  struct SecondRest {
    int64_t frames;  // frames left in it
    int64_t intras;  // intra packets due among them
    double budget;   // bits of the whole second at the target
  };
  bool RestOfSecond(SecondRest* rest) const;
  // The calendar second of `frame`; a second's bits at the target; the bits
  // spent in it so far (0 unless it is the current one).
  int64_t SecondOf(int64_t frame) const;
  double SecondBudget(int64_t second) const;
  double SpentIn(int64_t second) const;
  // Bits of the rest at a constant index, and with the index moving from
  // index_ by `per_packet` units each packet (its speed limit).
  double RestBits(const SecondRest& rest, double index) const;
  double RampedRestBits(const SecondRest& rest, double per_packet) const;
  // The index at which the rest spends `bits` (bisection; RestBits falls
  // with the index).
  double IndexForRestBits(const SecondRest& rest, double bits) const;
  // `index` unless `rest` would spend outside [low, high] bits at it, then
  // the index spending the nearer edge (the coarsest if high <= 0).
  double IndexWithin(const SecondRest& rest, double index, double low,
                     double high) const;
  // The index for the rest of the second: `index` unless that would end the
  // second outside the guard band, then the index ending it on the edge
  // (not in a last, partial second).
  double GuardIndex(double index) const;
  // Within drain_s of a known end: the same for the rest of the stream and
  // its mean after the first second, within kEndBand of the target.
  double EndGuardIndex(double index) const;
  // With a known end: the bits from `frame` (the next packet's) to the end
  // that land the mean after the first second on the target, and the
  // target's bits over that whole part.
  double MeanLandingBits(int64_t frame) const;
  double CountedBudget() const;
  // `index` (already within the speed limit) unless even moving at the
  // limit from here the second would end beyond the rescue band: then the
  // index that ends it on that edge, however far (in a last, partial
  // second only the lower edge: jumping finer still brings a short clip to
  // the finest quantizer in time to judge its reach).
  double RescueIndex(double index) const;
  // Update's parts: the bits' accounting (the budget, the second, the
  // mean); the bits wanted per frame from the bucket; the rest of a still
  // packet's update (`intra_model`: it teaches the intra model; `warming_up`:
  // it started in the first second); the out-of-reach windows.
  void Account(int64_t bits, int frames, bool intra);
  double UpdateWanted(bool warming_up);
  void UpdateStill(int64_t bits, int frames, bool intra_model, bool warming_up);
  void UpdateReach(int64_t bits, double seconds, int coded_at);
  // Moves index_ to `index`, rescaling the bit models to it.
  void Rescale(int index);
  double IntraGain() const;
  // Intra packets due among frames [total_frames_, end).
  int64_t IntrasDueBefore(int64_t end) const;

  RateControllerTiming timing_;
  double target_bps_;
  double sample_rate_hz_;
  int frames_per_intra_;
  int channels_;
  int gain_channels_;  // SetGainChannels; channels_ until then
  double wanted_bits_per_frame_;
  double index_f_;
  int index_;

  double bucket_bits_ = 0;  // spent minus budget so far
  int64_t end_frame_ = -1;  // the stream's length, if known
  int64_t second_ = -1;     // calendar second of the last packet
  double second_bits_ = 0;  // bits spent in it so far
  // This second's predicted packets: their bits, and what the model
  // expected of them at the index each was coded at.
  double second_inter_bits_ = 0;
  double second_inter_model_ = 0;
  double rest_inter_scale_ = 1;  // RestBits: predicted packets' model scale
  int64_t last_intra_frame_ = -1;
  double occupancy_ = 1;  // fraction of predicted packets with bits, over 1 s
  bool sparse_rescale_ = false;
  double inter_long_ = -1;   // bits per predicted frame at index_
  double inter_gain_ = 6.0;  // index units per halving of inter_long_
  bool first_intra_is_reference_ = false;
  double intra_bits_ = -1;
  int64_t total_bits_ = 0;
  int64_t bits_after_first_ = 0;  // of packets starting after the first 1 s
  int64_t frames_after_first_ = 0;
  int seconds_outside_ = 0;  // ended, from second 2 on, outside 25 %
  // Seconds of still packets since the last packet that was not still (or
  // the last still intra packet that moved the loop), and the still frames
  // after the first second.
  double still_s_ = 0;
  int64_t still_frames_after_first_ = 0;
  int64_t total_frames_ = 0;
  // The 2 s windows (after the first second) of the out-of-reach test:
  // seconds, bits, and the sum of index x seconds. Two, the second opening
  // 1 s after the first, so that some window starts at every whole second
  // and a clip's last second is judged: the index walking to the finest
  // quantizer at the start of a window kept its mean above 4 units, and a
  // hand that barely moves ended 60 to 70 % under a target of 2000 bit/s
  // on a clip of 3.2 s without a report.
  struct ReachWindow {
    double s = 0;  // negative: opens in -s seconds
    double bits = 0;
    double index_s = 0;
  };
  std::array<ReachWindow, 2> windows_ = {ReachWindow{}, ReachWindow{-1.0}};
  // Out of reach if window w (so far, w.s > 0) sat at the edge of the range
  // and `bps` (its own rate, or at the end the mean after the first second)
  // missed the target by over 5 %.
  void JudgeReach(const ReachWindow& w, double bps);
  Reach reach_ = Reach::kWithin;
  double edge_bps_ = 0;       // JudgeReach: the deciding window's rate
  double edge_window_s_ = 0;  // and its length
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_RATE_CONTROLLER_H_
