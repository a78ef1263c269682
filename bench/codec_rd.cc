// codec_rd: the rate-distortion benchmark of mocast's codec against the four
// baselines (bench/baseline_*.h). For every clip, at its own sample rate and
// resampled to 30 Hz, it sweeps each lossy codec's parameter (the quantizer
// step of the baselines: 64 to 1/1000 degree by 2^(1/4); the target rate of
// mocast's low-delay and block modes: 32 log-spaced from 200 bit/s to
// 256 kbit/s), walking out from 1 degree / 8 kbit/s only as far as needed to
// bracket 35 and 55 dB (SweepToBracket), measures every operating point
// (rate over all payload bytes, stream rotation VPSNR by
// metrics::MeasureClipQuality), and interpolates
// the rate each codec needs for a VPSNR of 35, 45 and 55 dB
// (bench/rd_curve.h). It prints one table per clip and rate, then the
// geometric mean over clips of mocast's rate ratios at 45 dB against the
// targets. bench/README.md describes it.
//
//   codec_rd [--quick] [--clips a,b] [--json FILE] [--threads N] [PATH...]
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "bench/baseline_d16.h"
#include "bench/baseline_p.h"
#include "bench/baseline_raw.h"
#include "bench/baseline_shared.h"
#include "bench/baseline_zstd.h"
#include "bench/mocast_codec_runner.h"
#include "bench/rd_curve.h"
#include "codec/codec_config.h"
#include "codec/group_coder_shared.h"
#include "motion/bvh.h"
#include "motion/clip.h"
#include "motion/resample.h"
#include "motion/status_macros.h"
#include "nlohmann/json.hpp"

