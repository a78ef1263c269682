// The C API over StreamDecoder (codec/c_api.h). Every entry point catches
// every exception: none may cross into C.
#include "codec/c_api.h"

#include <algorithm>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "codec/codec_config.h"
#include "codec/packet.h"
#include "codec/stream_decoder.h"
#include "codec/stream_header.h"
#include "motion/clip.h"

#ifndef MOCAST_DECODER_VERSION
#define MOCAST_DECODER_VERSION "0.0.0"
#endif

struct mocast_decoder {
  std::unique_ptr<mocast::codec::StreamDecoder> decoder;
  // Sized for a full packet at creation, so that decoding one allocates
  // nothing.
  mocast::motion::FrameMatrix scratch;
  std::string last_error;
};

namespace {

using mocast::codec::StreamDecoder;

constexpr char kNullDecoder[] = "decoder is NULL";

mocast_status FromStatus(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return MOCAST_OK;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kUnimplemented:
      return MOCAST_INVALID_ARGUMENT;
    case absl::StatusCode::kDataLoss:
    case absl::StatusCode::kOutOfRange:  // bytes cut short (codec/byte_io.h)
      return MOCAST_DATA_LOSS;
    case absl::StatusCode::kFailedPrecondition:
      return MOCAST_NEED_INTRA;
    case absl::StatusCode::kResourceExhausted:
      return MOCAST_OUT_OF_MEMORY;
    default:
      return MOCAST_INTERNAL;
  }
}

void CopyMessage(const std::string& message, char* error, size_t error_size) {
  if (error == nullptr || error_size == 0) return;
  const size_t n = std::min(message.size(), error_size - 1);
  std::memcpy(error, message.data(), n);
  error[n] = '\0';
}

mocast_status Fail(mocast_decoder* d, mocast_status status,
                   const std::string& message) {
  try {
    d->last_error = message;
  } catch (...) {
    d->last_error.clear();  // out of memory for the message itself
  }
  return status;
}

// Runs `body` (which returns a mocast_status), turning exceptions into
// MOCAST_OUT_OF_MEMORY / MOCAST_INTERNAL with the decoder's message set.
template <typename Body>
mocast_status Guarded(mocast_decoder* d, Body body) {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return Fail(d, MOCAST_OUT_OF_MEMORY, "out of memory");
  } catch (const std::exception& e) {
    return Fail(d, MOCAST_INTERNAL, std::string("internal error: ") + e.what());
  } catch (...) {
    return Fail(d, MOCAST_INTERNAL, "internal error: unknown exception");
  }
}

template <typename T>
mocast_status Decode(mocast_decoder* d, const uint8_t* packet,
                     size_t packet_size, T* frames, size_t capacity,
                     int* num_frames) {
  if (d == nullptr) return MOCAST_INVALID_ARGUMENT;
  return Guarded(d, [&]() -> mocast_status {
    if (num_frames == nullptr) {
      return Fail(d, MOCAST_INVALID_ARGUMENT, "num_frames is NULL");
    }
    if (packet == nullptr && packet_size > 0) {
      return Fail(d, MOCAST_INVALID_ARGUMENT,
                  "packet is NULL but packet_size > 0");
    }
    if (frames == nullptr && capacity > 0) {
      return Fail(d, MOCAST_INVALID_ARGUMENT,
                  "frames is NULL but capacity > 0");
    }
    const absl::Span<const uint8_t> bytes(packet, packet_size);
    const mocast::codec::StreamHeader& header = d->decoder->header();
    // The frame count is checked before decoding, so that a too-small
    // buffer leaves the decoder's state as it was.
    absl::StatusOr<mocast::codec::PacketView> view =
        mocast::codec::ParsePacket(bytes);
    // A frame count the stream cannot have is left to Decode (DataLoss).
    const bool valid_count =
        view.ok() && (view->short_block_frames == 0 ||
                      (header.mode == mocast::codec::CodecMode::kBlock &&
                       view->short_block_frames <= header.block_frames));
    if (valid_count) {
      const int count = view->short_block_frames > 0 ? view->short_block_frames
                                                     : header.block_frames;
      const size_t needed = static_cast<size_t>(count) *
                            static_cast<size_t>(header.skeleton.num_channels());
      if (capacity < needed) {
        *num_frames = count;
        return Fail(d, MOCAST_BUFFER_TOO_SMALL,
                    "buffer holds " + std::to_string(capacity) +
                        " values; the packet has " + std::to_string(count) +
                        " frames of " +
                        std::to_string(header.skeleton.num_channels()) +
                        " channels");
      }
    }
    const absl::Status status = d->decoder->Decode(bytes, &d->scratch);
    if (!status.ok()) {
      return Fail(d, FromStatus(status), std::string(status.message()));
    }
    const Eigen::Index n = d->scratch.size();
    const double* values = d->scratch.data();
    for (Eigen::Index i = 0; i < n; ++i) frames[i] = static_cast<T>(values[i]);
    *num_frames = static_cast<int>(d->scratch.rows());
    d->last_error.clear();
    return MOCAST_OK;
  });
}

