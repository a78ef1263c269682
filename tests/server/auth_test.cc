// Authentication and authorization: the token file (every malformed line
// named by its number, the sha256 form, globs), the Authorizer (bearer
// metadata, roles, reloads that end only the calls whose right they
// withdrew, the reject hook), the loopback rule of --listen, and the rules
// end to end on a MocastServer and on a real mocastd reloading on SIGHUP.
// No token ever shows in a message, a log or the metrics.
#include <signal.h>

#include <algorithm>
#include <cctype>
#include <future>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "server/auth_config.h"
#include "server/auth_tokens.h"
#include "server/authorizer.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using testing::Deadline;
using ::testing::HasSubstr;
using testing::LoadTestClip;
using ::testing::Not;
using testing::Publisher;
using testing::ScratchDir;
using testing::SubscribeTo;
using testing::Subscription;

// At least kMinTokenLength characters each.
const std::string kPublisher = "publisher-token-000001";
const std::string kSubscriber = "subscriber-token-00001";
const std::string kAdmin = "admin-token-0000000001";
const std::string kWatcher = "watcher-token-00000001";  // by its sha256

std::string Sha256Line(const std::string& token, const std::string& rest) {
  return absl::StrCat("sha256:", DigestHex(Sha256(token)), " ", rest, "\n");
}

// publish room1/*, subscribe room1/*, admin *, subscribe * (sha256 form).
std::string TokenFile() {
  return absl::StrCat("# mocast test tokens\n\n", kPublisher,
                      " publish room1/*\n", kSubscriber,
                      "\tsubscribe room1/*   # a trailing comment\n", kAdmin,
                      " admin *\n", Sha256Line(kWatcher, "subscribe *"));
}

// ---------------------------------------------------------------- tokens

TEST(TokenTableTest, ParsesGrantsCommentsBlankLinesAndTheSha256Form) {
  absl::StatusOr<TokenTable> table = TokenTable::Parse(TokenFile(), "tokens");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->size(), 4u);

  std::optional<Identity> publisher = table->Find(kPublisher);
  ASSERT_TRUE(publisher.has_value());
  EXPECT_TRUE(publisher->May(Role::kPublish, "room1/a"));
  EXPECT_FALSE(publisher->May(Role::kSubscribe, "room1/a"));
  EXPECT_FALSE(publisher->May(Role::kPublish, "room2/a"));
  EXPECT_EQ(publisher->digest(), Sha256(kPublisher));

  std::optional<Identity> watcher = table->Find(kWatcher);
  ASSERT_TRUE(watcher.has_value()) << "the sha256: line names the token";
  EXPECT_TRUE(watcher->May(Role::kSubscribe, "anything/at/all"));
  EXPECT_FALSE(watcher->May(Role::kPublish, "anything"));
  EXPECT_FALSE(table->Find("sha256:" + DigestHex(Sha256(kWatcher))))
      << "the digest itself is not a token";

  EXPECT_FALSE(table->Find("not-a-token-0000000000").has_value());
  EXPECT_FALSE(table->Find("").has_value());
  EXPECT_FALSE(table->Find(kPublisher + "x").has_value());
  EXPECT_FALSE(table->Find(kPublisher.substr(1)).has_value());
}

TEST(TokenTableTest, UppercaseHexAndCrLfLinesAreAccepted) {
  std::string hex = DigestHex(Sha256(kWatcher));
  for (char& c : hex) c = static_cast<char>(std::toupper(c));
  absl::StatusOr<TokenTable> table = TokenTable::Parse(
      absl::StrCat("sha256:", hex, " subscribe *\r\n"), "tokens");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_TRUE(table->Find(kWatcher).has_value());
}

TEST(TokenTableTest, GrantsOfOneTokenAddUp) {
  absl::StatusOr<TokenTable> table =
      TokenTable::Parse(absl::StrCat(kPublisher, " publish room1/*\n",
                                     kPublisher, " subscribe room2/*\n"),
                        "tokens");
  ASSERT_TRUE(table.ok()) << table.status();
  std::optional<Identity> identity = table->Find(kPublisher);
  ASSERT_TRUE(identity.has_value());
  EXPECT_EQ(identity->grants().size(), 2u);
  EXPECT_TRUE(identity->May(Role::kPublish, "room1/x"));
  EXPECT_TRUE(identity->May(Role::kSubscribe, "room2/x"));
  EXPECT_FALSE(identity->May(Role::kSubscribe, "room1/x"));
  EXPECT_FALSE(identity->May(Role::kPublish, "room2/x"));
}

TEST(TokenTableTest, AdminImpliesPublishAndSubscribeOnItsPatternOnly) {
  absl::StatusOr<TokenTable> table =
      TokenTable::Parse(absl::StrCat(kAdmin, " admin lab/*\n"), "tokens");
  ASSERT_TRUE(table.ok()) << table.status();
  std::optional<Identity> admin = table->Find(kAdmin);
  ASSERT_TRUE(admin.has_value());
  EXPECT_TRUE(admin->May(Role::kPublish, "lab/1"));
  EXPECT_TRUE(admin->May(Role::kSubscribe, "lab/1"));
  EXPECT_FALSE(admin->May(Role::kSubscribe, "home/1"));
}

