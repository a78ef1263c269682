#include "codec/stream_header.h"

#include <bit>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "motion/status_macros.h"

namespace mocast::codec {

namespace {

constexpr uint8_t kMagic[4] = {'M', 'C', 'S', 'H'};

template <typename Buffer>
void PutDouble(Buffer* out, double v) {
  PutFixed64(out, std::bit_cast<uint64_t>(v));
}

absl::StatusOr<double> ReadDouble(ByteReader& in) {
  ASSIGN_OR_RETURN(uint64_t bits, in.ReadFixed64());
  const double v = std::bit_cast<double>(bits);
  if (!std::isfinite(v)) return absl::DataLossError("non-finite number");
  return v;
}

template <typename Buffer>
void PutString(Buffer* out, absl::string_view s) {
  PutVarint64(out, s.size());
  for (char c : s) PutFixed8(out, static_cast<uint8_t>(c));
}

}  // namespace

std::string SerializeStreamHeader(const StreamHeader& header) {
  std::string out;
  for (uint8_t b : kMagic) PutFixed8(&out, b);
  PutFixed8(&out, kBitstreamMajorVersion);
  PutFixed8(&out, kBitstreamMinorVersion);
  PutFixed8(&out, static_cast<uint8_t>(header.mode));
  PutFixed8(&out, header.groups);
  PutVarint64(&out, static_cast<uint64_t>(header.block_frames));
  PutDouble(&out, header.sample_rate_hz);
  const motion::Skeleton& s = header.skeleton;
  PutVarint64(&out, static_cast<uint64_t>(s.num_joints()));
  for (int j = 0; j < s.num_joints(); ++j) {
    const motion::Joint& joint = s.joint(j);
    PutString(&out, joint.name);
    PutVarint64(&out, static_cast<uint64_t>(joint.parent + 1));
    for (int i = 0; i < 3; ++i) PutDouble(&out, joint.offset[i]);
    PutFixed8(&out, static_cast<uint8_t>(joint.channels.size()));
    for (motion::ChannelType t : joint.channels) {
      PutFixed8(&out, static_cast<uint8_t>(t));
    }
    // Group as the skeleton resolved it (explicit or inferred), so a decoder
    // never depends on the inference rules of its version.
    PutFixed8(&out, static_cast<uint8_t>(s.joint_group(j)));
    PutFixed8(&out, joint.end_site ? 1 : 0);
    if (joint.end_site) {
      for (int i = 0; i < 3; ++i) PutDouble(&out, (*joint.end_site)[i]);
    }
  }
  PutFixed8(&out, header.reference_pose.empty() ? 0 : 1);
  for (double v : header.reference_pose) {
    PutFixed32(&out, std::bit_cast<uint32_t>(static_cast<float>(v)));
  }
  return out;
}

absl::StatusOr<StreamHeader> ParseStreamHeader(
    absl::Span<const uint8_t> bytes) {
  ByteReader in(bytes);
  for (uint8_t b : kMagic) {
    ASSIGN_OR_RETURN(uint8_t got, in.ReadFixed8());
    if (got != b) {
      return absl::InvalidArgumentError("not a mocast stream header (magic)");
    }
  }
  ASSIGN_OR_RETURN(uint8_t major, in.ReadFixed8());
  ASSIGN_OR_RETURN(uint8_t minor, in.ReadFixed8());
  (void)minor;
  if (major != kBitstreamMajorVersion) {
    return absl::InvalidArgumentError(absl::StrCat(
        "bitstream major version ", major, " is not supported (",
        "this decoder reads version ", kBitstreamMajorVersion, ")"));
  }
  StreamHeader h;
  ASSIGN_OR_RETURN(uint8_t mode, in.ReadFixed8());
  if (mode > static_cast<uint8_t>(CodecMode::kLossless)) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown codec mode ", mode));
  }
  h.mode = static_cast<CodecMode>(mode);
  ASSIGN_OR_RETURN(h.groups, in.ReadFixed8());
  ASSIGN_OR_RETURN(uint64_t block_frames, in.ReadVarint64());
  if (block_frames < 1 || block_frames > 1 << 16 ||
      (h.mode != CodecMode::kBlock && block_frames != 1)) {
    return absl::DataLossError(absl::StrCat("bad block length ", block_frames));
  }
  h.block_frames = static_cast<int>(block_frames);
  ASSIGN_OR_RETURN(h.sample_rate_hz, ReadDouble(in));
  if (h.sample_rate_hz <= 0) {
    return absl::DataLossError("sample rate is not positive");
  }
  ASSIGN_OR_RETURN(uint64_t num_joints, in.ReadVarint64());
  if (num_joints == 0 || num_joints > motion::kMaxJoints) {
    return absl::DataLossError(absl::StrCat("bad joint count ", num_joints));
  }
  std::vector<motion::Joint> joints(num_joints);
  for (motion::Joint& joint : joints) {
    ASSIGN_OR_RETURN(uint64_t name_size, in.ReadVarint64());
    if (name_size > 4096) return absl::DataLossError("joint name too long");
    ASSIGN_OR_RETURN(absl::Span<const uint8_t> name, in.ReadBytes(name_size));
    joint.name.assign(name.begin(), name.end());
    ASSIGN_OR_RETURN(uint64_t parent, in.ReadVarint64());
    if (parent > num_joints) return absl::DataLossError("bad parent index");
    joint.parent = static_cast<int>(parent) - 1;
    for (int i = 0; i < 3; ++i) {
      ASSIGN_OR_RETURN(joint.offset[i], ReadDouble(in));
    }
    ASSIGN_OR_RETURN(uint8_t channels, in.ReadFixed8());
    if (channels > motion::kMaxChannelsPerJoint) {
      return absl::DataLossError("too many channels on a joint");
    }
    for (int c = 0; c < channels; ++c) {
      ASSIGN_OR_RETURN(uint8_t type, in.ReadFixed8());
      if (type > 5) return absl::DataLossError("unknown channel type");
      joint.channels.push_back(static_cast<motion::ChannelType>(type));
    }
    ASSIGN_OR_RETURN(uint8_t group, in.ReadFixed8());
    if (group >= motion::kNumJointGroups) {
      return absl::DataLossError("unknown joint group");
    }
    joint.group = static_cast<motion::JointGroup>(group);
    ASSIGN_OR_RETURN(uint8_t has_end, in.ReadFixed8());
    if (has_end > 1) return absl::DataLossError("bad end-site flag");
    if (has_end) {
      Eigen::Vector3d site;
      for (int i = 0; i < 3; ++i) {
        ASSIGN_OR_RETURN(site[i], ReadDouble(in));
      }
      joint.end_site = site;
    }
  }
  absl::StatusOr<motion::Skeleton> skeleton =
      motion::Skeleton::Create(std::move(joints));
  if (!skeleton.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("stream header: ", skeleton.status().message()));
  }
  h.skeleton = *std::move(skeleton);
  ASSIGN_OR_RETURN(uint8_t has_reference, in.ReadFixed8());
  if (has_reference > 1) return absl::DataLossError("bad reference-pose flag");
  if (has_reference == 1) {
    h.reference_pose.resize(h.skeleton.num_channels());
    for (double& v : h.reference_pose) {
      ASSIGN_OR_RETURN(uint32_t bits, in.ReadFixed32());
      v = std::bit_cast<float>(bits);
      if (!std::isfinite(v)) {
        return absl::DataLossError("non-finite reference pose value");
      }
    }
  }
  return h;
}

}  // namespace mocast::codec
