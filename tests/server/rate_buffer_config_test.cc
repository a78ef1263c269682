// mocastd --rate-buffer: parsed into the tiers' options, and a buffer
// outside [0.25, 10] s is refused naming the flag.
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/server_config.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;

TEST(RateBufferConfigTest, TheFlagReachesTheTiers) {
  ServerConfig config;
  EXPECT_EQ(config.hub.stream.tier.rate_buffer_s, 2.0);
  CLI::App app;
  AddServerFlags(&app, &config);
  std::vector<std::string> args = {"mocastd", "--rate-buffer", "0.5"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  app.parse(static_cast<int>(argv.size()), argv.data());
  EXPECT_EQ(config.hub.stream.tier.rate_buffer_s, 0.5);
  EXPECT_TRUE(ValidateServerConfig(config).ok());
}

TEST(RateBufferConfigTest, ABufferOutOfRangeIsRefused) {
  for (double s :
       {0.0, 0.24, 10.5, -1.0, std::numeric_limits<double>::quiet_NaN()}) {
    ServerConfig config;
    config.hub.stream.tier.rate_buffer_s = s;
    const absl::Status status = ValidateServerConfig(config);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << s;
    EXPECT_THAT(std::string(status.message()), HasSubstr("--rate-buffer")) << s;
  }
}

}  // namespace
}  // namespace mocast::server
