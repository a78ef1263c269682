// Conversion between the wire API (mocast/v1/mocast.proto) and the domain
// types of the motion, codec and metrics libraries: the one place where
// proto messages meet them. Server and client validate what they receive
// here; every error is InvalidArgument with a message naming what is wrong
// (the joint, the channel, the frame).
//
// Plain functions, no state: safe to call from any thread.
#ifndef MOCAST_PROTO_CONVERT_H_
#define MOCAST_PROTO_CONVERT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "codec/codec_config.h"
#include "metrics/quality_meter.h"
#include "mocast/v1/mocast.pb.h"
#include "motion/skeleton.h"

namespace mocast::proto {

// Limits of StreamHeader (mocast.proto).
inline constexpr int kMaxStreamNameLength = 128;
inline constexpr double kMaxSampleRateHz = 2000.0;

// ---- Channels and skeletons ----

v1::Channel ChannelToProto(motion::ChannelType type);
// InvalidArgument for CHANNEL_UNSPECIFIED or a value outside the enum.
absl::StatusOr<motion::ChannelType> ChannelFromProto(int channel);

// Every joint with its channels, offset, end site and, when the joint has an
// explicit override, its group name (inferred groups are left empty: the
// receiver infers the same ones from the names).
v1::Skeleton SkeletonToProto(const motion::Skeleton& skeleton);

// Builds and validates (motion::Skeleton::Create). InvalidArgument naming the
// joint (index and name) for an offset or end site that is not 0 or 3
// values, an unknown or unspecified channel, an unknown group name, and
// every error of Skeleton::Create.
absl::StatusOr<motion::Skeleton> SkeletonFromProto(const v1::Skeleton& proto);

// ---- Stream header ----

// A validated StreamHeader.
struct StreamDescription {
  std::string name;
  motion::Skeleton skeleton;
  double sample_rate_hz = 0;
  // The publisher's ladder in bit/s, as given; empty: the server default.
  std::vector<double> tier_bitrates_bps;
  // What intra frames are coded relative to (codec::EncoderConfig::
  // reference_pose): empty, or one finite float32 value per channel.
  std::vector<double> reference_pose;
};

// InvalidArgument unless `name` has 1 to kMaxStreamNameLength characters,
// all printable ASCII (0x20 to 0x7e).
absl::Status ValidateStreamName(absl::string_view name);

// Validates the name, the skeleton (SkeletonFromProto), the sample rate (in
// (0, kMaxSampleRateHz]), the ladder (every rate finite and positive) and
// the reference pose (empty, or one finite value per channel).
// InvalidArgument naming the field otherwise.
absl::StatusOr<StreamDescription> StreamHeaderFromProto(
    const v1::StreamHeader& proto);

v1::StreamHeader StreamHeaderToProto(const StreamDescription& description);

// ---- Frames ----

// Fills `out` with the values (rounded to float), the sequence number and
// the capture time.
void FrameToProto(absl::Span<const double> values, uint64_t sequence,
                  int64_t capture_time_us, v1::Frame* out);

// The frame's values as doubles in *values (resized to the channel count).
// InvalidArgument naming the frame (its sequence number) when the value count
// is not `num_channels`, or naming the frame and the channel of the first
// value that is not finite.
absl::Status FrameValuesFromProto(const v1::Frame& frame, int num_channels,
                                  std::vector<double>* values);

// ---- Joint groups ----

// The mask of the named groups (names as motion::JointGroupName); an empty
// list means every group. InvalidArgument naming an unknown group.
absl::StatusOr<codec::GroupMask> GroupMaskFromNames(
    const google::protobuf::RepeatedPtrField<std::string>& names);

// The names of the groups in `mask`, in JointGroup order.
std::vector<std::string> GroupNames(codec::GroupMask mask);

// ---- Quality ----

// Fills `out` from a meter's measures of one group (or "all"): PSNR and
// VPSNR in dB, NaN while undefined (std::nullopt), +inf for an exact
// reconstruction.
void QualityToProto(absl::string_view group,
                    const metrics::WindowedQuality& quality,
                    v1::GroupQuality* out);

}  // namespace mocast::proto

#endif  // MOCAST_PROTO_CONVERT_H_