namespace mocast::bench {
namespace {

constexpr std::array<double, 3> kLevelsDb = {35, 45, 55};
constexpr int kSummaryLevel = 1;  // 45 dB
constexpr double kResampleHz = 30;

// mocast at a target rate (what a stream gets: the rate bucket, S = 2 s,
// and an intra packet every 1 s), at a fixed quantizer ("-cq", constant
// quality: swept over the step like the baselines), and at a target rate
// with intra packets on demand ("-od": only the first, the live tiers'
// default).
enum Codec {
  kRaw,
  kP,
  kD16,
  kZstd,
  kLowDelay,
  kBlock,
  kLowDelayCq,
  kBlockCq,
  kLowDelayOd,
  kBlockOd,
  kNumCodecs
};
constexpr std::array<const char*, kNumCodecs> kCodecNames = {
    "raw",
    "P",
    "D16",
    "zstd",
    "mocast-low-delay",
    "mocast-block",
    "mocast-low-delay-cq",
    "mocast-block-cq",
    "mocast-low-delay-od",
    "mocast-block-od"};

using Levels = std::array<std::optional<double>, kLevelsDb.size()>;

struct Curve {
  std::vector<SweepPoint> sweep;
  Levels bps;  // rate at each of kLevelsDb
};

struct Job {
  std::string name;  // file stem
  bool native = true;
  motion::Clip clip;
};

struct Result {
  std::string name;
  bool native = true;
  double rate_hz = 0;
  int frames = 0;
  int channels = 0;
  double duration_s = 0;
  std::array<Curve, kNumCodecs> curves;
  Levels ld_over_p;
  Levels block_over_min_p_d16;
  Levels ld_cq_over_p;
  Levels block_cq_over_min_p_d16;
  Levels ld_od_over_p;
  Levels block_od_over_min_p_d16;
  double seconds = 0;
  absl::Status status;
};

struct Grids {
  std::vector<double> steps;    // degrees, coarse to fine
  int step_start = 0;           // index of 1 degree
  std::vector<double> targets;  // bit/s, low to high
  int target_start = 0;         // index nearest 8 kbit/s
};

Grids MakeGrids(bool quick) {
  Grids g;
  // 64 degrees down to 1/1000 degree, by 2^(1/4) (quick: by 2).
  const int per_octave = quick ? 1 : 4;
  for (int i = 0; i <= 16 * per_octave; ++i) {
    g.steps.push_back(64.0 *
                      std::pow(2.0, -static_cast<double>(i) / per_octave));
  }
  g.step_start = 6 * per_octave;
  g.targets = LogSpaced(200, 256000, quick ? 12 : 32);
  for (size_t i = 0; i < g.targets.size(); ++i) {
    if (std::abs(std::log(g.targets[i] / 8000)) <
        std::abs(std::log(g.targets[g.target_start] / 8000))) {
      g.target_start = static_cast<int>(i);
    }
  }
  return g;
}

RdPoint ToPoint(const CodecRun& run) { return {run.bps, run.vpsnr_db}; }

// The operating point of baseline `codec` at `step` on `clip`, checking its
// decoder against its reconstruction.
absl::StatusOr<RdPoint> RunBaseline(Codec codec, const motion::Clip& clip,
                                    double units_per_degree, double step) {
  BaselineEncoding encoding;
  motion::FrameMatrix decoded;
  switch (codec) {
    case kP: {
      PBaselineOptions options;
      options.step = step;
      options.translation_units_per_degree = units_per_degree;
      ASSIGN_OR_RETURN(encoding, EncodePBaseline(clip, options));
      ASSIGN_OR_RETURN(
          decoded, DecodePBaseline(clip.skeleton, options, encoding.payloads));
      break;
    }
    case kD16: {
      D16BaselineOptions options;
      options.step = step;
      options.translation_units_per_degree = units_per_degree;
      ASSIGN_OR_RETURN(encoding, EncodeD16Baseline(clip, options));
      ASSIGN_OR_RETURN(
          decoded, DecodeD16Baseline(clip.skeleton, options, clip.num_frames(),
                                     encoding.payloads));
      break;
    }
    case kZstd: {
      ZstdBaselineOptions options;
      options.step = step;
      options.translation_units_per_degree = units_per_degree;
      ASSIGN_OR_RETURN(encoding, EncodeZstdBaseline(clip, options));
      ASSIGN_OR_RETURN(
          decoded, DecodeZstdBaseline(clip.skeleton, options, clip.num_frames(),
                                      encoding.payloads));
      break;
    }
    default:
      return absl::InternalError("not a baseline");
  }
  ASSIGN_OR_RETURN(CodecRun run, MeasureBaseline(clip, encoding, decoded));
  return ToPoint(run);
}

// mocast at `target` bit/s, or with `step_degrees` > 0 at the fixed
// quantizer nearest that step; `intra_s`: the intra interval (0: on demand).
absl::StatusOr<RdPoint> RunMocast(codec::CodecMode mode,
                                  const motion::Clip& clip, double target,
                                  double step_degrees = 0,
                                  double intra_s = 1.0) {
  codec::EncoderConfig config;
  config.mode = mode;
  config.target_bps = target;
  config.intra_interval_s = intra_s;
  if (step_degrees > 0) {
    config.fixed_step_index = codec::IndexForStep(step_degrees);
  }
  ASSIGN_OR_RETURN(CodecRun run, RunMocastCodec(clip, config));
  return ToPoint(run);
}

std::optional<double> Ratio(std::optional<double> a, std::optional<double> b) {
  if (!a || !b || *b <= 0) return std::nullopt;
  return *a / *b;
}

absl::Status RunJob(const Job& job, const Grids& grids, Result* result) {
  const motion::Clip& clip = job.clip;
  result->name = job.name;
  result->native = job.native;
  result->rate_hz = clip.sample_rate_hz;
  result->frames = clip.num_frames();
  result->channels = clip.num_channels();
  result->duration_s = clip.duration_s();
  const double units_per_degree =
      codec::TranslationUnitsPerDegree(clip.skeleton);
  const double low = kLevelsDb.front();
  const double high = kLevelsDb.back();

  Curve& raw = result->curves[kRaw];
  raw.sweep.push_back(
      {0,
       {RawBaselineBps(clip.num_channels(), clip.sample_rate_hz),
        std::numeric_limits<double>::infinity()}});
  for (auto& level : raw.bps) level = raw.sweep[0].point.bps;

  for (Codec c : {kP, kD16, kZstd, kLowDelay, kBlock, kLowDelayCq, kBlockCq,
                  kLowDelayOd, kBlockOd}) {
    absl::StatusOr<std::vector<SweepPoint>> sweep;
    const codec::CodecMode mode =
        c == kLowDelay || c == kLowDelayCq || c == kLowDelayOd
            ? codec::CodecMode::kLowDelay
            : codec::CodecMode::kBlock;
    if (c == kLowDelay || c == kBlock || c == kLowDelayOd || c == kBlockOd) {
      const double intra_s = c == kLowDelayOd || c == kBlockOd ? 0.0 : 1.0;
      sweep = SweepToBracket(grids.targets, grids.target_start, low, high,
                             [&](double target) {
                               return RunMocast(mode, clip, target, 0, intra_s);
                             });
    } else if (c == kLowDelayCq || c == kBlockCq) {
      sweep = SweepToBracket(
          grids.steps, grids.step_start, low, high,
          [&](double step) { return RunMocast(mode, clip, 0, step); });
    } else {
      sweep = SweepToBracket(
          grids.steps, grids.step_start, low, high, [&](double step) {
            return RunBaseline(c, clip, units_per_degree, step);
          });
    }
    if (!sweep.ok()) {
      return absl::Status(
          sweep.status().code(),
          absl::StrCat(kCodecNames[c], ": ", sweep.status().message()));
    }
    result->curves[c].sweep = *std::move(sweep);
  }
  for (int c = kP; c < kNumCodecs; ++c) {
    Curve& curve = result->curves[c];
    const std::vector<RdPoint> points = PointsOf(curve.sweep);
    for (size_t l = 0; l < kLevelsDb.size(); ++l) {
      curve.bps[l] = RateForVpsnr(points, kLevelsDb[l]);
    }
  }
  for (size_t l = 0; l < kLevelsDb.size(); ++l) {
    const std::optional<double> p = result->curves[kP].bps[l];
    const std::optional<double> d16 = result->curves[kD16].bps[l];
    result->ld_over_p[l] = Ratio(result->curves[kLowDelay].bps[l], p);
    std::optional<double> best;
    if (p && d16) best = std::min(*p, *d16);
    result->block_over_min_p_d16[l] =
        Ratio(result->curves[kBlock].bps[l], best);
    result->ld_cq_over_p[l] = Ratio(result->curves[kLowDelayCq].bps[l], p);
    result->block_cq_over_min_p_d16[l] =
        Ratio(result->curves[kBlockCq].bps[l], best);
    result->ld_od_over_p[l] = Ratio(result->curves[kLowDelayOd].bps[l], p);
    result->block_od_over_min_p_d16[l] =
        Ratio(result->curves[kBlockOd].bps[l], best);
  }
  return absl::OkStatus();
}

std::string Cell(std::optional<double> v, const char* format) {
  if (!v) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, *v);
  return buf;
}

std::string RateLabel(const Result& r) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g Hz%s", r.rate_hz,
                r.native ? " (native)" : "");
  return buf;
}

