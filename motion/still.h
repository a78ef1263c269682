// Still channels: the one definition of "this channel does not move", used
// wherever a channel's motion matters (mocast info, analyze and compare, the
// live QualityMeter, the server's stats and metrics, the codec's per-group
// rate control).
//
// A channel is still when the range (max - min) of its values over the
// signal considered (a clip; live: the stream since it began) is below
// kStillRange, in degrees for rotations and skeleton units for positions.
// Exporters leave rounding noise on channels that do not move (the bundled
// cmu-daz_16_36.bvh: 43 channels of 5e-13 to 1e-6 degrees); such a range is
// no motion, and PSNR and VPSNR (MSE / R^2) would divide an error of nothing
// by a range of nothing. 1e-4 sits far below what any capture resolves (its
// noise is hundredths of a degree, tenths of a millimetre) and far above
// float rounding (1.5e-5 degrees at 180 in float32, 1e-13 in double). A
// still channel's R is taken as 0: its PMSE, PSNR, VPMSE and VPSNR are not
// defined and it is left out of every pooling; its errors are reported.
//
// Header-only and dependency-free, so that both metrics and codec use it.
#ifndef MOCAST_MOTION_STILL_H_
#define MOCAST_MOTION_STILL_H_

namespace mocast::motion {

// Ranges below this are still (degrees or skeleton units).
inline constexpr double kStillRange = 1e-4;

// Whether a channel whose values span `range` (max - min) is still. A range
// that is not a number counts as still (there is no R to divide by).
constexpr bool IsStill(double range) { return !(range >= kStillRange); }

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_STILL_H_
