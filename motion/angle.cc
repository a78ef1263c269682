#include "motion/angle.h"

#include <cmath>

namespace mocast::motion {

double WrapAngleOutOfRange(double angle) {
  // fmod keeps the sign of the dividend, so shift into [0, 360) first.
  double r = std::fmod(angle + 180.0, 360.0);
  if (r < 0.0) r += 360.0;
  // fmod of a tiny negative value plus 360 can round to exactly 360.
  if (r >= 360.0) r -= 360.0;
  return r - 180.0;
}

}  // namespace mocast::motion
