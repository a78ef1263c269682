// Angle arithmetic in degrees. Every subtraction of two angles in mocast goes
// through WrappedDifference, so that 359 and 1 degree are 2 degrees apart.
#ifndef MOCAST_MOTION_ANGLE_H_
#define MOCAST_MOTION_ANGLE_H_

namespace mocast::motion {

// Returns a - b reduced modulo 360 into [-180, 180). Exact for inputs whose
// difference is representable; a difference of exactly +180 maps to -180.
// NaN in gives NaN out.
double WrappedDifference(double a, double b);

// Returns `angle` reduced modulo 360 into [-180, 180).
double WrapAngle(double angle);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_ANGLE_H_
