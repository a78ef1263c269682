// TLS and mutual TLS on a MocastServer, with a throw-away CA and
// certificates made by openssl at test time (tests/server/test_certs.h):
// a client that trusts the CA is served; a plaintext client, a client with
// another CA, and under mutual TLS a client without a certificate or with
// one from another CA all fail; tokens still apply over TLS; bad PEM files
// stop the start naming the flag.
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/auth_tls.h"
#include "tests/server/server_test_util.h"
#include "tests/server/test_certs.h"

namespace mocast::server {
namespace {

using testing::Deadline;
using ::testing::HasSubstr;
using testing::ScratchDir;

const std::string kToken = "tls-test-admin-token-01";

class TlsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<ScratchDir>("tls");
    certs_ = ::mocast::testing::MakeTestCerts(dir_->File(""));
    ASSERT_TRUE(certs_.error.empty()) << certs_.error;
  }

  // A server with TLS; `mutual`: client certificates from certs_.ca are
  // required; `tokens`: with the token file of kToken.
  std::unique_ptr<MocastServer> Start(bool mutual, bool tokens = false) {
    ServerConfig config = testing::LoopbackConfig();
    config.auth.tls_cert_file = certs_.server_cert;
    config.auth.tls_key_file = certs_.server_key;
    if (mutual) config.auth.tls_client_ca_file = certs_.ca;
    if (tokens) {
      config.auth.tokens_file = dir_->Write("tokens", kToken + " admin *\n");
    }
    return testing::StartServer(config);
  }

  // TLS credentials trusting `ca`, with the client key pair if given.
  std::shared_ptr<grpc::ChannelCredentials> Tls(const std::string& ca,
                                                const std::string& cert = "",
                                                const std::string& key = "") {
    grpc::SslCredentialsOptions options;
    options.pem_root_certs = testing::ReadWholeFile(ca);
    if (!cert.empty()) {
      options.pem_cert_chain = testing::ReadWholeFile(cert);
      options.pem_private_key = testing::ReadWholeFile(key);
    }
    return grpc::SslCredentials(options);
  }

  std::unique_ptr<ScratchDir> dir_;
  ::mocast::testing::TestCerts certs_;
};

// ListStreams over `credentials` (with `token` unless empty).
grpc::Status List(const std::string& address,
                  std::shared_ptr<grpc::ChannelCredentials> credentials,
                  const std::string& token = "") {
  auto stub = v1::MotionService::NewStub(
      testing::TokenChannel(address, token, std::move(credentials)));
  grpc::ClientContext context;
  context.set_deadline(Deadline(20));
  v1::ListStreamsResponse response;
  return stub->ListStreams(&context, {}, &response);
}

TEST_F(TlsTest, AClientTrustingTheCaIsServedOnIpAndName) {
  std::unique_ptr<MocastServer> server = Start(/*mutual=*/false);
  ASSERT_NE(server, nullptr);
  const grpc::Status by_ip = List(server->address(), Tls(certs_.ca));
  EXPECT_TRUE(by_ip.ok()) << by_ip.error_message();
  const grpc::Status by_name =
      List(absl::StrCat("localhost:", server->port()), Tls(certs_.ca));
  EXPECT_TRUE(by_name.ok()) << by_name.error_message();

  // A stream published and read over TLS.
  const motion::Clip clip = testing::LoadTestClip();
  auto stub = v1::MotionService::NewStub(
      grpc::CreateChannel(server->address(), Tls(certs_.ca)));
  testing::Subscription subscription(stub.get(),
                                     testing::SubscribeTo("tls", 0));
  testing::Publisher publisher(stub.get(), testing::Header("tls", clip));
  ASSERT_TRUE(testing::WaitForSubscribers(stub.get(), "tls", 1));
  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(40)));
  EXPECT_TRUE(publisher.Finish().ok());
  const testing::Received& received = subscription.Wait();
  EXPECT_TRUE(received.status.ok()) << received.status.error_message();
  EXPECT_EQ(received.packets().size(), 40u);
}