const mocast::motion::Skeleton* SkeletonOf(const mocast_decoder* d) {
  return d == nullptr ? nullptr : &d->decoder->header().skeleton;
}

bool ValidJoint(const mocast_decoder* d, int joint) {
  return d != nullptr && joint >= 0 && joint < SkeletonOf(d)->num_joints();
}

}  // namespace

extern "C" {

const char* mocast_decoder_version(void) { return MOCAST_DECODER_VERSION; }

const char* mocast_status_name(mocast_status status) {
  switch (status) {
    case MOCAST_OK:
      return "OK";
    case MOCAST_INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case MOCAST_DATA_LOSS:
      return "DATA_LOSS";
    case MOCAST_NEED_INTRA:
      return "NEED_INTRA";
    case MOCAST_BUFFER_TOO_SMALL:
      return "BUFFER_TOO_SMALL";
    case MOCAST_OUT_OF_MEMORY:
      return "OUT_OF_MEMORY";
    case MOCAST_INTERNAL:
      return "INTERNAL";
  }
  return "UNKNOWN";
}

mocast_status mocast_group_mask_from_names(const char* list, uint32_t* mask) {
  if (list == nullptr || mask == nullptr) return MOCAST_INVALID_ARGUMENT;
  try {
    std::string error;
    const std::optional<mocast::codec::GroupMask> groups =
        mocast::codec::ParseGroupList(list, &error);
    if (!groups) return MOCAST_INVALID_ARGUMENT;
    *mask = *groups;
    return MOCAST_OK;
  } catch (const std::bad_alloc&) {
    return MOCAST_OUT_OF_MEMORY;
  } catch (...) {
    return MOCAST_INTERNAL;
  }
}

mocast_status mocast_decoder_create(const uint8_t* header, size_t header_size,
                                    uint32_t groups, mocast_decoder** decoder,
                                    char* error, size_t error_size) {
  if (decoder == nullptr) {
    CopyMessage("decoder is NULL", error, error_size);
    return MOCAST_INVALID_ARGUMENT;
  }
  *decoder = nullptr;
  if (header == nullptr) {
    CopyMessage("header is NULL", error, error_size);
    return MOCAST_INVALID_ARGUMENT;
  }
  if (groups > MOCAST_ALL_GROUPS) {
    CopyMessage("groups has bits above the eight groups", error, error_size);
    return MOCAST_INVALID_ARGUMENT;
  }
  try {
    absl::StatusOr<mocast::codec::StreamHeader> parsed =
        mocast::codec::ParseStreamHeader(
            absl::Span<const uint8_t>(header, header_size));
    if (!parsed.ok()) {
      CopyMessage("stream header: " + std::string(parsed.status().message()),
                  error, error_size);
      return FromStatus(parsed.status());
    }
    absl::StatusOr<std::unique_ptr<StreamDecoder>> created =
        StreamDecoder::Create(*parsed,
                              static_cast<mocast::codec::GroupMask>(groups));
    if (!created.ok()) {
      CopyMessage(std::string(created.status().message()), error, error_size);
      return FromStatus(created.status());
    }
    auto d = std::make_unique<mocast_decoder>();
    d->decoder = *std::move(created);
    const mocast::codec::StreamHeader& h = d->decoder->header();
    d->scratch.setZero(h.block_frames, h.skeleton.num_channels());
    d->last_error.reserve(256);
    *decoder = d.release();
    return MOCAST_OK;
  } catch (const std::bad_alloc&) {
    CopyMessage("out of memory", error, error_size);
    return MOCAST_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    CopyMessage(std::string("internal error: ") + e.what(), error, error_size);
    return MOCAST_INTERNAL;
  } catch (...) {
    CopyMessage("internal error: unknown exception", error, error_size);
    return MOCAST_INTERNAL;
  }
}

void mocast_decoder_destroy(mocast_decoder* decoder) { delete decoder; }

const char* mocast_last_error(const mocast_decoder* decoder) {
  return decoder == nullptr ? kNullDecoder : decoder->last_error.c_str();
}

mocast_status mocast_decoder_decode(mocast_decoder* decoder,
                                    const uint8_t* packet, size_t packet_size,
                                    float* frames, size_t capacity,
                                    int* num_frames) {
  return Decode(decoder, packet, packet_size, frames, capacity, num_frames);
}

mocast_status mocast_decoder_decode_double(mocast_decoder* decoder,
                                           const uint8_t* packet,
                                           size_t packet_size, double* frames,
                                           size_t capacity, int* num_frames) {
  return Decode(decoder, packet, packet_size, frames, capacity, num_frames);
}

int mocast_decoder_synchronized(const mocast_decoder* decoder) {
  return decoder != nullptr && decoder->decoder->synchronized() ? 1 : 0;
}

int mocast_decoder_channels(const mocast_decoder* decoder) {
  return decoder == nullptr ? 0 : SkeletonOf(decoder)->num_channels();
}

double mocast_decoder_sample_rate(const mocast_decoder* decoder) {
  return decoder == nullptr ? 0 : decoder->decoder->header().sample_rate_hz;
}

int mocast_decoder_max_frames(const mocast_decoder* decoder) {
  return decoder == nullptr ? 0 : decoder->decoder->header().block_frames;
}

uint32_t mocast_decoder_stream_groups(const mocast_decoder* decoder) {
  return decoder == nullptr ? 0 : decoder->decoder->header().groups;
}

uint32_t mocast_decoder_groups(const mocast_decoder* decoder) {
  return decoder == nullptr ? 0 : decoder->decoder->groups();
}

int mocast_decoder_mode(const mocast_decoder* decoder) {
  return decoder == nullptr ? 0
                            : static_cast<int>(decoder->decoder->header().mode);
}

int mocast_decoder_joints(const mocast_decoder* decoder) {
  return decoder == nullptr ? 0 : SkeletonOf(decoder)->num_joints();
}

const char* mocast_decoder_joint_name(const mocast_decoder* decoder,
                                      int joint) {
  if (!ValidJoint(decoder, joint)) return nullptr;
  return SkeletonOf(decoder)->joint(joint).name.c_str();
}

int mocast_decoder_joint_parent(const mocast_decoder* decoder, int joint) {
  if (!ValidJoint(decoder, joint)) return -2;
  return SkeletonOf(decoder)->joint(joint).parent;
}

mocast_status mocast_decoder_joint_offset(const mocast_decoder* decoder,
                                          int joint, double offset[3]) {
  if (!ValidJoint(decoder, joint) || offset == nullptr) {
    return MOCAST_INVALID_ARGUMENT;
  }
  const Eigen::Vector3d& o = SkeletonOf(decoder)->joint(joint).offset;
  for (int i = 0; i < 3; ++i) offset[i] = o[i];
  return MOCAST_OK;
}

int mocast_decoder_joint_channels(const mocast_decoder* decoder, int joint) {
  if (!ValidJoint(decoder, joint)) return 0;
  return static_cast<int>(SkeletonOf(decoder)->joint(joint).channels.size());
}

int mocast_decoder_joint_first_channel(const mocast_decoder* decoder,
                                       int joint) {
  if (!ValidJoint(decoder, joint)) return -2;
  return SkeletonOf(decoder)->first_channel(joint);
}

int mocast_decoder_joint_channel(const mocast_decoder* decoder, int joint,
                                 int index) {
  if (!ValidJoint(decoder, joint) || index < 0 ||
      index >= mocast_decoder_joint_channels(decoder, joint)) {
    return 0;
  }
  // mocast.v1.Channel: X_POSITION = 1 ... Z_ROTATION = 6.
  return static_cast<int>(SkeletonOf(decoder)->joint(joint).channels[index]) +
         1;
}

}  // extern "C"
