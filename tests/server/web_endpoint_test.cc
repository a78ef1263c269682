// The web endpoint (server/web/): decoded frames over a WebSocket equal the
// gRPC decoded delivery of the same tier, stats and the stream list, the
// viewer's files, bad input answered with a close code and a reason while
// other sessions go on, the close at shutdown, and --web-listen.
#include "server/web/web_endpoint.h"

#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/web/ws_framing.h"
#include "tests/server/server_test_util.h"
#include "tests/server/web_test_util.h"

namespace mocast::server {
namespace {

using nlohmann::json;
using testing::DecodeWsFrames;
using ::testing::HasSubstr;
using testing::LoadTestClip;
using testing::NewStub;
using testing::Publisher;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WsClient;
using testing::WsFrames;
using testing::WsMessage;

ServerConfig WebConfig() {
  ServerConfig config = testing::LoopbackConfig();
  config.web_listen = "127.0.0.1:0";
  return config;
}

bool WaitForStream(v1::MotionService::Stub* stub, const std::string& name) {
  return testing::WaitForStats(stub, name,
                               [](const v1::StreamStats&) { return true; });
}

// Everything a subscribe session received until its close.
struct WsReceived {
  std::optional<json> start;
  std::vector<WsFrames> packets;
  int gaps = 0;
  std::optional<WsMessage> close;
};

WsReceived ReadSession(WsClient& client) {
  WsReceived out;
  for (int i = 0; i < 100000; ++i) {
    std::optional<WsMessage> message = client.Read();
    if (!message.has_value()) break;
    if (message->opcode == 8) {
      out.close = message;
      break;
    }
    if (message->opcode == 1) {
      json text = json::parse(message->payload);
      if (text["type"] == "start") out.start = text;
      if (text["type"] == "gap") ++out.gaps;
    } else if (message->opcode == 2) {
      std::optional<WsFrames> frames = DecodeWsFrames(message->payload);
      EXPECT_TRUE(frames.has_value()) << "undecodable frames message";
      if (frames.has_value()) out.packets.push_back(*std::move(frames));
    }
  }
  return out;
}

std::string SubscribeJson(const std::string& stream, double tier,
                          std::vector<std::string> groups = {}) {
  json request = {{"v", 1},
                  {"op", "subscribe"},
                  {"stream", stream},
                  {"tier_bps", tier},
                  {"token", ""}};
  if (!groups.empty()) request["groups"] = groups;
  return request.dump();
}

TEST(WebEndpointTest, FramesEqualTheGrpcDecodedDeliveryOfTheTier) {
  const motion::Clip clip = LoadTestClip();
  auto server = testing::StartServer(WebConfig());
  ASSERT_NE(server, nullptr);
  ASSERT_GT(server->web_port(), 0);
  auto stub = NewStub(server->address());
  Publisher publisher(stub.get(), testing::Header("s", clip, {4000, 16000}));
  ASSERT_TRUE(WaitForStream(stub.get(), "s"));

  const std::vector<std::string> subset = {"left_arm", "right_leg"};
  Subscription grpc_all(stub.get(), SubscribeTo("s", 4000, v1::DECODED));
  Subscription grpc_subset(stub.get(),
                           SubscribeTo("s", 16000, v1::DECODED, subset));
  WsClient ws_all(server->web_port());
  WsClient ws_subset(server->web_port());
  ASSERT_TRUE(ws_all.connected());
  ASSERT_TRUE(ws_subset.connected());
  ASSERT_TRUE(ws_all.SendText(SubscribeJson("s", 4000)));
  ASSERT_TRUE(ws_subset.SendText(SubscribeJson("s", 16000, subset)));
  ASSERT_TRUE(testing::WaitForSubscribers(stub.get(), "s", 4));

  ASSERT_TRUE(publisher.SendAll(clip.frames, 7));
  ASSERT_TRUE(publisher.Finish().ok());

  struct Case {
    Subscription* grpc;
    WsClient* ws;
    double tier;
    std::vector<std::string> groups;
  };
  for (const Case& c : {Case{&grpc_all, &ws_all, 4000, {}},
                        Case{&grpc_subset, &ws_subset, 16000, subset}}) {
    SCOPED_TRACE(c.tier);
    const testing::Received& grpc = c.grpc->Wait();
    ASSERT_TRUE(grpc.status.ok()) << grpc.status.error_message();
    const WsReceived ws = ReadSession(*c.ws);

    ASSERT_TRUE(ws.start.has_value());
    const json& start = *ws.start;
    EXPECT_EQ(start["v"], 1);
    EXPECT_EQ(start["stream"], "s");
    EXPECT_EQ(start["tier_bps"].get<double>(),
              grpc.start()->tier_bitrate_bps());
    EXPECT_EQ(start["tier_bps"].get<double>(), c.tier);
    std::vector<std::string> groups(grpc.start()->groups().begin(),
                                    grpc.start()->groups().end());
    EXPECT_EQ(start["groups"].get<std::vector<std::string>>(), groups);
    EXPECT_EQ(start["sample_rate_hz"].get<double>(), clip.sample_rate_hz);
    EXPECT_EQ(start["num_channels"], clip.skeleton.num_channels());
    ASSERT_EQ(start["skeleton"]["joints"].size(),
              static_cast<size_t>(clip.skeleton.num_joints()));
    EXPECT_EQ(start["skeleton"]["joints"][1]["name"],
              clip.skeleton.joint(1).name);
    EXPECT_EQ(start["first_sequence"].get<uint64_t>(),
              grpc.start()->first_sequence());

    std::vector<const v1::Frame*> expected = grpc.frames();
    ASSERT_EQ(expected.size(), static_cast<size_t>(clip.frames.rows()));
    size_t index = 0;
    for (const WsFrames& packet : ws.packets) {
      EXPECT_EQ(packet.version, 1);
      ASSERT_FALSE(packet.sequences.empty());
      EXPECT_EQ(packet.first_sequence, packet.sequences.front());
      for (size_t f = 0; f < packet.sequences.size(); ++f, ++index) {
        ASSERT_LT(index, expected.size());
        const v1::Frame& frame = *expected[index];
        EXPECT_EQ(packet.sequences[f], frame.sequence());
        EXPECT_EQ(packet.capture_times_us[f], frame.capture_time_us());
        ASSERT_EQ(packet.values[f].size(),
                  static_cast<size_t>(frame.values_size()));
        for (int v = 0; v < frame.values_size(); ++v) {
          // Bit for bit: both are the same float32.
          ASSERT_EQ(packet.values[f][v], frame.values(v))
              << "frame " << frame.sequence() << " channel " << v;
        }
      }
    }
    EXPECT_EQ(index, expected.size());
    EXPECT_EQ(ws.gaps, 0);
    ASSERT_TRUE(ws.close.has_value());
    EXPECT_EQ(ws.close->close_code(), 1000);
    EXPECT_EQ(ws.close->close_reason(), "the stream ended");
  }
  // The subset's other channels are 0 (the delivery's contract), not the
  // clip's values.
  const int head =
      clip.skeleton.group_channels(motion::JointGroup::kNeckHead)[0];
  bool head_moves = false;
  for (int f = 0; f < clip.frames.rows(); ++f) {
    head_moves |= clip.frames(f, head) != 0;
  }
  EXPECT_TRUE(head_moves);
}

struct BadInput {
  std::string name;
  int bits;  // 0: send `payload` raw
  std::string payload;
  int code;
  std::string reason;
};

TEST(WebEndpointTest, BadInputIsClosedWithACodeAndOtherSessionsGoOn) {
  const motion::Clip clip = LoadTestClip();
  auto server = testing::StartServer(WebConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Publisher publisher(stub.get(), testing::Header("good", clip, {4000}));
  ASSERT_TRUE(WaitForStream(stub.get(), "good"));
  WsClient good(server->web_port());
  ASSERT_TRUE(good.connected());
  ASSERT_TRUE(good.SendText(SubscribeJson("good", 4000)));
  ASSERT_TRUE(testing::WaitForSubscribers(stub.get(), "good", 1));
  const int half = static_cast<int>(clip.frames.rows()) / 2;
  ASSERT_TRUE(publisher.Send(clip.frames, 0, half));

  const std::vector<BadInput> inputs = {
      {"binary", 0x82, std::string("\x01\x02\x03", 3), 1003, "binary"},
      {"not json", 0x81, "subscribe me", 1008, "not JSON"},
      {"array", 0x81, "[1,2]", 1008, "not a JSON object"},
      {"unknown op", 0x81, R"({"op":"dance"})", 1008, "\"op\""},
      {"version", 0x81, R"({"v":2,"op":"list"})", 1008, "version 2"},
      {"unknown group", 0x81,
       R"({"op":"subscribe","stream":"good","groups":["tail"]})", 1008,
       "unknown group"},
      {"negative rate", 0x81,
       R"({"op":"subscribe","stream":"good","tier_bps":-1})", 1008, "tier_bps"},
      {"interval", 0x81, R"({"op":"list","interval_s":0})", 1008, "interval_s"},
      {"unknown stream", 0x81, R"({"op":"subscribe","stream":"missing"})", 4404,
       "no live stream \"missing\""},
      {"unknown stats stream", 0x81, R"({"op":"stats","stream":"missing"})",
       4404, "no live stream \"missing\""},
      {"oversized", 0x81, std::string(64 * 1024, ' '), 1009, "65536 bytes"},
      {"fragmented", 0x01, R"({"op":)", 1003, "fragmented"},
      {"reserved opcode", 0x83, "x", 1002, "opcode 3"},
      {"reserved bit", 0xc1, "{}", 1002, "reserved bits"},
      {"continuation", 0x80, "x", 1002, "continuation"},
      // A garbage frame: RSV bits and opcode 3, masked, 5 bytes.
      {"garbage", 0,
       std::string("\xf3\x85\x11\x22\x33\x44\xde\xad\xbe\xef\x00", 11), 1002,
       "reserved bits"},
  };
  for (const BadInput& input : inputs) {
    SCOPED_TRACE(input.name);
    WsClient bad(server->web_port());
    ASSERT_TRUE(bad.connected());
    ASSERT_TRUE(input.bits == 0 ? bad.SendRaw(input.payload)
                                : bad.SendFrame(input.bits, input.payload));
    std::optional<WsMessage> close = bad.ReadUntilClose(10);
    ASSERT_TRUE(close.has_value());
    EXPECT_EQ(close->close_code(), input.code);
    EXPECT_THAT(close->close_reason(), HasSubstr(input.reason));
    EXPECT_LE(close->payload.size(), 125u);
    // Then the server hangs up.
    EXPECT_FALSE(bad.Read().has_value());
  }
  {
    SCOPED_TRACE("a second request");
    WsClient twice(server->web_port());
    ASSERT_TRUE(twice.connected());
    ASSERT_TRUE(twice.SendText(R"({"op":"list","interval_s":60})"));
    std::optional<WsMessage> list = twice.Read();
    ASSERT_TRUE(list.has_value());
    EXPECT_EQ(list->opcode, 1);
    ASSERT_TRUE(twice.SendText(R"({"op":"list"})"));
    std::optional<WsMessage> close = twice.ReadUntilClose(10);
    ASSERT_TRUE(close.has_value());
    EXPECT_EQ(close->close_code(), 1008);
    EXPECT_THAT(close->close_reason(), HasSubstr("one request"));
  }

  ASSERT_TRUE(publisher.Send(clip.frames, half,
                             static_cast<int>(clip.frames.rows()) - half));
  ASSERT_TRUE(publisher.Finish().ok());
  const WsReceived received = ReadSession(good);
  size_t frames = 0;
  for (const WsFrames& packet : received.packets)
    frames += packet.sequences.size();
  EXPECT_EQ(frames, static_cast<size_t>(clip.frames.rows()));
  ASSERT_TRUE(received.close.has_value());
  EXPECT_EQ(received.close->close_code(), 1000);
}

TEST(WebEndpointTest, StatsAreThoseOfGetStreamStats) {
  const motion::Clip clip = LoadTestClip();
  auto server = testing::StartServer(WebConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Publisher publisher(stub.get(), testing::Header("s", clip, {2000, 8000}));
  ASSERT_TRUE(WaitForStream(stub.get(), "s"));
  ASSERT_TRUE(publisher.SendAll(clip.frames, 10));
  ASSERT_TRUE(
      testing::WaitForStats(stub.get(), "s", [&](const v1::StreamStats& s) {
        return s.frames_ingested() == static_cast<uint64_t>(clip.frames.rows());
      }));
  WsClient client(server->web_port());
  ASSERT_TRUE(client.connected());
  ASSERT_TRUE(
      client.SendText(R"({"op":"stats","stream":"s","interval_s":0.2})"));
  std::optional<WsMessage> message = client.Read();
  ASSERT_TRUE(message.has_value());
  ASSERT_EQ(message->opcode, 1);
  const json stats = json::parse(message->payload);
  v1::StreamStats expected;
  ASSERT_TRUE(testing::GetStats(stub.get(), "s", &expected).ok());
  EXPECT_EQ(stats["type"], "stats");
  EXPECT_EQ(stats["stream"], "s");
  EXPECT_EQ(stats["frames_ingested"].get<uint64_t>(),
            expected.frames_ingested());
  ASSERT_EQ(stats["tiers"].size(), static_cast<size_t>(expected.tiers_size()));
  for (int t = 0; t < expected.tiers_size(); ++t) {
    const v1::TierStats& tier = expected.tiers(t);
    const json& got = stats["tiers"][t];
    EXPECT_EQ(got["bitrate_bps"].get<double>(), tier.bitrate_bps());
    EXPECT_EQ(got["measured_bitrate_bps"].get<double>(),
              tier.measured_bitrate_bps());
    EXPECT_GT(tier.measured_bitrate_bps(), 0);
    ASSERT_EQ(got["groups"].size(), static_cast<size_t>(tier.groups_size()));
    for (int g = 0; g < tier.groups_size(); ++g) {
      EXPECT_EQ(got["groups"][g]["group"], tier.groups(g).group());
      EXPECT_EQ(got["groups"][g]["psnr_db"].get<double>(),
                tier.groups(g).psnr_db());
      EXPECT_EQ(got["groups"][g]["vpsnr_db"].get<double>(),
                tier.groups(g).vpsnr_db());
    }
    EXPECT_EQ(got["all"]["vpsnr_db"].get<double>(), tier.all().vpsnr_db());
  }
  ASSERT_TRUE(publisher.Finish().ok());
  std::optional<WsMessage> close = client.ReadUntilClose(100);
  ASSERT_TRUE(close.has_value());
  EXPECT_EQ(close->close_code(), 1000);
}

TEST(WebEndpointTest, ListNamesEveryLiveStream) {
  const motion::Clip clip = LoadTestClip();
  auto server = testing::StartServer(WebConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Publisher a(stub.get(), testing::Header("a", clip, {1000, 4000}));
  Publisher b(stub.get(), testing::Header("b", clip));
  ASSERT_TRUE(WaitForStream(stub.get(), "a"));
  ASSERT_TRUE(WaitForStream(stub.get(), "b"));
  WsClient client(server->web_port());
  ASSERT_TRUE(client.connected());
  ASSERT_TRUE(client.SendText(R"({"op":"list","interval_s":0.1})"));
  for (int i = 0; i < 2; ++i) {  // the first, then the next interval's
    std::optional<WsMessage> message = client.Read();
    ASSERT_TRUE(message.has_value());
    const json list = json::parse(message->payload);
    EXPECT_EQ(list["type"], "list");
    ASSERT_EQ(list["streams"].size(), 2u);
    EXPECT_EQ(list["streams"][0]["name"], "a");
    EXPECT_EQ(list["streams"][1]["name"], "b");
    EXPECT_EQ(list["streams"][0]["sample_rate_hz"].get<double>(), 120.0);
    EXPECT_EQ(list["streams"][0]["num_joints"], clip.skeleton.num_joints());
    ASSERT_EQ(list["streams"][0]["tiers"].size(), 2u);
    EXPECT_EQ(list["streams"][0]["tiers"][1]["bitrate_bps"].get<double>(),
              4000);
    EXPECT_EQ(list["streams"][1]["tiers"].size(), 3u);  // the server default
  }
  client.Close();
  EXPECT_TRUE(a.Finish().ok());
  EXPECT_TRUE(b.Finish().ok());
}

TEST(WebEndpointTest, ServesTheViewerAndThreeJsFromTheBuildOutput) {
  auto server = testing::StartServer(WebConfig());
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(server->web_url(),
            "http://127.0.0.1:" + std::to_string(server->web_port()) + "/");
  const int port = server->web_port();
  EXPECT_THAT(testing::HttpGet(port, "/"), HasSubstr("viewer.js"));
  EXPECT_THAT(testing::HttpGet(port, "/viewer.js"), HasSubstr("WebSocket"));
  EXPECT_THAT(testing::HttpGet(port, "/vendor/three/build/three.module.js"),
              HasSubstr("REVISION"));
  EXPECT_THAT(testing::HttpGet(
                  port, "/vendor/three/examples/jsm/controls/OrbitControls.js"),
              HasSubstr("../../../build/three.module.js"));
  EXPECT_EQ(testing::HttpGet(port, "/no-such-file.html"), "");
}

TEST(WebEndpointTest, ShutdownClosesSessionsWithGoingAway) {
  auto server = testing::StartServer(WebConfig());
  ASSERT_NE(server, nullptr);
  WsClient waiting(server->web_port());
  WsClient list(server->web_port());
  ASSERT_TRUE(waiting.connected());
  ASSERT_TRUE(list.connected());
  ASSERT_TRUE(
      waiting.SendText(R"({"op":"subscribe","stream":"later","wait":true})"));
  ASSERT_TRUE(list.SendText(R"({"op":"list","interval_s":60})"));
  ASSERT_TRUE(list.Read().has_value());  // served, so both requests are in
  server->Shutdown();
  for (WsClient* client : {&waiting, &list}) {
    std::optional<WsMessage> close = client->ReadUntilClose(10);
    ASSERT_TRUE(close.has_value());
    EXPECT_EQ(close->close_code(), 1001);
    EXPECT_THAT(close->close_reason(), HasSubstr("shutting down"));
  }
}

TEST(WebEndpointTest, WebListenFlag) {
  for (const auto& [given, address] :
       std::vector<std::pair<std::string, std::string>>{
           {"8080", "127.0.0.1:8080"},
           {":0", "127.0.0.1:0"},
           {"0.0.0.0:9000", "0.0.0.0:9000"},
           {"[::1]:9000", "[::1]:9000"}}) {
    absl::StatusOr<std::string> normal = web::NormalizeListenAddress(given);
    ASSERT_TRUE(normal.ok()) << given << ": " << normal.status();
    EXPECT_EQ(*normal, address);
    ServerConfig config;
    CLI::App app;
    AddServerFlags(&app, &config);
    std::vector<std::string> args = {"--web-listen", given};
    std::reverse(args.begin(), args.end());
    EXPECT_NO_THROW(app.parse(args));
    EXPECT_EQ(config.web_listen, address);
  }
  for (const std::string bad :
       {"", "web", ":", "host:", ":65536", ":-1", "[]:80"}) {
    EXPECT_FALSE(web::NormalizeListenAddress(bad).ok()) << bad;
  }
  ServerConfig config;
  EXPECT_TRUE(config.web_listen.empty());  // off by default
  CLI::App app;
  AddServerFlags(&app, &config);
  std::vector<std::string> args = {"--web-listen", ":99999"};
  std::reverse(args.begin(), args.end());
  EXPECT_THROW(app.parse(args), CLI::ValidationError);
}

TEST(WebEndpointTest, ClosePayloadsAndCodes) {
  const std::string long_reason(200, 'a');
  std::string payload = web::ClosePayload(4404, long_reason);
  EXPECT_EQ(payload.size(), 125u);
  EXPECT_EQ(static_cast<unsigned char>(payload[0]), 4404 >> 8);
  EXPECT_EQ(static_cast<unsigned char>(payload[1]), 4404 & 0xff);
  // A two-byte character is never cut in half.
  std::string accents;
  for (int i = 0; i < 100; ++i) accents += "\xc3\xa9";
  payload = web::ClosePayload(1000, accents);
  EXPECT_EQ(payload.size(), 2u + 122u);
  EXPECT_EQ(web::CloseCodeForStatus(absl::OkStatus()), 1000);
  EXPECT_EQ(web::CloseCodeForStatus(absl::NotFoundError("")), 4404);
  EXPECT_EQ(web::CloseCodeForStatus(absl::InvalidArgumentError("")), 1008);
  EXPECT_EQ(web::CloseCodeForStatus(absl::UnavailableError("")), 1001);
  EXPECT_EQ(web::CloseCodeForStatus(absl::UnauthenticatedError("")), 4401);
  EXPECT_EQ(web::CloseCodeForStatus(absl::PermissionDeniedError("")), 4403);
  EXPECT_EQ(web::CloseCodeForStatus(absl::ResourceExhaustedError("")), 4429);
  EXPECT_EQ(web::CloseCodeForStatus(absl::InternalError("")), 1011);
}

}  // namespace
}  // namespace mocast::server

namespace mocast::server {
namespace {

// The authorize hook (WebOptions::authorize) sees each request with its
// token and closes the session with the status it returns.
TEST(WebEndpointTest, AuthorizeHookSeesTheTokenAndClosesWithItsStatus) {
  StreamHub hub{HubOptions()};
  StatsTicker ticker;
  ticker.Start();
  web::WebOptions options;
  options.listen = "127.0.0.1:0";
  options.authorize = [](const web::WebRequest& request) {
    if (request.token.empty()) return absl::UnauthenticatedError("no token");
    if (request.token != "let-me-in") {
      return absl::PermissionDeniedError("this token may not list streams");
    }
    return absl::OkStatus();
  };
  absl::StatusOr<std::unique_ptr<web::WebEndpoint>> endpoint =
      web::WebEndpoint::Start(options, &hub, &ticker);
  ASSERT_TRUE(endpoint.ok()) << endpoint.status();
  const int port = (*endpoint)->port();
  for (const auto& [request, code] : std::vector<std::pair<std::string, int>>{
           {R"({"op":"list"})", 4401},
           {R"({"op":"list","token":"guess"})", 4403}}) {
    WsClient client(port);
    ASSERT_TRUE(client.connected());
    ASSERT_TRUE(client.SendText(request));
    std::optional<WsMessage> close = client.ReadUntilClose(10);
    ASSERT_TRUE(close.has_value()) << request;
    EXPECT_EQ(close->close_code(), code) << request;
  }
  WsClient allowed(port);
  ASSERT_TRUE(allowed.connected());
  ASSERT_TRUE(allowed.SendText(R"({"op":"list","token":"let-me-in"})"));
  std::optional<WsMessage> list = allowed.Read();
  ASSERT_TRUE(list.has_value());
  EXPECT_EQ(list->opcode, 1);
  EXPECT_THAT(list->payload, HasSubstr("\"type\":\"list\""));
  allowed.Close();
  (*endpoint)->Stop();
  ticker.Stop();
}

// With --auth-tokens the viewer obeys the same tokens as the gRPC service:
// no or an unknown token closes with 4401, a stream not granted with 4403,
// and a list shows only the streams the token may subscribe to.
TEST(WebEndpointTest, AuthTokensGovernTheViewerAsTheyDoTheService) {
  const motion::Clip clip = LoadTestClip();
  testing::ScratchDir dir("web_auth");
  ServerConfig config = WebConfig();
  config.auth.tokens_file =
      dir.Write("tokens",
                "publisher-secret-0123456789 publish *\n"
                "room1-viewer-secret-0123456 subscribe room1/*\n"
                "admin-secret-0123456789abcd admin *\n");
  auto server = testing::StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub =
      testing::NewTokenStub(server->address(), "publisher-secret-0123456789");
  Publisher a(stub.get(), testing::Header("room1/a", clip));
  Publisher b(stub.get(), testing::Header("room2/b", clip));
  const int port = server->web_port();
  for (
      const auto& [request, code] : std::vector<std::pair<std::string, int>>{
          {R"({"op":"list"})", 4401},
          {R"({"op":"list","token":"guess-guess-guess-guess"})", 4401},
          {R"({"op":"subscribe","stream":"room2/b","token":"room1-viewer-secret-0123456"})",
           4403},
          {R"({"op":"stats","stream":"room2/b","token":"room1-viewer-secret-0123456"})",
           4403}}) {
    WsClient client(port);
    ASSERT_TRUE(client.connected());
    ASSERT_TRUE(client.SendText(request));
    std::optional<WsMessage> close = client.ReadUntilClose(10);
    ASSERT_TRUE(close.has_value()) << request;
    EXPECT_EQ(close->close_code(), code) << request;
  }
  // The list: room1/a only, once both streams are live.
  WsClient lister(port);
  ASSERT_TRUE(lister.connected());
  ASSERT_TRUE(lister.SendText(
      R"({"op":"list","interval_s":0.1,"token":"room1-viewer-secret-0123456"})"));
  bool listed_room1_only = false;
  for (int i = 0; i < 100 && !listed_room1_only; ++i) {
    std::optional<WsMessage> message = lister.Read();
    ASSERT_TRUE(message.has_value());
    const json list = json::parse(message->payload);
    ASSERT_EQ(list["type"], "list");
    for (const json& stream : list["streams"]) {
      EXPECT_NE(stream["name"], "room2/b");
    }
    listed_room1_only =
        list["streams"].size() == 1 && list["streams"][0]["name"] == "room1/a";
  }
  EXPECT_TRUE(listed_room1_only);
  lister.Close();
  // A granted stream is served.
  auto admin =
      testing::NewTokenStub(server->address(), "admin-secret-0123456789abcd");
  WsClient viewer(port);
  ASSERT_TRUE(viewer.connected());
  ASSERT_TRUE(viewer.SendText(
      R"({"op":"subscribe","stream":"room1/a","token":"room1-viewer-secret-0123456"})"));
  ASSERT_TRUE(testing::WaitForSubscribers(admin.get(), "room1/a", 1));
  ASSERT_TRUE(a.SendAll(clip.frames, 7));
  std::optional<WsMessage> start = viewer.Read();
  ASSERT_TRUE(start.has_value());
  ASSERT_EQ(start->opcode, 1);
  EXPECT_EQ(json::parse(start->payload)["type"], "start");
  std::optional<WsMessage> frames = viewer.Read();
  ASSERT_TRUE(frames.has_value());
  EXPECT_EQ(frames->opcode, 2);  // binary: decoded frames
  viewer.Close();
  EXPECT_TRUE(a.Finish().ok());
  EXPECT_TRUE(b.Finish().ok());
}

}  // namespace
}  // namespace mocast::server
