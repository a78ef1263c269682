#include "client/compare.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "motion/status_macros.h"
#include "motion/still.h"

namespace mocast::client {

namespace {

using metrics::GroupQuality;

nlohmann::json GroupJson(const GroupQuality& q) {
  nlohmann::json out;
  out["dofs"] = q.rotation.dofs;
  out["still"] = q.still;
  out["mse"] = MeasureJson(q.rotation.mse);
  out["vmse"] = MeasureJson(q.rotation.vmse);
  out["pmse"] = MeasureJson(q.rotation.pmse);
  out["psnr_db"] = MeasureJson(q.rotation.psnr_db);
  out["vpmse"] = MeasureJson(q.rotation.vpmse);
  out["vpsnr_db"] = MeasureJson(q.rotation.vpsnr_db);
  out["translation_psnr_db"] = MeasureJson(q.translation.psnr_db);
  out["translation_vpsnr_db"] = MeasureJson(q.translation.vpsnr_db);
  out["w"] = MeasureJson(q.w);
  out["max_m"] = MeasureJson(q.max_m);
  out["mean_position_error"] = MeasureJson(q.mean_position_error);
  out["unnatural_frames"] = q.unnatural_frames;
  return out;
}

constexpr char kGroupHeader[] =
    "%-11s %4s %8s %8s %10s %10s %8s %8s %10s %10s %10s %10s %9s\n";
constexpr char kDofHeader[] =
    "%-24s %-10s %10s %10s %10s %10s %8s %8s %10s %8s %10s\n";

// A PSNR-type value for a table: "still" when nothing it pools moves.
std::string StillOrDb(bool still, std::optional<double> db) {
  return still ? "still" : FormatDb(db);
}

void AppendGroupLine(std::string* out, absl::string_view name,
                     const GroupQuality& q) {
  absl::StrAppendFormat(out, kGroupHeader, name, absl::StrCat(q.rotation.dofs),
                        StillOrDb(q.rotation.still, q.rotation.psnr_db),
                        StillOrDb(q.rotation.still, q.rotation.vpsnr_db),
                        FormatMeasure(q.rotation.mse),
                        FormatMeasure(q.rotation.vmse),
                        StillOrDb(q.translation.still, q.translation.psnr_db),
                        StillOrDb(q.translation.still, q.translation.vpsnr_db),
                        FormatMeasure(q.w), FormatMeasure(q.max_m),
                        FormatMeasure(q.mean_position_error),
                        FormatMeasure(q.mean_configuration_error),
                        absl::StrCat(q.unnatural_frames));
}

}  // namespace

nlohmann::json MeasureJson(std::optional<double> value) {
  if (!value.has_value() || std::isnan(*value)) return nullptr;
  if (std::isinf(*value)) return *value > 0 ? "inf" : "-inf";
  return *value;
}

nlohmann::json ClipQualityJson(const metrics::ClipQuality& quality,
                               const motion::Skeleton& skeleton) {
  nlohmann::json out;
  out["frames"] = quality.frames;
  out["sample_rate_hz"] = quality.sample_rate_hz;
  out["stream"] = GroupJson(quality.stream);
  nlohmann::json groups = nlohmann::json::object();
  for (motion::JointGroup g : motion::kAllJointGroups) {
    groups[std::string(motion::JointGroupName(g))] =
        GroupJson(quality.group(g));
  }
  out["groups"] = std::move(groups);
  nlohmann::json dofs = nlohmann::json::array();
  for (int c = 0; c < static_cast<int>(quality.dofs.size()); ++c) {
    const motion::ChannelInfo& info = skeleton.channel(c);
    const metrics::DofErrors& e = quality.dofs[c];
    nlohmann::json d;
    d["joint"] = skeleton.joint(info.joint).name;
    d["channel"] = std::string(motion::ChannelTypeName(info.type));
    d["group"] = std::string(motion::JointGroupName(info.group));
    d["range"] = MeasureJson(e.range);
    d["still"] = motion::IsStill(e.range);
    d["mse"] = MeasureJson(e.mse);
    d["rmse"] = MeasureJson(e.rmse);
    d["nmse"] = MeasureJson(e.nmse);
    d["nsnr_db"] = MeasureJson(e.nsnr_db);
    d["pmse"] = MeasureJson(e.pmse);
    d["psnr_db"] = MeasureJson(e.psnr_db);
    d["vmse"] = MeasureJson(e.vmse);
    d["vpmse"] = MeasureJson(e.vpmse);
    d["vpsnr_db"] = MeasureJson(e.vpsnr_db);
    d["max_abs_error"] = MeasureJson(e.max_abs_error);
    dofs.push_back(std::move(d));
  }
  out["dofs"] = std::move(dofs);
  return out;
}

absl::StatusOr<nlohmann::json> CompareClips(
    const motion::Clip& original, const motion::Clip& approx,
    const metrics::ClipQualityOptions& options) {
  ASSIGN_OR_RETURN(metrics::ClipQuality quality,
                   metrics::MeasureClipQuality(original, approx, options));
  return ClipQualityJson(quality, original.skeleton);
}

std::string FormatMeasure(std::optional<double> value) {
  if (!value.has_value() || std::isnan(*value)) return "n/a";
  if (std::isinf(*value)) return *value > 0 ? "inf" : "-inf";
  return absl::StrFormat("%.4g", *value);
}

std::string FormatDb(std::optional<double> value) {
  if (!value.has_value() || std::isnan(*value)) return "n/a";
  if (std::isinf(*value)) return *value > 0 ? "inf" : "-inf";
  return absl::StrFormat("%.2f", *value);
}

std::string FormatClipQualityTable(const metrics::ClipQuality& quality,
                                   const motion::Skeleton& skeleton) {
  std::string out;
  absl::StrAppendFormat(&out, "%d frames at %.6g Hz, %d DOFs\n\n",
                        quality.frames, quality.sample_rate_hz,
                        static_cast<int>(quality.dofs.size()));
  absl::StrAppend(
      &out,
      absl::StrFormat(
          "Pooled over the rotation DOFs that move (dofs; still: range < %g, "
          "no PSNR); t* = the translation DOFs pooled alike;\nW (6-11), max "
          "m (6-10), mean p (6-12, skeleton units), eps (6-14, arms), "
          "unnatural = frames flagged (6.2.1).\n",
          motion::kStillRange));
  absl::StrAppendFormat(&out, kGroupHeader, "level", "dofs", "PSNR dB",
                        "VPSNR dB", "MSE", "VMSE", "tPSNR", "tVPSNR", "W",
                        "max m", "mean p", "eps", "unnatural");
  AppendGroupLine(&out, "stream", quality.stream);
  for (motion::JointGroup g : motion::kAllJointGroups) {
    AppendGroupLine(&out, motion::JointGroupName(g), quality.group(g));
  }
  absl::StrAppend(&out, "\n");
  absl::StrAppendFormat(&out, kDofHeader, "DOF", "group", "range", "MSE",
                        "RMSE", "NMSE", "NSNR dB", "PSNR dB", "VMSE",
                        "VPSNR dB", "max |e|");
  for (int c = 0; c < static_cast<int>(quality.dofs.size()); ++c) {
    const metrics::DofErrors& e = quality.dofs[c];
    const bool still = motion::IsStill(e.range);
    absl::StrAppendFormat(&out, kDofHeader, skeleton.ChannelLabel(c),
                          motion::JointGroupName(skeleton.channel(c).group),
                          FormatMeasure(e.range), FormatMeasure(e.mse),
                          FormatMeasure(e.rmse), FormatMeasure(e.nmse),
                          FormatDb(e.nsnr_db), StillOrDb(still, e.psnr_db),
                          FormatMeasure(e.vmse), StillOrDb(still, e.vpsnr_db),
                          FormatMeasure(e.max_abs_error));
  }
  return out;
}

}  // namespace mocast::client
