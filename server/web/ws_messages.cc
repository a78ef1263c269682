#include "server/web/ws_messages.h"

#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "motion/joint_group.h"
#include "nlohmann/json.hpp"
#include "proto/convert.h"
#include "server/web/ws_framing.h"

namespace mocast::server::web {
namespace {

using nlohmann::json;

json Vector3(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

json Db(const std::optional<double>& db) {
  if (!db.has_value() || std::isnan(*db)) return nullptr;
  if (std::isinf(*db)) return *db > 0 ? "inf" : "-inf";
  return *db;
}

json QualityJson(const std::string& group, const metrics::WindowedQuality& q) {
  return {{"group", group},
          {"psnr_db", Db(q.window.psnr_db)},
          {"vpsnr_db", Db(q.window.vpsnr_db)},
          {"total_psnr_db", Db(q.total.psnr_db)},
          {"total_vpsnr_db", Db(q.total.vpsnr_db)}};
}

json GroupList(codec::GroupMask mask) {
  json groups = json::array();
  for (const std::string& name : proto::GroupNames(mask))
    groups.push_back(name);
  return groups;
}

json SkeletonJson(const motion::Skeleton& skeleton) {
  json joints = json::array();
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const motion::Joint& joint = skeleton.joint(j);
    json channels = json::array();
    for (motion::ChannelType type : joint.channels) {
      channels.push_back(std::string(motion::ChannelTypeName(type)));
    }
    joints.push_back(
        {{"name", joint.name},
         {"parent", joint.parent},
         {"offset", Vector3(joint.offset)},
         {"channels", channels},
         {"first_channel", skeleton.first_channel(j)},
         {"end_site", joint.end_site.has_value() ? Vector3(*joint.end_site)
                                                 : json(nullptr)},
         {"group",
          std::string(motion::JointGroupName(skeleton.joint_group(j)))}});
  }
  return {{"joints", joints}};
}

json TierJson(const TierStats& tier) {
  json groups = json::array();
  for (const GroupStats& group : tier.groups) {
    groups.push_back(QualityJson(
        std::string(motion::JointGroupName(group.group)), group.quality));
  }
  return {{"bitrate_bps", tier.bitrate_bps},
          {"measured_bitrate_bps", tier.measured_bitrate_bps},
          {"subscribers", tier.subscribers},
          {"frames_skipped", tier.frames_skipped},
          {"packets_sent", tier.packets_sent},
          {"bytes_sent", tier.bytes_sent},
          {"frames_measured", tier.frames_measured},
          {"rate_warning", tier.rate_warning},
          {"groups", groups},
          {"all", QualityJson("all", tier.all)}};
}

absl::Status FieldError(absl::string_view field, absl::string_view what) {
  return absl::InvalidArgumentError(
      absl::StrCat("request field \"", field, "\" ", what));
}

}  // namespace

absl::StatusOr<WebRequest> ParseWebRequest(absl::string_view text) {
  const json request = json::parse(text.begin(), text.end(), nullptr,
                                   /*allow_exceptions=*/false);
  if (request.is_discarded()) {
    return absl::InvalidArgumentError("the request is not JSON");
  }
  if (!request.is_object()) {
    return absl::InvalidArgumentError("the request is not a JSON object");
  }
  if (request.contains("v")) {
    const json& v = request["v"];
    if (!v.is_number_integer() || v.get<int64_t>() != kProtocolVersion) {
      return absl::InvalidArgumentError(absl::StrCat(
          "protocol version ", v.dump(),
          " is not supported (this server speaks ", kProtocolVersion, ")"));
    }
  }
  WebRequest out;
  if (!request.contains("op") || !request["op"].is_string()) {
    return FieldError("op", "is missing or not a string");
  }
  const std::string op = request["op"].get<std::string>();
  if (op == "subscribe") {
    out.op = WebOp::kSubscribe;
  } else if (op == "stats") {
    out.op = WebOp::kStats;
  } else if (op == "list") {
    out.op = WebOp::kList;
  } else {
    return FieldError("op", absl::StrCat("\"", op.substr(0, 32),
                                         "\" is not subscribe, stats or list"));
  }
  if (request.contains("token")) {
    if (!request["token"].is_string())
      return FieldError("token", "is not a string");
    out.token = request["token"].get<std::string>();
  }
  if (out.op == WebOp::kSubscribe || out.op == WebOp::kStats) {
    if (!request.contains("stream") || !request["stream"].is_string() ||
        request["stream"].get<std::string>().empty()) {
      return FieldError("stream", "is missing, empty or not a string");
    }
    out.stream = request["stream"].get<std::string>();
  }
  if (out.op == WebOp::kSubscribe) {
    if (request.contains("tier_bps")) {
      const json& tier = request["tier_bps"];
      if (!tier.is_number() || !std::isfinite(tier.get<double>()) ||
          tier.get<double>() < 0) {
        return FieldError("tier_bps", "is not a finite non-negative number");
      }
      out.tier_bps = tier.get<double>();
    }
    if (request.contains("groups")) {
      const json& groups = request["groups"];
      if (!groups.is_array()) return FieldError("groups", "is not an array");
      codec::GroupMask mask = 0;
      for (const json& name : groups) {
        if (!name.is_string())
          return FieldError("groups", "holds a non-string");
        const std::optional<motion::JointGroup> group =
            motion::ParseJointGroup(name.get<std::string>());
        if (!group.has_value()) {
          return FieldError(
              "groups",
              absl::StrCat("names an unknown group \"",
                           name.get<std::string>().substr(0, 32), "\""));
        }
        mask |= codec::GroupBit(*group);
      }
      if (mask != 0) out.groups = mask;
    }
    if (request.contains("wait")) {
      if (!request["wait"].is_boolean())
        return FieldError("wait", "is not a boolean");
      out.wait = request["wait"].get<bool>();
    }
  } else if (request.contains("interval_s")) {
    const json& interval = request["interval_s"];
    if (!interval.is_number() || !(interval.get<double>() >= 0.1) ||
        !(interval.get<double>() <= 60)) {
      return FieldError("interval_s",
                        "is not a number of seconds in [0.1, 60]");
    }
    out.interval_s = interval.get<double>();
  }
  return out;
}

std::string StartJson(const SubscriptionStartInfo& start) {
  const proto::StreamDescription& stream = *start.stream;
  const json message = {{"type", "start"},
                        {"v", kProtocolVersion},
                        {"stream", stream.name},
                        {"sample_rate_hz", stream.sample_rate_hz},
                        {"tier_bps", start.tier_bitrate_bps},
                        {"groups", GroupList(start.groups)},
                        {"first_sequence", start.first_sequence},
                        {"num_channels", stream.skeleton.num_channels()},
                        {"skeleton", SkeletonJson(stream.skeleton)}};
  return message.dump();
}

std::string GapJson(const GapInfo& gap) {
  const json message = {{"type", "gap"},
                        {"frames_skipped", gap.frames_skipped},
                        {"resume_sequence", gap.resume_sequence}};
  return message.dump();
}

std::string StatsJson(const StreamStats& stats) {
  json tiers = json::array();
  for (const TierStats& tier : stats.tiers) tiers.push_back(TierJson(tier));
  const json message = {{"type", "stats"},
                        {"stream", stats.stream},
                        {"server_time_us", absl::ToUnixMicros(absl::Now())},
                        {"subscribers", stats.subscribers},
                        {"frames_ingested", stats.frames_ingested},
                        {"tiers", tiers}};
  return message.dump();
}

std::string ListJson(const std::vector<std::shared_ptr<Stream>>& streams) {
  json list = json::array();
  for (const std::shared_ptr<Stream>& stream : streams) {
    const StreamStats stats = stream->Stats();
    const proto::StreamDescription& description = *stream->description();
    json tiers = json::array();
    for (const TierStats& tier : stats.tiers) {
      tiers.push_back({{"bitrate_bps", tier.bitrate_bps},
                       {"measured_bitrate_bps", tier.measured_bitrate_bps},
                       {"subscribers", tier.subscribers},
                       {"rate_warning", tier.rate_warning},
                       {"all", QualityJson("all", tier.all)}});
    }
    list.push_back({{"name", description.name},
                    {"sample_rate_hz", description.sample_rate_hz},
                    {"num_joints", description.skeleton.num_joints()},
                    {"num_channels", description.skeleton.num_channels()},
                    {"groups", GroupList(stream->groups())},
                    {"subscribers", stats.subscribers},
                    {"frames_ingested", stats.frames_ingested},
                    {"tiers", tiers}});
  }
  const json message = {{"type", "list"}, {"streams", list}};
  return message.dump();
}

}  // namespace mocast::server::web