TEST(TokenTableTest, EachMalformedLineStopsWithItsNumberAndNoSecret) {
  const std::string secret = "secret-never-shown-0001";
  struct Case {
    std::string line;
    std::string message;
  };
  const std::vector<Case> cases = {
      {secret + " publish", "expected SECRET ROLE PATTERN, found 2 fields"},
      {secret, "found 1 field"},
      {secret + " publish * extra", "found 4 fields"},
      {secret + " publisher *", "unknown role"},
      {"publish " + secret + " *", "fewer than 16"},  // fields out of order
      {secret + " PUBLISH *", "unknown role"},
      {"short publish *", "5 characters, fewer than 16"},
      {"sha256:abcd publish *", "64 hex digits"},
      {"sha256:" + std::string(64, 'g') + " publish *", "64 hex digits"},
      {"sha256:" + std::string(65, 'a') + " publish *", "64 hex digits"},
      {secret + "\x01 publish *", "not printable ASCII"},
      {secret + " subscribe room\x7f", "pattern has a character"},
  };
  for (const Case& c : cases) {
    // The bad line is line 4, after a comment, a good line and a blank one.
    const std::string text =
        absl::StrCat("# tokens\n", kAdmin, " admin *\n", "\n", c.line, "\n",
                     kPublisher, " publish *\n");
    absl::StatusOr<TokenTable> table = TokenTable::Parse(text, "FILE");
    ASSERT_FALSE(table.ok()) << c.line;
    EXPECT_EQ(table.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(table.status().message(), HasSubstr("FILE:4: ")) << c.line;
    EXPECT_THAT(table.status().message(), HasSubstr(c.message)) << c.line;
    EXPECT_THAT(table.status().message(), Not(HasSubstr(secret)));
    EXPECT_THAT(table.status().message(), Not(HasSubstr(kAdmin)));
  }
}

TEST(TokenTableTest, AFileWithoutGrantsIsRefused) {
  for (const std::string& text : {std::string(""), std::string("# only\n\n")}) {
    absl::StatusOr<TokenTable> table = TokenTable::Parse(text, "FILE");
    ASSERT_FALSE(table.ok());
    EXPECT_THAT(table.status().message(), HasSubstr("no token"));
  }
}

TEST(TokenTableTest, ReadFileNamesAMissingFile) {
  ScratchDir dir("auth");
  absl::StatusOr<TokenTable> missing = TokenTable::ReadFile(dir.File("absent"));
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("absent"));
  absl::StatusOr<TokenTable> read =
      TokenTable::ReadFile(dir.Write("tokens", TokenFile()));
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->size(), 4u);
}

