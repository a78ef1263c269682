// mocastd's cluster flags: what ValidateClusterOptions refuses, and that the
// parsed flags reach ClusterOptions.
#include "server/cluster/cluster_options.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/server_config.h"

namespace mocast::server::cluster {
namespace {

using ::testing::HasSubstr;

ClusterOptions Valid() {
  ClusterOptions options;
  options.urls = {"nats://127.0.0.1:4222", "tls://10.0.0.2:4222"};
  options.node = "eu-1";
  return options;
}

TEST(ClusterOptionsTest, AcceptsAClusterAndNoCluster) {
  EXPECT_TRUE(ValidateClusterOptions(Valid()).ok());
  EXPECT_TRUE(ValidateClusterOptions(ClusterOptions{}).ok());
}

TEST(ClusterOptionsTest, RefusesWhatIsWrongNamingTheFlag) {
  ClusterOptions url = Valid();
  url.urls.push_back("http://127.0.0.1:4222");
  EXPECT_THAT(ValidateClusterOptions(url).message(), HasSubstr("--cluster"));
  EXPECT_THAT(ValidateClusterOptions(url).message(), HasSubstr("http://"));

  ClusterOptions no_node = Valid();
  no_node.node.clear();
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateClusterOptions(no_node)));
  EXPECT_THAT(ValidateClusterOptions(no_node).message(), HasSubstr("--node"));

  ClusterOptions spaced = Valid();
  spaced.node = "node one";
  EXPECT_THAT(ValidateClusterOptions(spaced).message(), HasSubstr("--node"));

  ClusterOptions alone;
  alone.node = "eu-1";
  EXPECT_THAT(ValidateClusterOptions(alone).message(),
              HasSubstr("--node needs --cluster"));

  ClusterOptions replicas = Valid();
  replicas.replicas = 0;
  EXPECT_THAT(ValidateClusterOptions(replicas).message(),
              HasSubstr("--cluster-replicas"));

  ClusterOptions timeout = Valid();
  timeout.origin_timeout_s = timeout.beat_interval_s;
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateClusterOptions(timeout)));
}

TEST(ClusterOptionsTest, FlagsReachTheConfig) {
  ServerConfig config;
  CLI::App app;
  AddServerFlags(&app, &config);
  const char* argv[] = {"mocastd",
                        "--cluster",
                        "nats://a:1,nats://b:2",
                        "--node",
                        "n1",
                        "--cluster-replicas",
                        "1",
                        "--cluster-lease",
                        "20"};
  app.parse(static_cast<int>(std::size(argv)), const_cast<char**>(argv));
  EXPECT_THAT(config.cluster.urls,
              ::testing::ElementsAre("nats://a:1", "nats://b:2"));
  EXPECT_EQ(config.cluster.node, "n1");
  EXPECT_EQ(config.cluster.replicas, 1);
  EXPECT_EQ(config.cluster.lease_ttl_s, 20);
  EXPECT_TRUE(ValidateServerConfig(config).ok());
  config.cluster.node.clear();
  EXPECT_THAT(ValidateServerConfig(config).message(), HasSubstr("--node"));
}

}  // namespace
}  // namespace mocast::server::cluster
