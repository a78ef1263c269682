// `mocast info`: a summary of a clip (joints, channels, groups, rate, length,
// channels that never move), as text.
#ifndef MOCAST_CLIENT_INFO_H_
#define MOCAST_CLIENT_INFO_H_

#include <string>

#include "motion/clip.h"

namespace mocast::client {

// Channels that never move: still over the clip (motion::IsStill of their
// range, below motion::kStillRange), all of them for a clip without frames.
int CountStaticChannels(const motion::Clip& clip);

// The text `mocast info` prints for `clip` read from `source`.
std::string FormatClipInfo(const motion::Clip& clip, const std::string& source);

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_INFO_H_
