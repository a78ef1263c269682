// `mocast compare`: the chapter-6 error measures (metrics/clip_quality.h) of
// an approximation against its original, as JSON or as a text table.
//
// JSON shape (metrics/README.md, "Error measures", documents each field):
//   {"frames": N, "sample_rate_hz": f, "stream": S,
//    "groups": {"root_torso": S, ... all eight groups ...}, "dofs": [D, ...]}
//   S = {"dofs", "still", "mse", "vmse", "pmse", "psnr_db", "vpmse",
//        "vpsnr_db", "translation_psnr_db", "translation_vpsnr_db", "w",
//        "max_m", "mean_position_error", "unnatural_frames"}
//   D = {"joint", "channel", "group", "range", "still", "mse", "rmse",
//        "nmse", "nsnr_db", "pmse", "psnr_db", "vmse", "vpmse", "vpsnr_db",
//        "max_abs_error"}
// A measure that is not defined (a still DOF, motion/still.h; nothing to
// pool) is null; "still" is true for a DOF that is still and for a group
// (or stream) whose channels are all still, which is why its PSNR and
// VPSNR are null. An infinite measure (zero error) is the string "inf"
// ("-inf" for -infinity). In the table, a still group's or DOF's PSNR and
// VPSNR read "still".
//
// Pure functions; thread-safe.
#ifndef MOCAST_CLIENT_COMPARE_H_
#define MOCAST_CLIENT_COMPARE_H_

#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "metrics/clip_quality.h"
#include "motion/clip.h"
#include "nlohmann/json.hpp"

namespace mocast::client {

// A measure as JSON: null for nullopt or NaN, "inf"/"-inf" for infinities,
// otherwise the number.
nlohmann::json MeasureJson(std::optional<double> value);

// The JSON above for a measured clip pair; `skeleton` is the clips'.
nlohmann::json ClipQualityJson(const metrics::ClipQuality& quality,
                               const motion::Skeleton& skeleton);

// Validates the pair (metrics::ValidateClipPair: same skeleton layout, same
// frame count, ...), measures and returns the JSON. InvalidArgument when the
// clips cannot be compared.
absl::StatusOr<nlohmann::json> CompareClips(
    const motion::Clip& original, const motion::Clip& approx,
    const metrics::ClipQualityOptions& options = {});

// A measure for a table: "n/a" when not defined, "inf"/"-inf" for
// infinities, otherwise the number with 4 significant digits ("%.4g").
std::string FormatMeasure(std::optional<double> value);

// A decibel value for a table: as FormatMeasure, with two decimals ("%.2f").
std::string FormatDb(std::optional<double> value);

// The text `mocast compare` prints without --json: a header, the stream
// line, one line per group, then one line per DOF.
std::string FormatClipQualityTable(const metrics::ClipQuality& quality,
                                   const motion::Skeleton& skeleton);

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_COMPARE_H_
