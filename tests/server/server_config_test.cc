// Tests of server/server_config.h (tier lists, validation, flags),
// server/status_convert.h and the tier label of the metrics.
#include "server/server_config.h"

#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/metrics_exporter.h"
#include "server/status_convert.h"

namespace mocast::server {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(ServerConfigTest, ParsesTierLists) {
  auto tiers = ParseTierList("1000,4000,16000");
  ASSERT_TRUE(tiers.ok());
  EXPECT_THAT(*tiers, ElementsAre(1000, 4000, 16000));
  tiers = ParseTierList(" 500 , 2.5e3");
  ASSERT_TRUE(tiers.ok());
  EXPECT_THAT(*tiers, ElementsAre(500, 2500));
  for (const char* bad :
       {"", "1000,,2000", "abc", "-5", "0", "inf", "nan", "1000,", "10 00"}) {
    auto result = ParseTierList(bad);
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument)
        << bad;
  }
  EXPECT_THAT(std::string(ParseTierList("1000,x").status().message()),
              HasSubstr("\"x\""));
}

TEST(ServerConfigTest, ValidatesEverySetting) {
  EXPECT_TRUE(ValidateServerConfig(ServerConfig()).ok());
  struct Case {
    const char* what;
    std::function<void(ServerConfig*)> spoil;
    const char* flag;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"listen", [](ServerConfig* c) { c->listen = ""; }, "--listen"},
      {"streams", [](ServerConfig* c) { c->hub.max_streams = 0; },
       "--max-streams"},
      {"tiers", [](ServerConfig* c) { c->hub.stream.max_tiers = 0; },
       "--max-tiers-per-stream"},
      {"ladder longer than the limit",
       [](ServerConfig* c) { c->hub.stream.max_tiers = 2; }, "--default-tiers"},
      {"no ladder",
       [](ServerConfig* c) { c->hub.stream.default_tiers_bps.clear(); },
       "--default-tiers"},
      {"queue",
       [](ServerConfig* c) { c->hub.stream.tier.subscriber_queue_s = 0; },
       "--subscriber-queue"},
      {"queue NaN",
       [nan](ServerConfig* c) { c->hub.stream.tier.subscriber_queue_s = nan; },
       "--subscriber-queue"},
      {"intra",
       [](ServerConfig* c) { c->hub.stream.tier.intra_interval_s = -1; },
       "--intra-interval"},
      {"gap", [](ServerConfig* c) { c->hub.stream.tier.min_intra_gap_s = -1; },
       "--min-intra-gap"},
      {"window", [](ServerConfig* c) { c->hub.stream.tier.window_s = 0; },
       "--quality-window"},
  };
  for (const Case& c : cases) {
    ServerConfig config;
    c.spoil(&config);
    const absl::Status status = ValidateServerConfig(config);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << c.what;
    EXPECT_THAT(std::string(status.message()), HasSubstr(c.flag)) << c.what;
  }
  ServerConfig gap_zero;
  gap_zero.hub.stream.tier.min_intra_gap_s = 0;
  EXPECT_TRUE(ValidateServerConfig(gap_zero).ok());
}

TEST(ServerConfigTest, FlagsSetTheConfig) {
  ServerConfig config;
  CLI::App app;
  AddServerFlags(&app, &config);
  std::vector<std::string> args = {"mocastd",
                                   "--listen",
                                   "0.0.0.0:7000",
                                   "--metrics-listen",
                                   "",
                                   "--default-tiers",
                                   "500,2000",
                                   "--max-tiers-per-stream",
                                   "3",
                                   "--max-streams",
                                   "5",
                                   "--subscriber-queue",
                                   "0.5",
                                   "--intra-interval",
                                   "2",
                                   "--min-intra-gap",
                                   "0.1",
                                   "--quality-window",
                                   "4"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  app.parse(static_cast<int>(argv.size()), argv.data());
  EXPECT_EQ(config.listen, "0.0.0.0:7000");
  EXPECT_EQ(config.metrics_listen, "");
  EXPECT_THAT(config.hub.stream.default_tiers_bps, ElementsAre(500, 2000));
  EXPECT_EQ(config.hub.stream.max_tiers, 3);
  EXPECT_EQ(config.hub.max_streams, 5);
  EXPECT_EQ(config.hub.stream.tier.subscriber_queue_s, 0.5);
  EXPECT_EQ(config.hub.stream.tier.intra_interval_s, 2);
  EXPECT_EQ(config.hub.stream.tier.min_intra_gap_s, 0.1);
  EXPECT_EQ(config.hub.stream.tier.window_s, 4);

  ServerConfig defaults;
  CLI::App app2;
  AddServerFlags(&app2, &defaults);
  std::vector<std::string> bad = {"mocastd", "--default-tiers", "1000,-1"};
  std::vector<char*> bad_argv;
  for (std::string& a : bad) bad_argv.push_back(a.data());
  EXPECT_THROW(app2.parse(static_cast<int>(bad_argv.size()), bad_argv.data()),
               CLI::ParseError);
  const std::string help = app2.help();
  for (const char* flag :
       {"--listen", "--metrics-listen", "--default-tiers",
        "--max-tiers-per-stream", "--max-streams", "--subscriber-queue",
        "--intra-interval", "--min-intra-gap", "--quality-window"}) {
    EXPECT_THAT(help, HasSubstr(flag));
  }
  EXPECT_THAT(help, HasSubstr("1000,4000,16000"));
}

TEST(StatusConvertTest, KeepsTheCodeAndTheMessage) {
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
  const std::vector<std::pair<absl::Status, grpc::StatusCode>> cases = {
      {absl::InvalidArgumentError("bad frame 3"),
       grpc::StatusCode::INVALID_ARGUMENT},
      {absl::NotFoundError("x"), grpc::StatusCode::NOT_FOUND},
      {absl::AlreadyExistsError("x"), grpc::StatusCode::ALREADY_EXISTS},
      {absl::ResourceExhaustedError("x"), grpc::StatusCode::RESOURCE_EXHAUSTED},
      {absl::FailedPreconditionError("x"),
       grpc::StatusCode::FAILED_PRECONDITION},
      {absl::UnavailableError("x"), grpc::StatusCode::UNAVAILABLE},
      {absl::UnauthenticatedError("x"), grpc::StatusCode::UNAUTHENTICATED},
      {absl::CancelledError("x"), grpc::StatusCode::CANCELLED},
      {absl::DataLossError("x"), grpc::StatusCode::DATA_LOSS},
      {absl::InternalError("x"), grpc::StatusCode::INTERNAL},
      {absl::Status(static_cast<absl::StatusCode>(99), "odd"),
       grpc::StatusCode::UNKNOWN},
  };
  for (const auto& [status, code] : cases) {
    const grpc::Status converted = ToGrpcStatus(status);
    EXPECT_EQ(converted.error_code(), code) << status;
    EXPECT_EQ(converted.error_message(), std::string(status.message()));
  }
}

TEST(MetricsExporterTest, TierLabelsAreTheRateInBitsPerSecond) {
  EXPECT_EQ(TierLabel(4000), "4000");
  EXPECT_EQ(TierLabel(1e6), "1000000");
  EXPECT_EQ(TierLabel(2500.5), "2500.5");
}

}  // namespace
}  // namespace mocast::server
