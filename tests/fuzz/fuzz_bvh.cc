// libFuzzer target for the BVH reader: the input as BVH text (.ci/run seeds
// the corpus with tests/data/*.bvh). A clip that parses must have a frame
// matrix of its skeleton's width, and must read back the same after
// FormatBvh (the writer's round trip). Any other outcome is fine except a
// crash, a hang or a sanitizer report.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "absl/strings/string_view.h"
#include "motion/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  absl::StatusOr<mocast::motion::Clip> clip =
      mocast::motion::ParseBvh(text, "fuzz.bvh");
  if (!clip.ok()) {
    if (clip.status().message().empty()) abort();  // errors say what is wrong
    return 0;
  }
  if (clip->frames.cols() != clip->skeleton.num_channels()) abort();
  absl::StatusOr<mocast::motion::Clip> again =
      mocast::motion::ParseBvh(mocast::motion::FormatBvh(*clip), "again.bvh");
  if (!again.ok() || again->frames.rows() != clip->frames.rows() ||
      again->frames.cols() != clip->frames.cols() ||
      again->frames != clip->frames ||
      again->skeleton.num_joints() != clip->skeleton.num_joints()) {
    abort();
  }
  return 0;
}