TEST(Sha256Test, KnownDigests) {
  EXPECT_EQ(DigestHex(Sha256("")),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(DigestHex(Sha256("abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(GlobMatchTest, StarQuestionMarkAndLiterals) {
  EXPECT_TRUE(GlobMatch("*", "anything"));
  EXPECT_TRUE(GlobMatch("*", "a/b/c"));
  EXPECT_TRUE(GlobMatch("room1/*", "room1/a"));
  EXPECT_TRUE(GlobMatch("room1/*", "room1/a/b"));
  EXPECT_TRUE(GlobMatch("room1/*", "room1/"));
  EXPECT_FALSE(GlobMatch("room1/*", "room1"));
  EXPECT_FALSE(GlobMatch("room1/*", "room10/a"));
  EXPECT_FALSE(GlobMatch("room1/*", "xroom1/a"));
  EXPECT_TRUE(GlobMatch("exact", "exact"));
  EXPECT_FALSE(GlobMatch("exact", "exactly"));
  EXPECT_FALSE(GlobMatch("exact", "exac"));
  EXPECT_TRUE(GlobMatch("a?c", "abc"));
  EXPECT_FALSE(GlobMatch("a?c", "ac"));
  EXPECT_TRUE(GlobMatch("*/cam?", "lab/cam1"));
  EXPECT_TRUE(GlobMatch("a*b*c", "aXbYbZc"));
  EXPECT_FALSE(GlobMatch("a*b*c", "aXbYbZ"));
  EXPECT_TRUE(GlobMatch("**", ""));
  EXPECT_FALSE(GlobMatch("?", ""));
  // Backtracking stays bounded on a pathological pattern.
  EXPECT_FALSE(GlobMatch("*a*a*a*a*a*a*b", std::string(200, 'a')));
}

// ------------------------------------------------------------ authorizer

std::unique_ptr<Authorizer> NewAuthorizer(const std::string& text,
                                          const std::string& path = "") {
  absl::StatusOr<TokenTable> table = TokenTable::Parse(text, "tokens");
  EXPECT_TRUE(table.ok()) << table.status();
  return std::make_unique<Authorizer>(*std::move(table), path);
}

TokenTable Table(const std::string& text) {
  absl::StatusOr<TokenTable> table = TokenTable::Parse(text, "tokens");
  EXPECT_TRUE(table.ok()) << table.status();
  return table.ok() ? *std::move(table) : TokenTable();
}

TEST(AuthorizerTest, AuthenticateTakesExactlyOneBearerValue) {
  std::unique_ptr<Authorizer> authorizer = NewAuthorizer(TokenFile());
  std::vector<std::string> reasons;
  authorizer->set_on_reject(
      [&reasons](absl::string_view reason) { reasons.emplace_back(reason); });
  const std::string bearer = "Bearer " + kSubscriber;

  absl::StatusOr<Identity> ok = authorizer->Authenticate({bearer});
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->digest(), Sha256(kSubscriber));
  EXPECT_TRUE(authorizer->Authenticate({"bearer " + kSubscriber}).ok());
  EXPECT_TRUE(authorizer->Authenticate({"BEARER  " + kSubscriber}).ok());
  EXPECT_TRUE(reasons.empty());

  const std::vector<std::pair<std::vector<absl::string_view>, std::string>>
      refused = {
          {{}, "no token"},
          {{bearer, bearer}, "more than one"},
          {{kSubscriber}, "not `Bearer TOKEN`"},
          {{"Basic " + kSubscriber}, "not `Bearer TOKEN`"},
          {{"Bearer not-a-known-token-0000"}, "unknown token"},
          {{"Bearer "}, "unknown token"},
      };
  for (const auto& [values, message] : refused) {
    absl::StatusOr<Identity> identity = authorizer->Authenticate(values);
    ASSERT_FALSE(identity.ok()) << message;
    EXPECT_EQ(identity.status().code(), absl::StatusCode::kUnauthenticated);
    EXPECT_THAT(identity.status().message(), HasSubstr(message));
    EXPECT_THAT(identity.status().message(), Not(HasSubstr(kSubscriber)));
  }
  EXPECT_EQ(reasons,
            std::vector<std::string>(refused.size(), "unauthenticated"));
}

TEST(AuthorizerTest, PermitIsPermissionDeniedNamingRoleAndStream) {
  std::unique_ptr<Authorizer> authorizer = NewAuthorizer(TokenFile());
  std::vector<std::string> reasons;
  authorizer->set_on_reject(
      [&reasons](absl::string_view reason) { reasons.emplace_back(reason); });
  absl::StatusOr<Identity> subscriber =
      authorizer->Authenticate({"Bearer " + kSubscriber});
  ASSERT_TRUE(subscriber.ok());
  EXPECT_TRUE(
      authorizer->Permit(*subscriber, Role::kSubscribe, "room1/a").ok());
  const absl::Status publish =
      authorizer->Permit(*subscriber, Role::kPublish, "room1/a");
  EXPECT_EQ(publish.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_THAT(publish.message(),
              HasSubstr("may not publish stream \"room1/a\""));
  const absl::Status other =
      authorizer->Permit(*subscriber, Role::kSubscribe, "room2/a");
  EXPECT_EQ(other.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(reasons, std::vector<std::string>(2, "permission_denied"));
}

// A tracked call's end callback, recorded.
struct Ended {
  int calls = 0;
  absl::Status status;
  std::function<void(const absl::Status&)> Callback() {
    return [this](const absl::Status& s) {
      ++calls;
      status = s;
    };
  }
};

TEST(AuthorizerTest, ReplaceEndsOnlyTheCallsWhoseRightItWithdrew) {
  std::unique_ptr<Authorizer> authorizer = NewAuthorizer(TokenFile());
  std::vector<std::string> reasons;
  authorizer->set_on_reject(
      [&reasons](absl::string_view reason) { reasons.emplace_back(reason); });
  auto call = [&](const std::string& token) {
    absl::StatusOr<Identity> identity =
        authorizer->Authenticate({"Bearer " + token});
    EXPECT_TRUE(identity.ok()) << identity.status();
    return std::make_unique<CallAuth>(authorizer.get(), *std::move(identity));
  };
  Ended removed, narrowed, kept, publisher;
  std::unique_ptr<CallAuth> removed_call = call(kSubscriber);
  removed_call->Track(Role::kSubscribe, "room1/a", removed.Callback());
  std::unique_ptr<CallAuth> narrowed_call = call(kWatcher);
  narrowed_call->Track(Role::kSubscribe, "room2/a", narrowed.Callback());
  std::unique_ptr<CallAuth> kept_call = call(kWatcher);
  kept_call->Track(Role::kSubscribe, "room1/a", kept.Callback());
  std::unique_ptr<CallAuth> publisher_call = call(kPublisher);
  publisher_call->Track(Role::kPublish, "room1/a", publisher.Callback());
  EXPECT_EQ(authorizer->tracked_calls(), 4u);

  // kSubscriber removed; kWatcher only on room1/*; kPublisher unchanged.
  const size_t ended = authorizer->Replace(
      Table(absl::StrCat(kPublisher, " publish room1/*\n",
                         Sha256Line(kWatcher, "subscribe room1/*"))));
  EXPECT_EQ(ended, 2u);
  EXPECT_EQ(removed.calls, 1);
  EXPECT_EQ(removed.status.code(), absl::StatusCode::kUnauthenticated);
  EXPECT_THAT(removed.status.message(), HasSubstr("withdrawn"));
  EXPECT_EQ(removed_call->withdrawn().code(),
            absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(narrowed.calls, 1);
  EXPECT_EQ(narrowed.status.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(kept.calls, 0);
  EXPECT_TRUE(kept_call->withdrawn().ok());
  EXPECT_EQ(publisher.calls, 0);
  EXPECT_EQ(authorizer->tracked_calls(), 2u);
  EXPECT_EQ(reasons, std::vector<std::string>(2, "token_withdrawn"));

  // The same table again ends nothing; a call that is over is untracked.
  EXPECT_EQ(authorizer->Replace(
                Table(absl::StrCat(kPublisher, " publish room1/*\n",
                                   Sha256Line(kWatcher, "subscribe room1/*")))),
            0u);
  kept_call.reset();
  removed_call.reset();
  EXPECT_EQ(authorizer->tracked_calls(), 1u);
  EXPECT_EQ(removed.calls, 1);
}

TEST(AuthorizerTest, TrackAfterTheTokenWasRemovedEndsAtOnce) {
  std::unique_ptr<Authorizer> authorizer = NewAuthorizer(TokenFile());
  absl::StatusOr<Identity> identity =
      authorizer->Authenticate({"Bearer " + kSubscriber});
  ASSERT_TRUE(identity.ok());
  authorizer->Replace(Table(absl::StrCat(kAdmin, " admin *\n")));
  CallAuth call(authorizer.get(), *std::move(identity));
  Ended ended;
  call.Track(Role::kSubscribe, "room1/a", ended.Callback());
  EXPECT_EQ(ended.calls, 1);
  EXPECT_EQ(ended.status.code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(authorizer->tracked_calls(), 0u);
}

TEST(AuthorizerTest, ReloadReadsTheFileAndABadOneKeepsTheTokens) {
  ScratchDir dir("auth");
  const std::string path = dir.Write("tokens", TokenFile());
  absl::StatusOr<std::unique_ptr<Authorizer>> authorizer =
      Authorizer::FromFile(path);
  ASSERT_TRUE(authorizer.ok()) << authorizer.status();
  Authorizer& auth = **authorizer;
  EXPECT_TRUE(auth.Authenticate({"Bearer " + kSubscriber}).ok());

  dir.Write("tokens", absl::StrCat(kAdmin, " admin *\n"));
  absl::StatusOr<Authorizer::ReloadSummary> reloaded = auth.Reload();
  ASSERT_TRUE(reloaded.ok()) << reloaded.status();
  EXPECT_EQ(reloaded->grants, 1u);
  EXPECT_FALSE(auth.Authenticate({"Bearer " + kSubscriber}).ok());

  dir.Write("tokens",
            absl::StrCat(kAdmin, " admin *\n", kSubscriber, " subscribe\n"));
  absl::StatusOr<Authorizer::ReloadSummary> bad = auth.Reload();
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr(path + ":2: "));
  EXPECT_THAT(bad.status().message(), Not(HasSubstr(kSubscriber)));
  EXPECT_TRUE(auth.Authenticate({"Bearer " + kAdmin}).ok()) << "old tokens";
  EXPECT_FALSE(auth.Authenticate({"Bearer " + kSubscriber}).ok());

  std::filesystem::remove(path);
  EXPECT_EQ(auth.Reload().status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(auth.Authenticate({"Bearer " + kAdmin}).ok());
}

// ------------------------------------------------------------- --listen

TEST(AuthConfigTest, LoopbackHosts) {
  for (const char* listen :
       {"127.0.0.1:0", "127.1.2.3:50051", "[::1]:0", "localhost:0",
        "LOCALHOST:1", "unix:/tmp/mocast.sock", "ipv4:127.0.0.1:0"}) {
    EXPECT_TRUE(IsLoopbackListen(listen)) << listen;
  }
  for (const char* listen :
       {"0.0.0.0:50051", "[::]:0", "192.168.1.10:0", "128.0.0.1:0",
        "example.org:50051", "[::ffff:127.0.0.1]:0", ":50051"}) {
    EXPECT_FALSE(IsLoopbackListen(listen)) << listen;
  }
}

TEST(AuthConfigTest, RemoteListenNeedsTokensOrTheInsecureFlag) {
  AuthConfig config;
  const absl::Status refused = ValidateAuthConfig(config, "0.0.0.0:50051");
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.message(), HasSubstr("--insecure-allow-remote"));
  EXPECT_THAT(refused.message(), HasSubstr("--auth-tokens"));
  EXPECT_TRUE(ValidateAuthConfig(config, "127.0.0.1:50051").ok());
  EXPECT_TRUE(AuthWarnings(config, "127.0.0.1:50051").empty());

  config.insecure_allow_remote = true;
  EXPECT_TRUE(ValidateAuthConfig(config, "0.0.0.0:50051").ok());
  ASSERT_EQ(AuthWarnings(config, "0.0.0.0:50051").size(), 1u);
  EXPECT_THAT(AuthWarnings(config, "0.0.0.0:50051")[0],
              HasSubstr("without a token"));

  config.insecure_allow_remote = false;
  config.tokens_file = "tokens";
  EXPECT_TRUE(ValidateAuthConfig(config, "0.0.0.0:50051").ok());
  ASSERT_EQ(AuthWarnings(config, "0.0.0.0:50051").size(), 1u);
  EXPECT_THAT(AuthWarnings(config, "0.0.0.0:50051")[0], HasSubstr("plaintext"));
  config.tls_cert_file = "cert";
  config.tls_key_file = "key";
  EXPECT_TRUE(AuthWarnings(config, "0.0.0.0:50051").empty());
}

TEST(AuthConfigTest, TlsFlagsGoTogether) {
  AuthConfig config;
  config.tls_cert_file = "cert";
  EXPECT_THAT(ValidateAuthConfig(config, "127.0.0.1:0").message(),
              HasSubstr("--tls-cert and --tls-key"));
  config.tls_cert_file.clear();
  config.tls_key_file = "key";
  EXPECT_FALSE(ValidateAuthConfig(config, "127.0.0.1:0").ok());
  config.tls_key_file.clear();
  config.tls_client_ca_file = "ca";
  EXPECT_THAT(ValidateAuthConfig(config, "127.0.0.1:0").message(),
              HasSubstr("--tls-client-ca needs"));
}

// ------------------------------------------------------ on a MocastServer

grpc::Status ListStreams(v1::MotionService::Stub* stub,
                         std::vector<std::string>* names) {
  grpc::ClientContext context;
  context.set_deadline(Deadline(10));
  v1::ListStreamsResponse response;
  grpc::Status status = stub->ListStreams(&context, {}, &response);
  names->clear();
  for (const v1::StreamStats& s : response.streams()) {
    names->push_back(s.stream());
  }
  return status;
}

// The status of a WatchStats call after its first message (or its end).
grpc::Status WatchOnce(v1::MotionService::Stub* stub,
                       const std::string& stream) {
  grpc::ClientContext context;
  context.set_deadline(Deadline(20));
  v1::WatchStatsRequest request;
  request.set_stream(stream);
  auto reader = stub->WatchStats(&context, request);
  v1::StreamStats stats;
  if (reader->Read(&stats)) {
    context.TryCancel();
    reader->Finish();
    return grpc::Status::OK;
  }
  return reader->Finish();
}

class AuthServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<ScratchDir>("auth");
    ServerConfig config = testing::LoopbackConfig(/*with_metrics=*/true);
    config.auth.tokens_file = dir_->Write("tokens", TokenFile());
    server_ = testing::StartServer(config);
    ASSERT_NE(server_, nullptr);
    server_->authorizer()->set_on_reject([this](absl::string_view reason) {
      absl::MutexLock lock(&mu_);
      reasons_.emplace_back(reason);
    });
    admin_ = Stub(kAdmin);
  }

  std::unique_ptr<v1::MotionService::Stub> Stub(const std::string& token) {
    return testing::NewTokenStub(server_->address(), token);
  }

  std::vector<std::string> reasons() {
    absl::MutexLock lock(&mu_);
    return reasons_;
  }

  std::unique_ptr<ScratchDir> dir_;
  std::unique_ptr<MocastServer> server_;
  std::unique_ptr<v1::MotionService::Stub> admin_;
  absl::Mutex mu_;
  std::vector<std::string> reasons_ ABSL_GUARDED_BY(mu_);
};

TEST_F(AuthServerTest, NoOrUnknownTokenIsUnauthenticatedOnEveryMethod) {
  const motion::Clip clip = LoadTestClip();
  Publisher live(admin_.get(), testing::Header("room1/live", clip));
  ASSERT_TRUE(live.Send(clip.frames, 0, 10));
  ASSERT_TRUE(testing::WaitForStats(
      admin_.get(), "room1/live",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 10; }));

  for (const std::string& token :
       {std::string(), std::string("unknown-token-0000000"),
        std::string("x")}) {
    SCOPED_TRACE(token.empty() ? "no token" : token);
    auto stub = Stub(token);
    Publisher publisher(stub.get(), testing::Header("room1/a", clip));
    publisher.Send(clip.frames, 0, 10);
    EXPECT_EQ(publisher.Finish().error_code(),
              grpc::StatusCode::UNAUTHENTICATED);

    Subscription subscription(stub.get(), SubscribeTo("room1/live", 0));
    const grpc::Status subscribed = subscription.Wait().status;
    EXPECT_EQ(subscribed.error_code(), grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_TRUE(subscription.Wait().messages.empty());

    std::vector<std::string> names;
    EXPECT_EQ(ListStreams(stub.get(), &names).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_TRUE(names.empty());
    v1::StreamStats stats;
    EXPECT_EQ(testing::GetStats(stub.get(), "room1/live", &stats).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_EQ(WatchOnce(stub.get(), "room1/live").error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  // Nothing was published by the refused calls.
  std::vector<std::string> names;
  ASSERT_TRUE(ListStreams(admin_.get(), &names).ok());
  EXPECT_THAT(names, ::testing::ElementsAre("room1/live"));
  EXPECT_EQ(reasons(), std::vector<std::string>(15, "unauthenticated"));
  EXPECT_TRUE(live.Finish().ok());
}

TEST_F(AuthServerTest, ARoleOrStreamNotGrantedIsPermissionDenied) {
  const motion::Clip clip = LoadTestClip();
  auto publisher_stub = Stub(kPublisher);
  auto subscriber_stub = Stub(kSubscriber);

  // Waits for the stream, so that it gets every packet from the first.
  Subscription allowed(subscriber_stub.get(), SubscribeTo("room1/a", 0));

  // The publisher may publish room1/*, not room2/x; the subscriber may not
  // publish at all.
  Publisher room1(publisher_stub.get(), testing::Header("room1/a", clip));
  ASSERT_TRUE(room1.Send(clip.frames, 0, 10));
  Publisher room2(publisher_stub.get(), testing::Header("room2/x", clip));
  room2.Send(clip.frames, 0, 10);
  const grpc::Status room2_status = room2.Finish();
  EXPECT_EQ(room2_status.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_THAT(room2_status.error_message(),
              HasSubstr("may not publish stream \"room2/x\""));
  Publisher by_subscriber(subscriber_stub.get(),
                          testing::Header("room1/b", clip));
  by_subscriber.Send(clip.frames, 0, 10);
  EXPECT_EQ(by_subscriber.Finish().error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  // An admin publishes anywhere.
  Publisher anywhere(admin_.get(), testing::Header("lab/z", clip));
  ASSERT_TRUE(anywhere.Send(clip.frames, 0, 10));
  ASSERT_TRUE(testing::WaitForStats(
      admin_.get(), "lab/z",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 10; }));

  // Subscribe and stats need subscribe on the stream.
  Subscription denied(publisher_stub.get(), SubscribeTo("room1/a", 0));
  EXPECT_EQ(denied.Wait().status.error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  Subscription elsewhere(subscriber_stub.get(), SubscribeTo("lab/z", 0));
  EXPECT_EQ(elsewhere.Wait().status.error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  v1::StreamStats stats;
  EXPECT_EQ(
      testing::GetStats(subscriber_stub.get(), "lab/z", &stats).error_code(),
      grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(testing::GetStats(subscriber_stub.get(), "room2/absent", &stats)
                .error_code(),
            grpc::StatusCode::PERMISSION_DENIED)
      << "refused before the lookup";
  EXPECT_EQ(testing::GetStats(subscriber_stub.get(), "room1/absent", &stats)
                .error_code(),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_TRUE(testing::WaitForStats(
      subscriber_stub.get(), "room1/a",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 10; }));
  EXPECT_EQ(WatchOnce(subscriber_stub.get(), "lab/z").error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(WatchOnce(subscriber_stub.get(), "room1/a").ok());
  EXPECT_EQ(WatchOnce(publisher_stub.get(), "room1/a").error_code(),
            grpc::StatusCode::PERMISSION_DENIED);

  // The permitted subscriber receives what is published.
  ASSERT_TRUE(room1.Send(clip.frames, 10, 20));
  EXPECT_TRUE(room1.Finish().ok());
  const testing::Received& received = allowed.Wait();
  EXPECT_TRUE(received.status.ok()) << received.status.error_message();
  EXPECT_EQ(received.packets().size(), 30u);
  EXPECT_TRUE(anywhere.Finish().ok());

  const std::vector<std::string> rejected = reasons();
  EXPECT_EQ(std::count(rejected.begin(), rejected.end(), "permission_denied"),
            8);
}

TEST_F(AuthServerTest, ListStreamsShowsOnlyTheStreamsTheTokenMaySubscribeTo) {
  const motion::Clip clip = LoadTestClip();
  std::vector<std::unique_ptr<Publisher>> publishers;
  for (const char* name : {"room1/a", "room1/b", "room2/a", "lab"}) {
    publishers.push_back(
        std::make_unique<Publisher>(admin_.get(), testing::Header(name, clip)));
    ASSERT_TRUE(publishers.back()->Send(clip.frames, 0, 5));
  }
  std::vector<std::string> names;
  for (int i = 0; i < 2000; ++i) {
    ASSERT_TRUE(ListStreams(admin_.get(), &names).ok());
    if (names.size() == 4) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_THAT(names, ::testing::UnorderedElementsAre("room1/a", "room1/b",
                                                     "room2/a", "lab"));
  auto subscriber = Stub(kSubscriber);
  ASSERT_TRUE(ListStreams(subscriber.get(), &names).ok());
  EXPECT_THAT(names, ::testing::UnorderedElementsAre("room1/a", "room1/b"));
  auto publisher = Stub(kPublisher);
  ASSERT_TRUE(ListStreams(publisher.get(), &names).ok());
  EXPECT_TRUE(names.empty()) << "publish grants no reading";
  auto watcher = Stub(kWatcher);
  ASSERT_TRUE(ListStreams(watcher.get(), &names).ok());
  EXPECT_EQ(names.size(), 4u);
  for (auto& p : publishers) EXPECT_TRUE(p->Finish().ok());
}

// grpc.health.v1.Health/Check without a token.
grpc::Status HealthCheck(const std::string& address) {
  grpc::GenericStub stub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(Deadline(10));
  grpc::Slice empty("");
  const grpc::ByteBuffer request(&empty, 1);
  grpc::ByteBuffer response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, "/grpc.health.v1.Health/Check", grpc::StubOptions(),
                 &request, &response,
                 [&done](grpc::Status s) { done.set_value(s); });
  return done.get_future().get();
}

// ServerReflectionInfo list_services without a token: its status.
class ReflectionCall
    : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  explicit ReflectionCall(grpc::GenericStub* stub) {
    context_.set_deadline(Deadline(10));
    stub->PrepareBidiStreamingCall(
        &context_,
        "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
        grpc::StubOptions(), this);
    grpc::Slice list(std::string("\x3a\x00", 2));  // list_services = ""
    request_ = grpc::ByteBuffer(&list, 1);
    StartWrite(&request_);
    StartRead(&response_);
    StartCall();
  }
  void OnWriteDone(bool ok) override {
    if (ok) StartWritesDone();
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    ++responses_;
    StartRead(&response_);
  }
  void OnDone(const grpc::Status& status) override { done_.set_value(status); }
  grpc::Status Wait() { return done_.get_future().get(); }
  int responses() const { return responses_; }

 private:
  grpc::ClientContext context_;
  grpc::ByteBuffer request_;
  grpc::ByteBuffer response_;
  int responses_ = 0;
  std::promise<grpc::Status> done_;
};

TEST_F(AuthServerTest, HealthAndReflectionStayOpen) {
  const grpc::Status health = HealthCheck(server_->address());
  EXPECT_TRUE(health.ok()) << health.error_message();
  grpc::GenericStub stub(grpc::CreateChannel(
      server_->address(), grpc::InsecureChannelCredentials()));
  ReflectionCall reflection(&stub);
  const grpc::Status status = reflection.Wait();
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(reflection.responses(), 1);
}

TEST_F(AuthServerTest, AReloadEndsTheCallsOfRemovedTokensOnly) {
  const motion::Clip clip = LoadTestClip();
  auto publisher_stub = Stub(kPublisher);
  auto subscriber_stub = Stub(kSubscriber);
  auto watcher_stub = Stub(kWatcher);
  // A second publish token, removed below with the subscriber's.
  const std::string doomed = "doomed-publisher-00001";
  dir_->Write("tokens", TokenFile() + doomed + " publish room9/*\n");
  ASSERT_TRUE(server_->ReloadAuthTokens().ok());
  auto doomed_stub = Stub(doomed);

  Publisher publisher(publisher_stub.get(), testing::Header("room1/a", clip));
  Publisher doomed_publisher(doomed_stub.get(),
                             testing::Header("room9/x", clip));
  Subscription removed(subscriber_stub.get(), SubscribeTo("room1/a", 0));
  Subscription kept(watcher_stub.get(), SubscribeTo("room1/a", 0));
  Subscription of_doomed(watcher_stub.get(), SubscribeTo("room9/x", 0));
  grpc::ClientContext watch_context;
  watch_context.set_deadline(Deadline(60));
  v1::WatchStatsRequest watch_request;
  watch_request.set_stream("room1/a");
  watch_request.set_interval_s(0.1);
  auto watch = subscriber_stub->WatchStats(&watch_context, watch_request);
  ASSERT_TRUE(testing::WaitForSubscribers(admin_.get(), "room1/a", 2));
  ASSERT_TRUE(testing::WaitForSubscribers(admin_.get(), "room9/x", 1));
  ASSERT_TRUE(publisher.Send(clip.frames, 0, 50));
  ASSERT_TRUE(doomed_publisher.Send(clip.frames, 0, 50));
  v1::StreamStats first;
  ASSERT_TRUE(watch->Read(&first));
  ASSERT_TRUE(testing::WaitForStats(
      admin_.get(), "room9/x",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 50; }));

  // The subscriber's and the doomed publisher's tokens go.
  dir_->Write("tokens",
              absl::StrCat(kPublisher, " publish room1/*\n", kAdmin,
                           " admin *\n", Sha256Line(kWatcher, "subscribe *")));
  absl::StatusOr<Authorizer::ReloadSummary> reloaded =
      server_->ReloadAuthTokens();
  ASSERT_TRUE(reloaded.ok()) << reloaded.status();
  EXPECT_EQ(reloaded->grants, 3u);
  EXPECT_EQ(reloaded->calls_ended, 3u);  // subscription, watch, publisher

  const testing::Received& gone = removed.Wait();
  EXPECT_EQ(gone.status.error_code(), grpc::StatusCode::UNAUTHENTICATED)
      << gone.status.error_message();
  v1::StreamStats stats;
  for (int i = 0; i < 1000 && watch->Read(&stats); ++i) {
  }
  EXPECT_EQ(watch->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);

  // The doomed publisher's next message ends its call UNAUTHENTICATED; its
  // subscribers see the stream end.
  doomed_publisher.Send(clip.frames, 50, 10);
  EXPECT_EQ(doomed_publisher.Finish().error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  const testing::Received& doomed_received = of_doomed.Wait();
  EXPECT_EQ(doomed_received.status.error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_THAT(doomed_received.status.error_message(),
              HasSubstr("publisher's token was withdrawn"));
  EXPECT_EQ(doomed_received.packets().size(), 50u);

  // The other token's subscriber keeps receiving.
  ASSERT_TRUE(publisher.Send(clip.frames, 50, 50));
  EXPECT_TRUE(publisher.Finish().ok());
  const testing::Received& still = kept.Wait();
  EXPECT_TRUE(still.status.ok()) << still.status.error_message();
  EXPECT_EQ(still.packets().size(), 100u);

  // The removed token is refused from now on.
  std::vector<std::string> names;
  EXPECT_EQ(ListStreams(subscriber_stub.get(), &names).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  const std::vector<std::string> rejected = reasons();
  EXPECT_EQ(std::count(rejected.begin(), rejected.end(), "token_withdrawn"), 3);
}

TEST_F(AuthServerTest, TokensAreNeitherInMetricsNorInMessages) {
  const motion::Clip clip = LoadTestClip();
  auto publisher_stub = Stub(kPublisher);
  Publisher publisher(publisher_stub.get(), testing::Header("room1/m", clip));
  ASSERT_TRUE(publisher.Send(clip.frames, 0, 10));
  Publisher refused(publisher_stub.get(), testing::Header("room2/m", clip));
  refused.Send(clip.frames, 0, 10);
  const grpc::Status refused_status = refused.Finish();
  auto unknown = Stub("unknown-token-secret-01");
  Subscription unknown_sub(unknown.get(), SubscribeTo("room1/m", 0));
  const grpc::Status unknown_status = unknown_sub.Wait().status;
  ASSERT_TRUE(testing::WaitForStats(
      admin_.get(), "room1/m",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 10; }));

  const std::string metrics =
      testing::HttpGet(server_->metrics_port(), "/metrics");
  ASSERT_THAT(metrics, HasSubstr("room1/m"));
  for (const std::string& token : {kPublisher, kSubscriber, kAdmin, kWatcher,
                                   std::string("unknown-token-secret-01")}) {
    EXPECT_THAT(metrics, Not(HasSubstr(token)));
    EXPECT_THAT(metrics, Not(HasSubstr(DigestHex(Sha256(token)))));
    EXPECT_THAT(refused_status.error_message(), Not(HasSubstr(token)));
    EXPECT_THAT(unknown_status.error_message(), Not(HasSubstr(token)));
  }
  EXPECT_TRUE(publisher.Finish().ok());
}

TEST(AuthServerStartTest, AMalformedTokenFileStopsTheStartNamingItsLine) {
  ScratchDir dir("auth");
  ServerConfig config = testing::LoopbackConfig();
  config.auth.tokens_file = dir.Write(
      "tokens",
      absl::StrCat(kAdmin, " admin *\n# two\n", kPublisher, " root *\n"));
  absl::StatusOr<std::unique_ptr<MocastServer>> server =
      MocastServer::Start(config);
  ASSERT_FALSE(server.ok());
  EXPECT_EQ(server.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(server.status().message(),
              HasSubstr(config.auth.tokens_file + ":3: unknown role"));
  config.auth.tokens_file = dir.File("absent");
  EXPECT_EQ(MocastServer::Start(config).status().code(),
            absl::StatusCode::kNotFound);
}

TEST(AuthServerStartTest, WithoutTokensEveryCallIsLetIn) {
  std::unique_ptr<MocastServer> server =
      testing::StartServer(testing::LoopbackConfig());
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(server->authorizer(), nullptr);
  EXPECT_EQ(server->ReloadAuthTokens().status().code(),
            absl::StatusCode::kFailedPrecondition);
  auto stub = testing::NewStub(server->address());
  std::vector<std::string> names;
  EXPECT_TRUE(ListStreams(stub.get(), &names).ok());
  auto with_token = testing::NewTokenStub(server->address(), kAdmin);
  EXPECT_TRUE(ListStreams(with_token.get(), &names).ok());
}

// --------------------------------------------------------- a real mocastd

class MocastdAuthTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(testing::MocastdProcess::Binary())) {
      GTEST_SKIP() << testing::MocastdProcess::Binary() << " is not built";
    }
  }
};

TEST_F(MocastdAuthTest, SighupReloadEndsARemovedTokensSubscriberOnly) {
  ScratchDir dir("auth");
  const std::string tokens = dir.Write("tokens", TokenFile());
  testing::MocastdProcess daemon(
      dir, {"--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0",
            "--subscriber-queue", "60", "--auth-tokens", tokens});
  const std::string address = daemon.WaitForAddress();
  ASSERT_FALSE(address.empty()) << daemon.stderr_text();

  const motion::Clip clip = LoadTestClip();
  auto admin = testing::NewTokenStub(address, kAdmin);
  auto subscriber_stub = testing::NewTokenStub(address, kSubscriber);
  auto watcher_stub = testing::NewTokenStub(address, kWatcher);
  auto publisher_stub = testing::NewTokenStub(address, kPublisher);
  Publisher publisher(publisher_stub.get(), testing::Header("room1/a", clip));
  Subscription removed(subscriber_stub.get(), SubscribeTo("room1/a", 0));
  Subscription kept(watcher_stub.get(), SubscribeTo("room1/a", 0));
  ASSERT_TRUE(testing::WaitForSubscribers(admin.get(), "room1/a", 2));
  ASSERT_TRUE(publisher.Send(clip.frames, 0, 100));
  ASSERT_TRUE(testing::WaitForStats(
      admin.get(), "room1/a",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 100; }));

  // The subscriber's token leaves the file.
  dir.Write("tokens",
            absl::StrCat(kPublisher, " publish room1/*\n", kAdmin, " admin *\n",
                         Sha256Line(kWatcher, "subscribe *")));
  daemon.Signal(SIGHUP);
  ASSERT_TRUE(daemon.WaitForText(
      false, "reloaded the token file: grants 3, calls ended 1"))
      << daemon.stdout_text() << daemon.stderr_text();
  const testing::Received& gone = removed.Wait();
  EXPECT_EQ(gone.status.error_code(), grpc::StatusCode::UNAUTHENTICATED)
      << gone.status.error_message();
  EXPECT_LE(gone.packets().size(), 100u);

  // A bad file is refused with its line number; the tokens stay.
  const std::string bad_secret = "secret-in-a-bad-line-01";
  dir.Write("tokens",
            absl::StrCat(kAdmin, " admin *\n", bad_secret, " subscriber *\n"));
  daemon.Signal(SIGHUP);
  ASSERT_TRUE(daemon.WaitForText(true, tokens + ":2: unknown role"))
      << daemon.stderr_text();
  EXPECT_THAT(daemon.stderr_text(), HasSubstr("nothing changed"));

  // The metrics, while the stream is live.
  std::smatch metrics_line;
  const std::string out = daemon.stdout_text();
  ASSERT_TRUE(
      std::regex_search(out, metrics_line,
                        std::regex(R"(metrics on http://127\.0\.0\.1:(\d+))")));
  const std::string metrics =
      testing::HttpGet(std::stoi(metrics_line[1].str()), "/metrics");
  EXPECT_THAT(metrics, HasSubstr("room1/a"));

  // The other token's subscriber keeps receiving, after both reloads.
  ASSERT_TRUE(publisher.Send(clip.frames, 100, 100));
  EXPECT_TRUE(publisher.Finish().ok());
  const testing::Received& still = kept.Wait();
  EXPECT_TRUE(still.status.ok()) << still.status.error_message();
  EXPECT_EQ(still.packets().size(), 200u);
  Subscription again(subscriber_stub.get(), SubscribeTo("room1/a", 0));
  EXPECT_EQ(again.Wait().status.error_code(),
            grpc::StatusCode::UNAUTHENTICATED);

  daemon.Signal(SIGTERM);
  EXPECT_EQ(daemon.Wait(), 0);
  const std::string logs = daemon.stdout_text() + daemon.stderr_text();
  for (const std::string& token :
       {kPublisher, kSubscriber, kAdmin, kWatcher, bad_secret}) {
    EXPECT_THAT(logs, Not(HasSubstr(token)));
    EXPECT_THAT(metrics, Not(HasSubstr(token)));
  }
}

TEST_F(MocastdAuthTest, AMalformedTokenFileStopsTheStartNamingItsLine) {
  ScratchDir dir("auth");
  const std::string secret = "secret-on-a-bad-line-01";
  const std::string tokens =
      dir.Write("tokens", absl::StrCat("# comment\n\n", secret, " publish\n"));
  testing::MocastdProcess daemon(
      dir, {"--listen", "127.0.0.1:0", "--metrics-listen", "", "--auth-tokens",
            tokens});
  EXPECT_EQ(daemon.Wait(), 1);
  EXPECT_THAT(daemon.stderr_text(),
              HasSubstr(tokens + ":3: expected SECRET ROLE PATTERN"));
  EXPECT_THAT(daemon.stderr_text() + daemon.stdout_text(),
              Not(HasSubstr(secret)));
}

TEST_F(MocastdAuthTest, ARemoteListenAddressWithoutTokensIsRefused) {
  ScratchDir dir("auth");
  testing::MocastdProcess daemon(
      dir, {"--listen", "0.0.0.0:0", "--metrics-listen", ""});
  EXPECT_EQ(daemon.Wait(), 1);
  EXPECT_THAT(daemon.stderr_text(), HasSubstr("--insecure-allow-remote"));
  EXPECT_THAT(daemon.stdout_text(), Not(HasSubstr("listening")));
}

}  // namespace
}  // namespace mocast::server