// The four ratios of a clip: mocast (at a target rate, or at a fixed
// quantizer) over P (low-delay) or over min(P, D16) (block).
enum class RatioKind {
  kLowDelay,
  kBlock,
  kLowDelayCq,
  kBlockCq,
  kLowDelayOd,
  kBlockOd
};
constexpr std::array<RatioKind, 6> kRatioKinds = {
    RatioKind::kLowDelay, RatioKind::kBlock,      RatioKind::kLowDelayCq,
    RatioKind::kBlockCq,  RatioKind::kLowDelayOd, RatioKind::kBlockOd};

const char* RatioName(RatioKind kind) {
  switch (kind) {
    case RatioKind::kLowDelay:
      return "low-delay / P";
    case RatioKind::kBlock:
      return "block / min(P, D16)";
    case RatioKind::kLowDelayCq:
      return "low-delay-cq / P";
    case RatioKind::kBlockCq:
      return "block-cq / min(P, D16)";
    case RatioKind::kLowDelayOd:
      return "low-delay-od / P";
    case RatioKind::kBlockOd:
      return "block-od / min(P, D16)";
  }
  return "";
}

const Levels& RatioLevels(const Result& r, RatioKind kind) {
  switch (kind) {
    case RatioKind::kLowDelay:
      return r.ld_over_p;
    case RatioKind::kBlock:
      return r.block_over_min_p_d16;
    case RatioKind::kLowDelayCq:
      return r.ld_cq_over_p;
    case RatioKind::kBlockCq:
      return r.block_cq_over_min_p_d16;
    case RatioKind::kLowDelayOd:
      return r.ld_od_over_p;
    case RatioKind::kBlockOd:
      return r.block_od_over_min_p_d16;
  }
  return r.ld_over_p;
}

