// RateController: picks the quantizer index, packet by packet, so that the
// bits spent track a target rate. Encoder-only.
//
// Model: the coder spends `inter` bits per predicted frame (an average over
// the last ~0.3 s) and `intra` bits per intra packet (averaged over intra
// packets); at the current index the expected rate is their mix at the
// configured intra interval. The controller moves a fractional index by the
// log2 ratio of the expected rate to the rate wanted now, which is the
// target corrected by the bits over or under budget so far (a bucket that
// drains over about two seconds, emptied once after the first second).
// Steps of one index change the quantizer by
// 2^(1/8), about 9 %.
//
// Not thread-safe.
#ifndef MOCAST_CODEC_RATE_CONTROLLER_H_
#define MOCAST_CODEC_RATE_CONTROLLER_H_

#include <cstdint>

namespace mocast::codec {

class RateController {
 public:
  // `frames_per_intra`: frames between intra packets.
  // `channels`: the channels coded under this controller (sets the gain:
  // at b bits per channel-sample one index step changes the rate by about
  // 1/(8 b) of an octave).
  RateController(double target_bps, double sample_rate_hz, int frames_per_intra,
                 int channels);

  int step_index() const { return index_; }
  double target_bps() const { return target_bps_; }

  // Accounts for one packet of `bits` covering `frames` frames.
  void Update(int64_t bits, int frames, bool intra);

  // The bits per frame the controller wants spent now (the target corrected
  // by the bucket), for encoders that can try several indices on a packet.
  double wanted_bits_per_frame() const { return wanted_bits_per_frame_; }
  // Overrides the index (after such a trial); Update() continues from it.
  void SetIndex(int index);

  // True when the coarsest quantizer still spends more than the target
  // (by over 5 %) over the last seconds: the target is out of reach.
  bool out_of_reach() const { return out_of_reach_; }
  // The rate spent so far, in bit/s.
  double measured_bps() const;

 private:
  double target_bps_;
  double sample_rate_hz_;
  int frames_per_intra_;
  int channels_;
  double wanted_bits_per_frame_;
  double index_f_;
  int index_;
  double bucket_bits_ = 0;  // spent minus budget so far
  double inter_bits_per_frame_ = -1;
  double intra_bits_ = -1;
  int64_t total_bits_ = 0;
  int64_t total_frames_ = 0;
  double saturated_s_ = 0;
  bool out_of_reach_ = false;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_RATE_CONTROLLER_H_
