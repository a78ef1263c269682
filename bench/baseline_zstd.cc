#include "bench/baseline_zstd.h"

#include <zstd.h>

#include "absl/strings/str_cat.h"
#include "motion/status_macros.h"

namespace mocast::bench {
namespace {

using Form = ZstdBaselineOptions::Form;

std::vector<uint8_t> Serialize(const std::vector<int32_t>& values, Form form) {
  std::vector<uint8_t> out;
  if (form == Form::kInt32) {
    out.reserve(values.size() * 4);
    for (int32_t v : values) {
      const uint32_t u = static_cast<uint32_t>(v);
      for (int b = 0; b < 4; ++b)
        out.push_back(static_cast<uint8_t>(u >> (8 * b)));
    }
  } else {
    out.reserve(values.size() * 2);
    for (int32_t v : values) {
      uint32_t z =
          (static_cast<uint32_t>(v) << 1) ^ static_cast<uint32_t>(v >> 31);
      while (z >= 0x80) {
        out.push_back(static_cast<uint8_t>(z | 0x80));
        z >>= 7;
      }
      out.push_back(static_cast<uint8_t>(z));
    }
  }
  return out;
}

absl::StatusOr<std::vector<int32_t>> Deserialize(
    absl::Span<const uint8_t> bytes, Form form) {
  std::vector<int32_t> values;
  if (form == Form::kInt32) {
    if (bytes.size() % 4 != 0) {
      return absl::DataLossError(absl::StrCat("zstd baseline: int32 data of ",
                                              bytes.size(), " bytes"));
    }
    values.reserve(bytes.size() / 4);
    for (size_t i = 0; i < bytes.size(); i += 4) {
      const uint32_t u = uint32_t{bytes[i]} | uint32_t{bytes[i + 1]} << 8 |
                         uint32_t{bytes[i + 2]} << 16 |
                         uint32_t{bytes[i + 3]} << 24;
      values.push_back(static_cast<int32_t>(u));
    }
    return values;
  }
  size_t i = 0;
  while (i < bytes.size()) {
    uint32_t z = 0;
    int shift = 0;
    while (true) {
      if (i == bytes.size() || shift > 28) {
        return absl::DataLossError("zstd baseline: bad varint");
      }
      const uint8_t b = bytes[i++];
      z |= uint32_t{b & 0x7Fu} << shift;
      shift += 7;
      if ((b & 0x80) == 0) break;
    }
    values.push_back(static_cast<int32_t>((z >> 1) ^ (0u - (z & 1))));
  }
  return values;
}

absl::StatusOr<std::vector<uint8_t>> Compress(absl::Span<const uint8_t> data,
                                              Form form, int level) {
  std::vector<uint8_t> out(1 + ZSTD_compressBound(data.size()));
  out[0] = static_cast<uint8_t>(form);
  const size_t size = ZSTD_compress(out.data() + 1, out.size() - 1, data.data(),
                                    data.size(), level);
  if (ZSTD_isError(size)) {
    return absl::InternalError(
        absl::StrCat("zstd baseline: ", ZSTD_getErrorName(size)));
  }
  out.resize(1 + size);
  return out;
}

}  // namespace

absl::StatusOr<BaselineEncoding> EncodeZstdBaseline(
    const motion::Clip& clip, const ZstdBaselineOptions& options) {
  RETURN_IF_ERROR(
      ValidateSteps(options.step, options.translation_units_per_degree));
  RETURN_IF_ERROR(motion::ValidateClip(clip));
  if (options.form != Form::kInt32 && options.form != Form::kZigzagVarint &&
      options.form != Form::kBest) {
    return absl::InvalidArgumentError("zstd baseline: unknown form");
  }
  const std::vector<double> steps = ChannelSteps(
      clip.skeleton, options.step, options.translation_units_per_degree);
  std::vector<int32_t> values;
  values.reserve(static_cast<size_t>(clip.num_frames()) * clip.num_channels());
  BaselineEncoding out;
  out.reconstruction.resize(clip.num_frames(), clip.num_channels());
  for (int f = 0; f < clip.num_frames(); ++f) {
    for (int c = 0; c < clip.num_channels(); ++c) {
      const int32_t k = QuantizeToInt(clip.frames(f, c), steps[c]);
      values.push_back(k);
      out.reconstruction(f, c) = k * steps[c];
    }
  }
  std::vector<uint8_t> best;
  for (Form form : {Form::kInt32, Form::kZigzagVarint}) {
    if (options.form != Form::kBest && options.form != form) continue;
    ASSIGN_OR_RETURN(std::vector<uint8_t> compressed,
                     Compress(Serialize(values, form), form, options.level));
    if (best.empty() || compressed.size() < best.size()) {
      best = std::move(compressed);
    }
  }
  out.payloads.push_back(std::move(best));
  return out;
}

absl::StatusOr<std::vector<int32_t>> DecodeZstdBaselineIntegers(
    absl::Span<const uint8_t> payload) {
  if (payload.empty())
    return absl::DataLossError("zstd baseline: empty payload");
  const Form form = static_cast<Form>(payload[0]);
  if (form != Form::kInt32 && form != Form::kZigzagVarint) {
    return absl::DataLossError(absl::StrCat("zstd baseline: unknown form ",
                                            static_cast<int>(payload[0])));
  }
  const absl::Span<const uint8_t> frame = payload.subspan(1);
  const unsigned long long size =
      ZSTD_getFrameContentSize(frame.data(), frame.size());
  if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN ||
      size > (uint64_t{1} << 32)) {
    return absl::DataLossError("zstd baseline: bad zstd frame header");
  }
  std::vector<uint8_t> data(size);
  const size_t got =
      ZSTD_decompress(data.data(), data.size(), frame.data(), frame.size());
  if (ZSTD_isError(got) || got != size) {
    return absl::DataLossError(absl::StrCat(
        "zstd baseline: ",
        ZSTD_isError(got) ? ZSTD_getErrorName(got) : "short frame"));
  }
  return Deserialize(data, form);
}

absl::StatusOr<motion::FrameMatrix> DecodeZstdBaseline(
    const motion::Skeleton& skeleton, const ZstdBaselineOptions& options,
    int num_frames, absl::Span<const std::vector<uint8_t>> payloads) {
  RETURN_IF_ERROR(
      ValidateSteps(options.step, options.translation_units_per_degree));
  if (payloads.size() != 1 || num_frames < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "zstd baseline: need one payload and a frame count >= 0, got ",
        payloads.size(), " payloads and ", num_frames, " frames"));
  }
  ASSIGN_OR_RETURN(std::vector<int32_t> values,
                   DecodeZstdBaselineIntegers(payloads[0]));
  const int channels = skeleton.num_channels();
  if (values.size() != static_cast<size_t>(num_frames) * channels) {
    return absl::DataLossError(
        absl::StrCat("zstd baseline: ", values.size(), " values for ",
                     num_frames, " frames of ", channels, " channels"));
  }
  const std::vector<double> steps = ChannelSteps(
      skeleton, options.step, options.translation_units_per_degree);
  motion::FrameMatrix out(num_frames, channels);
  for (int f = 0; f < num_frames; ++f) {
    for (int c = 0; c < channels; ++c) {
      out(f, c) = values[static_cast<size_t>(f) * channels + c] * steps[c];
    }
  }
  return out;
}

}  // namespace mocast::bench