void PrintResult(const Result& r) {
  std::printf("\n%s @ %s: %d frames, %d channels, %.1f s\n", r.name.c_str(),
              RateLabel(r).c_str(), r.frames, r.channels, r.duration_s);
  if (!r.status.ok()) {
    std::printf("  FAILED: %s\n", std::string(r.status.message()).c_str());
    return;
  }
  std::printf("  %-28s %11s %11s %11s   points\n", "bit/s at stream VPSNR",
              "35 dB", "45 dB", "55 dB");
  for (int c = 0; c < kNumCodecs; ++c) {
    const Curve& curve = r.curves[c];
    std::printf("  %-28s", kCodecNames[c]);
    for (const auto& v : curve.bps) {
      std::printf(" %11s", Cell(v, "%.0f").c_str());
    }
    if (c == kRaw) {
      std::printf("   -\n");
    } else {
      std::printf("   %zu\n", curve.sweep.size());
    }
  }
  for (RatioKind kind : kRatioKinds) {
    std::printf("  %-28s", RatioName(kind));
    for (const auto& v : RatioLevels(r, kind)) {
      std::printf(" %11s", Cell(v, "%.3f").c_str());
    }
    std::printf("\n");
  }
}

struct GeoMean {
  double log_sum = 0;
  int n = 0;
  int missing = 0;
  void Add(std::optional<double> v) {
    if (v && *v > 0) {
      log_sum += std::log(*v);
      ++n;
    } else {
      ++missing;
    }
  }
  std::optional<double> value() const {
    if (n == 0) return std::nullopt;
    return std::exp(log_sum / n);
  }
};

// Results that belong to a set: the 30 Hz set holds each clip's 30 Hz run
// (for a clip recorded at 30 Hz, its native run); the native set each
// clip's native run; "native > 30 Hz" the native runs above 31 Hz.
enum class Set { k30Hz, kNative, kNativeAbove30 };

bool InSet(const Result& r, Set set, const std::vector<Result>& all) {
  const bool native_30 = std::abs(r.rate_hz - kResampleHz) < 1;
  switch (set) {
    case Set::k30Hz:
      if (!r.native) return true;
      // A native 30 Hz clip has no separate resampled run.
      return native_30 &&
             std::none_of(all.begin(), all.end(), [&](const Result& o) {
               return !o.native && o.name == r.name;
             });
    case Set::kNative:
      return r.native;
    case Set::kNativeAbove30:
      return r.native && r.rate_hz > kResampleHz + 1;
  }
  return false;
}

struct SummaryRow {
  std::string label;
  Set set;
  RatioKind kind;
  std::optional<double> target;
};

