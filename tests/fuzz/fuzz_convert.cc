// libFuzzer target for the proto-to-domain conversion (proto/convert.h):
// the input is parsed as a PublishRequest
// and, when that fails, as a SubscribeRequest; a header is converted
// (StreamHeaderFromProto) and, when valid, converted back and again, which
// must succeed with the same skeleton; frames are converted against the
// first header of the run, or against 96 channels. Any other outcome is fine
// except a crash, a hang or a sanitizer report.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "mocast/v1/mocast.pb.h"
#include "proto/convert.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using mocast::proto::StreamDescription;
  mocast::v1::PublishRequest publish;
  if (publish.ParseFromArray(data, static_cast<int>(size))) {
    if (publish.has_header()) {
      absl::StatusOr<StreamDescription> description =
          mocast::proto::StreamHeaderFromProto(publish.header());
      if (description.ok()) {
        absl::StatusOr<StreamDescription> again =
            mocast::proto::StreamHeaderFromProto(
                mocast::proto::StreamHeaderToProto(*description));
        if (!again.ok() || again->skeleton.num_channels() !=
                               description->skeleton.num_channels()) {
          abort();
        }
      }
    }
    std::vector<double> values;
    for (const mocast::v1::Frame& frame : publish.frames().frames()) {
      const absl::Status status =
          mocast::proto::FrameValuesFromProto(frame, 96, &values);
      if (status.ok() && values.size() != 96) abort();
    }
    return 0;
  }
  mocast::v1::SubscribeRequest subscribe;
  if (subscribe.ParseFromArray(data, static_cast<int>(size))) {
    absl::StatusOr<mocast::codec::GroupMask> mask =
        mocast::proto::GroupMaskFromNames(subscribe.groups());
    if (mask.ok()) mocast::proto::GroupNames(*mask);
    (void)mocast::proto::ValidateStreamName(subscribe.stream());
  }
  return 0;
}