TEST_F(TlsTest, PlaintextAndAnotherCaFail) {
  std::unique_ptr<MocastServer> server = Start(/*mutual=*/false);
  ASSERT_NE(server, nullptr);
  const grpc::Status plaintext =
      List(server->address(), grpc::InsecureChannelCredentials());
  EXPECT_EQ(plaintext.error_code(), grpc::StatusCode::UNAVAILABLE)
      << plaintext.error_message();
  const grpc::Status other_ca = List(server->address(), Tls(certs_.other_ca));
  EXPECT_EQ(other_ca.error_code(), grpc::StatusCode::UNAVAILABLE)
      << other_ca.error_message();
}

TEST_F(TlsTest, MutualTlsNeedsAClientCertificateFromItsCa) {
  std::unique_ptr<MocastServer> server = Start(/*mutual=*/true);
  ASSERT_NE(server, nullptr);
  const grpc::Status with_cert = List(
      server->address(), Tls(certs_.ca, certs_.client_cert, certs_.client_key));
  EXPECT_TRUE(with_cert.ok()) << with_cert.error_message();
  const grpc::Status without_cert = List(server->address(), Tls(certs_.ca));
  EXPECT_EQ(without_cert.error_code(), grpc::StatusCode::UNAVAILABLE)
      << without_cert.error_message();
  const grpc::Status other_cert =
      List(server->address(),
           Tls(certs_.ca, certs_.other_client_cert, certs_.other_client_key));
  EXPECT_EQ(other_cert.error_code(), grpc::StatusCode::UNAVAILABLE)
      << other_cert.error_message();
  const grpc::Status plaintext =
      List(server->address(), grpc::InsecureChannelCredentials());
  EXPECT_EQ(plaintext.error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(TlsTest, TokensStillApplyOverTls) {
  std::unique_ptr<MocastServer> server =
      Start(/*mutual=*/false, /*tokens=*/true);
  ASSERT_NE(server, nullptr);
  const grpc::Status with_token =
      List(server->address(), Tls(certs_.ca), kToken);
  EXPECT_TRUE(with_token.ok()) << with_token.error_message();
  EXPECT_EQ(List(server->address(), Tls(certs_.ca)).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
}

TEST_F(TlsTest, BadPemFilesStopTheStartNamingTheFlag) {
  const std::string not_pem = dir_->Write("not.pem", "not a certificate\n");
  struct Case {
    std::string cert, key, client_ca;
    absl::StatusCode code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {certs_.server_cert, certs_.client_key, "",
       absl::StatusCode::kInvalidArgument, "is not the key of --tls-cert"},
      {not_pem, certs_.server_key, "", absl::StatusCode::kInvalidArgument,
       "--tls-cert " + not_pem + " holds no PEM certificate"},
      {certs_.server_cert, not_pem, "", absl::StatusCode::kInvalidArgument,
       "holds no PEM private key"},
      {dir_->File("absent.crt"), certs_.server_key, "",
       absl::StatusCode::kNotFound, "--tls-cert: cannot read"},
      {certs_.server_cert, certs_.server_key, not_pem,
       absl::StatusCode::kInvalidArgument, "--tls-client-ca"},
      {certs_.server_cert, certs_.server_key, dir_->File("absent-ca.crt"),
       absl::StatusCode::kNotFound, "--tls-client-ca: cannot read"},
  };
  for (const Case& c : cases) {
    ServerConfig config = testing::LoopbackConfig();
    config.auth.tls_cert_file = c.cert;
    config.auth.tls_key_file = c.key;
    config.auth.tls_client_ca_file = c.client_ca;
    absl::StatusOr<std::unique_ptr<MocastServer>> server =
        MocastServer::Start(config);
    ASSERT_FALSE(server.ok()) << c.message;
    EXPECT_EQ(server.status().code(), c.code) << server.status();
    EXPECT_THAT(server.status().message(), HasSubstr(c.message));
  }
}

}  // namespace
}  // namespace mocast::server