std::vector<SummaryRow> SummaryRows() {
  using K = RatioKind;
  return {
      {"low-delay / P, 30 Hz", Set::k30Hz, K::kLowDelay, 0.5},
      {"low-delay / P, native", Set::kNative, K::kLowDelay, 0.5},
      {"block / min(P, D16), 30 Hz", Set::k30Hz, K::kBlock, 1.0 / 3},
      {"block / min(P, D16), native", Set::kNative, K::kBlock, 1.0 / 4},
      {"block / min(P, D16), native > 30 Hz", Set::kNativeAbove30, K::kBlock,
       1.0 / 4},
      {"low-delay-cq / P, 30 Hz", Set::k30Hz, K::kLowDelayCq, 0.5},
      {"low-delay-cq / P, native", Set::kNative, K::kLowDelayCq, 0.5},
      {"block-cq / min(P, D16), 30 Hz", Set::k30Hz, K::kBlockCq, 1.0 / 3},
      {"block-cq / min(P, D16), native", Set::kNative, K::kBlockCq, 1.0 / 4},
      {"low-delay-od / P, 30 Hz", Set::k30Hz, K::kLowDelayOd, 0.5},
      {"low-delay-od / P, native", Set::kNative, K::kLowDelayOd, 0.5},
      {"block-od / min(P, D16), 30 Hz", Set::k30Hz, K::kBlockOd, 1.0 / 3},
      {"block-od / min(P, D16), native", Set::kNative, K::kBlockOd, 1.0 / 4},
  };
}

GeoMean Mean(const std::vector<Result>& results, const SummaryRow& row,
             size_t level) {
  GeoMean g;
  for (const Result& r : results) {
    if (!r.status.ok() || !InSet(r, row.set, results)) continue;
    g.Add(RatioLevels(r, row.kind)[level]);
  }
  return g;
}

void PrintSummary(const std::vector<Result>& results) {
  std::printf(
      "\nSummary: geometric mean over clips of mocast's rate / the "
      "baseline's rate at equal stream VPSNR\n");
  std::printf("  %-38s %8s %8s %8s %6s   %-8s %s\n", "ratio", "35 dB", "45 dB",
              "55 dB", "clips", "target", "at 45 dB");
  for (const SummaryRow& row : SummaryRows()) {
    std::printf("  %-38s", row.label.c_str());
    int clips = 0, missing = 0;
    std::optional<double> at45;
    for (size_t l = 0; l < kLevelsDb.size(); ++l) {
      const GeoMean g = Mean(results, row, l);
      std::printf(" %8s", Cell(g.value(), "%.3f").c_str());
      if (l == kSummaryLevel) {
        clips = g.n;
        missing = g.missing;
        at45 = g.value();
      }
    }
    const std::string clip_count = absl::StrCat(clips, "/", clips + missing);
    std::printf(" %6s", clip_count.c_str());
    if (row.target) {
      std::printf("   <= %-5.3f %s\n", *row.target,
                  !at45                  ? "n/a"
                  : *at45 <= *row.target ? "met"
                                         : "NOT met");
    } else {
      std::printf("   %-8s\n", "-");
    }
  }
  std::printf(
      "  (clips: those with the ratio defined at 45 dB / those in the set; "
      "a ratio is undefined where a rate is not bracketed)\n");
}

nlohmann::json JsonNumber(std::optional<double> v) {
  if (!v) return nullptr;
  if (std::isinf(*v)) return *v > 0 ? "inf" : "-inf";
  return *v;
}

