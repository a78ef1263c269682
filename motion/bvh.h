// BVH (Biovision Hierarchy) reading and writing.
//
// The reader takes what real files contain: LF, CRLF and mixed line endings,
// tabs, any channel order, "End Site", a T-pose first frame (kept as a
// frame). It rejects, naming the file and line: a missing HIERARCHY or
// MOTION section, a malformed hierarchy, a "Frames:" count that disagrees
// with the motion lines present, a line with too few or too many values, a
// value that is not a finite number, a frame time that is not positive; and
// every skeleton error of Skeleton::Create.
#ifndef MOCAST_MOTION_BVH_H_
#define MOCAST_MOTION_BVH_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "motion/clip.h"

namespace mocast::motion {

// Parses BVH text. `filename` only labels error messages.
absl::StatusOr<Clip> ParseBvh(absl::string_view text,
                              absl::string_view filename);

// Reads and parses a file; NotFound if it cannot be opened.
absl::StatusOr<Clip> ReadBvhFile(const std::string& path);

// Formats a clip as BVH. Values are written in the shortest form that reads
// back to the same double, so write then read is exact.
std::string FormatBvh(const Clip& clip);

absl::Status WriteBvhFile(const Clip& clip, const std::string& path);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_BVH_H_
