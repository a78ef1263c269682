// Angle arithmetic in degrees. Every subtraction of two angles in mocast goes
// through WrappedDifference, so that 359 and 1 degree are 2 degrees apart.
#ifndef MOCAST_MOTION_ANGLE_H_
#define MOCAST_MOTION_ANGLE_H_

namespace mocast::motion {

// WrapAngle's reduction of an angle outside [-180, 180).
double WrapAngleOutOfRange(double angle);

// Returns `angle` reduced modulo 360 into [-180, 180). (Inline: the codec
// calls it per channel and frame, and most angles are in range already.)
inline double WrapAngle(double angle) {
  // Already in range: exact (the shift in WrapAngleOutOfRange would round
  // tiny values).
  if (angle >= -180.0 && angle < 180.0) return angle;
  return WrapAngleOutOfRange(angle);
}

// Returns a - b reduced modulo 360 into [-180, 180). Exact for inputs whose
// difference is representable; a difference of exactly +180 maps to -180.
// NaN in gives NaN out.
inline double WrappedDifference(double a, double b) { return WrapAngle(a - b); }

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_ANGLE_H_