nlohmann::json ToJson(const std::vector<Result>& results, bool quick,
                      double seconds, double cpu_seconds) {
  nlohmann::json out;
  out["quick"] = quick;
  out["seconds"] = seconds;
  out["cpu_seconds"] = cpu_seconds;
  out["levels_db"] = kLevelsDb;
  out["runs"] = nlohmann::json::array();
  for (const Result& r : results) {
    nlohmann::json j;
    j["clip"] = r.name;
    j["native"] = r.native;
    j["rate_hz"] = r.rate_hz;
    j["frames"] = r.frames;
    j["channels"] = r.channels;
    j["seconds"] = r.seconds;
    if (!r.status.ok()) {
      j["error"] = std::string(r.status.message());
      out["runs"].push_back(j);
      continue;
    }
    for (int c = 0; c < kNumCodecs; ++c) {
      nlohmann::json codec;
      for (size_t l = 0; l < kLevelsDb.size(); ++l) {
        codec["bps_at_db"][absl::StrCat(kLevelsDb[l])] =
            JsonNumber(r.curves[c].bps[l]);
      }
      codec["points"] = nlohmann::json::array();
      for (const SweepPoint& p : r.curves[c].sweep) {
        codec["points"].push_back({{"parameter", p.parameter},
                                   {"bps", p.point.bps},
                                   {"vpsnr_db", JsonNumber(p.point.vpsnr_db)}});
      }
      j["codecs"][kCodecNames[c]] = codec;
    }
    for (size_t l = 0; l < kLevelsDb.size(); ++l) {
      const std::string level = absl::StrCat(kLevelsDb[l]);
      j["low_delay_over_p"][level] = JsonNumber(r.ld_over_p[l]);
      j["block_over_min_p_d16"][level] = JsonNumber(r.block_over_min_p_d16[l]);
      j["low_delay_cq_over_p"][level] = JsonNumber(r.ld_cq_over_p[l]);
      j["block_cq_over_min_p_d16"][level] =
          JsonNumber(r.block_cq_over_min_p_d16[l]);
      j["low_delay_od_over_p"][level] = JsonNumber(r.ld_od_over_p[l]);
      j["block_od_over_min_p_d16"][level] =
          JsonNumber(r.block_od_over_min_p_d16[l]);
    }
    out["runs"].push_back(j);
  }
  for (const SummaryRow& row : SummaryRows()) {
    nlohmann::json s;
    for (size_t l = 0; l < kLevelsDb.size(); ++l) {
      const GeoMean g = Mean(results, row, l);
      s["geomean"][absl::StrCat(kLevelsDb[l])] = JsonNumber(g.value());
      s["clips"][absl::StrCat(kLevelsDb[l])] = g.n;
    }
    s["target_at_45_db"] = JsonNumber(row.target);
    out["summary"][row.label] = s;
  }
  return out;
}

// The .bvh files named by `inputs` (files, or directories searched one level
// deep), sorted, kept if their stem contains one of `filters` (all if none).
absl::StatusOr<std::vector<std::string>> FindClips(
    const std::vector<std::string>& inputs,
    const std::vector<std::string>& filters) {
  std::vector<std::string> paths;
  for (const std::string& input : inputs) {
    std::error_code ec;
    if (std::filesystem::is_directory(input, ec)) {
      std::vector<std::string> found;
      for (const auto& entry : std::filesystem::directory_iterator(input, ec)) {
        if (entry.path().extension() == ".bvh") found.push_back(entry.path());
      }
      std::sort(found.begin(), found.end());
      paths.insert(paths.end(), found.begin(), found.end());
    } else if (std::filesystem::is_regular_file(input, ec)) {
      paths.push_back(input);
    } else {
      return absl::NotFoundError(
          absl::StrCat(input, ": no such file or directory"));
    }
  }
  if (!filters.empty()) {
    std::erase_if(paths, [&](const std::string& p) {
      const std::string stem = std::filesystem::path(p).stem();
      return std::none_of(filters.begin(), filters.end(),
                          [&](const std::string& f) {
                            return stem.find(f) != std::string::npos;
                          });
    });
  }
  if (paths.empty()) return absl::NotFoundError("no .bvh clip selected");
  return paths;
}

std::string MachineDescription() {
  std::string cpu = "unknown CPU";
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  char host[256] = "unknown host";
  gethostname(host, sizeof(host) - 1);
  return absl::StrCat(host, ", ", cpu, ", ",
                      std::thread::hardware_concurrency(), " hardware threads");
}

int Main(int argc, char** argv) {
  CLI::App app{
      "codec_rd: rate-distortion of mocast's codec against the raw, P, D16 "
      "and zstd baselines (bench/README.md)"};
  std::vector<std::string> inputs = {MOCAST_DEFAULT_BVH_DIR};
  bool quick = false;
  std::string clip_list;
  std::string json_path;
  int threads = 2;
  app.add_option("inputs", inputs,
                 "BVH files or directories of them (default: the development "
                 "set, " MOCAST_DEFAULT_BVH_DIR ")");
  app.add_flag("--quick", quick,
               "fewer sweep points: steps by 2 instead of 2^(1/4), 12 "
               "target rates instead of 32");
  app.add_option("--clips", clip_list,
                 "comma-separated substrings of clip names to keep");
  app.add_option("--json", json_path, "also write every point to this file");
  app.add_option("--threads", threads, "clips coded in parallel")
      ->check(CLI::Range(1, 64));
  CLI11_PARSE(app, argc, argv);

  std::vector<std::string> filters;
  if (!clip_list.empty()) {
    filters = absl::StrSplit(clip_list, ',', absl::SkipEmpty());
  }
  absl::StatusOr<std::vector<std::string>> paths = FindClips(inputs, filters);
  if (!paths.ok()) {
    std::fprintf(stderr, "codec_rd: %s\n",
                 std::string(paths.status().message()).c_str());
    return 1;
  }

  const auto start = std::chrono::steady_clock::now();
  std::vector<Job> jobs;
  for (const std::string& path : *paths) {
    absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(path);
    if (!clip.ok()) {
      std::fprintf(stderr, "codec_rd: %s\n",
                   std::string(clip.status().message()).c_str());
      return 1;
    }
    const std::string name = std::filesystem::path(path).stem();
    const bool native_30 = std::abs(clip->sample_rate_hz - kResampleHz) < 1;
    if (!native_30) {
      absl::StatusOr<motion::Clip> resampled =
          motion::Resample(*clip, kResampleHz);
      if (!resampled.ok()) {
        std::fprintf(stderr, "codec_rd: %s: %s\n", path.c_str(),
                     std::string(resampled.status().message()).c_str());
        return 1;
      }
      jobs.push_back({name, false, *std::move(resampled)});
    }
    jobs.push_back({name, true, *std::move(clip)});
  }

  // Largest first, so that the last job to finish is a small one.
  std::vector<size_t> order(jobs.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return int64_t{jobs[a].clip.num_frames()} * jobs[a].clip.num_channels() >
           int64_t{jobs[b].clip.num_frames()} * jobs[b].clip.num_channels();
  });
  const Grids grids = MakeGrids(quick);
  std::vector<Result> results(jobs.size());
  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex progress_mu;
  auto worker = [&]() {
    for (size_t k = next++; k < order.size(); k = next++) {
      const size_t i = order[k];
      const auto job_start = std::chrono::steady_clock::now();
      Result& r = results[i];
      r.status = RunJob(jobs[i], grids, &r);
      r.seconds = std::chrono::duration<double>(
                      std::chrono::steady_clock::now() - job_start)
                      .count();
      std::lock_guard<std::mutex> lock(progress_mu);
      std::fprintf(stderr, "[%d/%zu] %s @ %s: %.1f s%s%s\n", ++done,
                   jobs.size(), r.name.c_str(), RateLabel(r).c_str(), r.seconds,
                   r.status.ok() ? "" : ": ",
                   std::string(r.status.message()).c_str());
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::min<int>(threads, static_cast<int>(jobs.size()));
       ++t) {
    pool.emplace_back(worker);
  }
  for (std::thread& t : pool) t.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();

  const std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M %Z", std::localtime(&now));
  const double cpu_seconds = static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
  std::printf(
      "codec_rd%s: %zu clips, %zu runs, %.0f s wall, %.0f s CPU, %d "
      "threads\n",
      quick ? " --quick" : "", paths->size(), jobs.size(), seconds, cpu_seconds,
      threads);
  std::printf("finished %s on %s\n", date, MachineDescription().c_str());
  std::printf(
      "Rates in bit/s (all payload bytes * 8 / duration) needed for the "
      "stream rotation VPSNR\n(metrics::MeasureClipQuality), by "
      "interpolating log(rate) between the swept points that bracket it.\n");
  bool failed = false;
  for (const Result& r : results) {
    PrintResult(r);
    failed |= !r.status.ok();
  }
  PrintSummary(results);

  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << ToJson(results, quick, seconds, cpu_seconds).dump(1) << "\n";
    if (!out) {
      std::fprintf(stderr, "codec_rd: cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  return failed ? 1 : 0;
}

}  // namespace
}  // namespace mocast::bench

int main(int argc, char** argv) { return mocast::bench::Main(argc, argv); }
