// `mocast token new`, and the --token / MOCAST_TOKEN and --tls-* options of
// the network commands (streams, monitor, ingest, play) against a real
// mocastd started with the lines `token new` printed, with TLS and mutual
// TLS from throw-away certificates. No token shows in any output.
#include <fcntl.h>
#include <openssl/sha.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/run_mocast.h"
#include "tests/server/test_certs.h"

namespace mocast::client {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

const std::string kMocastd = std::string(MOCAST_BINARY_DIR) + "/server/mocastd";

std::string Sha256Hex(const std::string& text) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(),
         digest);
  return absl::BytesToHexString(
      absl::string_view(reinterpret_cast<const char*>(digest), sizeof digest));
}

// The lines of `mocast token new` that are not comments: the token, the
// sha256 line, the plain line.
std::vector<std::string> TokenLines(const std::string& out) {
  std::vector<std::string> lines;
  for (absl::string_view line : absl::StrSplit(out, '\n', absl::SkipEmpty())) {
    if (line[0] != '#') lines.emplace_back(line);
  }
  return lines;
}

// A new token for `role` on `pattern`; its three lines.
std::vector<std::string> NewToken(const std::filesystem::path& dir,
                                  const std::string& role,
                                  const std::string& pattern) {
  const RunResult run = RunMocast(
      "token new --role " + role + " --streams '" + pattern + "'", dir);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  std::vector<std::string> lines = TokenLines(run.out);
  EXPECT_EQ(lines.size(), 3u) << run.out;
  lines.resize(3);
  return lines;
}

TEST(TokenNewTest, PrintsAFreshTokenAndTheLinesToAdd) {
  const std::filesystem::path dir = TempDir("token");
  const std::vector<std::string> first = NewToken(dir, "subscribe", "room1/*");
  const std::string& token = first[0];
  // "mct_" and 32 bytes in unpadded base64url.
  EXPECT_TRUE(std::regex_match(token, std::regex("mct_[A-Za-z0-9_-]{43}")))
      << token;
  EXPECT_EQ(first[1], "sha256:" + Sha256Hex(token) + " subscribe room1/*");
  EXPECT_EQ(first[2], token + " subscribe room1/*");

  const std::vector<std::string> second = NewToken(dir, "admin", "*");
  EXPECT_NE(second[0], token);
  EXPECT_EQ(second[1], "sha256:" + Sha256Hex(second[0]) + " admin *");
  EXPECT_EQ(NewToken(dir, "publish", "lab/cam?")[1].substr(71),
            " publish lab/cam?");
}

TEST(TokenNewTest, RefusesABadRoleOrPattern) {
  const std::filesystem::path dir = TempDir("token");
  const RunResult role = RunMocast("token new --role root --streams '*'", dir);
  EXPECT_NE(role.exit_code, 0);
  EXPECT_THAT(role.err, HasSubstr("--role"));
  const RunResult no_pattern = RunMocast("token new --role publish", dir);
  EXPECT_NE(no_pattern.exit_code, 0);
  EXPECT_THAT(no_pattern.err, HasSubstr("--streams"));
  for (const char* pattern : {"''", "'#room'", "'a b'"}) {
    const RunResult bad = RunMocast(
        std::string("token new --role publish --streams ") + pattern, dir);
    EXPECT_EQ(bad.exit_code, 1) << pattern;
    EXPECT_THAT(bad.err, HasSubstr("--streams")) << pattern;
    EXPECT_EQ(bad.out, "") << pattern;
  }
  const RunResult no_verb = RunMocast("token", dir);
  EXPECT_NE(no_verb.exit_code, 0);
}

// mocastd as a child process with its output in files of `dir`; killed at
// the end of the scope.
class Mocastd {
 public:
  Mocastd(const std::filesystem::path& dir, std::vector<std::string> args)
      : out_((dir / "mocastd.out").string()),
        err_((dir / "mocastd.err").string()) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0600);
    args.insert(args.begin(), kMocastd);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, kMocastd.c_str(), &actions, nullptr, argv.data(),
                    ::environ) != 0) {
      pid_ = -1;
    }
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Mocastd() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Mocastd(const Mocastd&) = delete;
  Mocastd& operator=(const Mocastd&) = delete;

  // "127.0.0.1:PORT" once it listens (at most 30 s), or empty.
  std::string WaitForAddress() {
    const std::regex listening("mocastd listening on (\\S+)");
    for (int i = 0; i < 1500 && pid_ > 0; ++i) {
      std::smatch match;
      const std::string out = ReadFile(out_);
      if (std::regex_search(out, match, listening)) return match[1];
      if (waitpid(pid_, nullptr, WNOHANG) == pid_) {
        pid_ = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return "";
  }

  std::string output() const { return ReadFile(out_) + ReadFile(err_); }

 private:
  const std::string out_;
  const std::string err_;
  pid_t pid_ = -1;
};

class TokenCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kMocastd)) {
      GTEST_SKIP() << kMocastd << " is not built";
    }
  }
};

TEST_F(TokenCliTest, NetworkCommandsSendTheTokenFromTheFlagOrTheEnvironment) {
  const std::filesystem::path dir = TempDir("token");
  const std::vector<std::string> subscriber =
      NewToken(dir, "subscribe", "room1/*");
  const std::vector<std::string> publisher =
      NewToken(dir, "publish", "room1/*");
  const std::string tokens = (dir / "tokens").string();
  // The subscriber by its sha256 line, the publisher by its plain one.
  std::ofstream(tokens) << "# made by mocast token new\n"
                        << subscriber[1] << "\n"
                        << publisher[2] << "\n";
  Mocastd daemon(dir, {"--listen", "127.0.0.1:0", "--metrics-listen", "",
                       "--auth-tokens", tokens});
  const std::string address = daemon.WaitForAddress();
  ASSERT_FALSE(address.empty()) << daemon.output();
  const std::string server = " --server " + address;
  const std::string sub = " --token " + subscriber[0];
  const std::string pub = " --token " + publisher[0];
  std::vector<RunResult> runs;
  auto run = [&](const std::string& args) {
    runs.push_back(RunMocast(args, dir));
    return runs.back();
  };

  const RunResult none = run("streams" + server);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_THAT(none.err, HasSubstr("UNAUTHENTICATED"));
  EXPECT_THAT(none.err, HasSubstr("MOCAST_TOKEN"));
  const RunResult wrong = run("streams" + server + " --token mct_not-a-token");
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_THAT(wrong.err, HasSubstr("unknown token"));
  EXPECT_EQ(run("streams" + server + sub).exit_code, 0);

  ASSERT_EQ(setenv("MOCAST_TOKEN", subscriber[0].c_str(), 1), 0);
  const RunResult from_env = run("streams" + server);
  const RunResult monitor = run("monitor --once" + server);
  const RunResult play_missing =
      run("play --stream room1/none --frames 1" + server);
  ASSERT_EQ(setenv("MOCAST_TOKEN", publisher[0].c_str(), 1), 0);
  const RunResult ingest_from_env =
      run("ingest --stream room1/env --speed 0 --seconds 1 '" +
          std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh'" + server);
  unsetenv("MOCAST_TOKEN");
  EXPECT_EQ(from_env.exit_code, 0) << from_env.err;
  EXPECT_EQ(monitor.exit_code, 0) << monitor.err;
  EXPECT_EQ(play_missing.exit_code, 1);
  EXPECT_THAT(play_missing.err, HasSubstr("NOT_FOUND")) << "past the gate";
  EXPECT_EQ(ingest_from_env.exit_code, 0) << ingest_from_env.err;
  EXPECT_THAT(ingest_from_env.out, HasSubstr("accepted by the server"));

  // Each role on its own.
  const std::string clip =
      " '" + std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh'";
  const RunResult ingest_denied =
      run("ingest --stream room1/x --speed 0" + clip + server + sub);
  EXPECT_EQ(ingest_denied.exit_code, 1);
  EXPECT_THAT(ingest_denied.err, HasSubstr("PERMISSION_DENIED"));
  const RunResult ingest_elsewhere =
      run("ingest --stream room2/x --speed 0" + clip + server + pub);
  EXPECT_EQ(ingest_elsewhere.exit_code, 1);
  EXPECT_THAT(ingest_elsewhere.err, HasSubstr("PERMISSION_DENIED"));
  const RunResult play_denied =
      run("play --stream room1/none --frames 1" + server + pub);
  EXPECT_EQ(play_denied.exit_code, 1);
  EXPECT_THAT(play_denied.err, HasSubstr("PERMISSION_DENIED"));
  const RunResult play_none = run("play --stream room1/none" + server);
  EXPECT_EQ(play_none.exit_code, 1);
  EXPECT_THAT(play_none.err, HasSubstr("UNAUTHENTICATED"));
  const RunResult monitor_denied =
      run("monitor --once --stream room1/x" + server + pub);
  EXPECT_EQ(monitor_denied.exit_code, 1);
  EXPECT_THAT(monitor_denied.err, HasSubstr("PERMISSION_DENIED"));
  const RunResult spaced = run("streams" + server + " --token 'a b'");
  EXPECT_EQ(spaced.exit_code, 1);
  EXPECT_THAT(spaced.err, HasSubstr("--token"));
  EXPECT_THAT(spaced.err, Not(HasSubstr("a b")));

  for (const RunResult& r : runs) {
    for (const std::vector<std::string>* token : {&subscriber, &publisher}) {
      EXPECT_THAT(r.out + r.err, Not(HasSubstr((*token)[0])));
    }
  }
  EXPECT_THAT(daemon.output(), Not(HasSubstr(subscriber[0])));
  EXPECT_THAT(daemon.output(), Not(HasSubstr(publisher[0])));
}

TEST_F(TokenCliTest, TlsAndMutualTlsOptions) {
  const std::filesystem::path dir = TempDir("token_tls");
  const ::mocast::testing::TestCerts certs =
      ::mocast::testing::MakeTestCerts(dir.string());
  ASSERT_TRUE(certs.error.empty()) << certs.error;
  Mocastd daemon(dir, {"--listen", "127.0.0.1:0", "--metrics-listen", "",
                       "--tls-cert", certs.server_cert, "--tls-key",
                       certs.server_key, "--tls-client-ca", certs.ca});
  const std::string address = daemon.WaitForAddress();
  ASSERT_FALSE(address.empty()) << daemon.output();
  const std::string server = " --server " + address;

  const RunResult mutual =
      RunMocast("streams" + server + " --tls-ca " + certs.ca + " --tls-cert " +
                    certs.client_cert + " --tls-key " + certs.client_key,
                dir);
  EXPECT_EQ(mutual.exit_code, 0) << mutual.err;
  const RunResult no_cert =
      RunMocast("streams" + server + " --tls-ca " + certs.ca, dir);
  EXPECT_EQ(no_cert.exit_code, 1);
  EXPECT_THAT(no_cert.err, HasSubstr("UNAVAILABLE"));
  const RunResult other_cert = RunMocast(
      "streams" + server + " --tls-ca " + certs.ca + " --tls-cert " +
          certs.other_client_cert + " --tls-key " + certs.other_client_key,
      dir);
  EXPECT_EQ(other_cert.exit_code, 1);
  const RunResult plaintext = RunMocast("streams" + server, dir);
  EXPECT_EQ(plaintext.exit_code, 1);
  EXPECT_THAT(plaintext.err, HasSubstr("--tls-ca"));
  const RunResult half =
      RunMocast("streams" + server + " --tls-cert " + certs.client_cert, dir);
  EXPECT_EQ(half.exit_code, 1);
  EXPECT_THAT(half.err, HasSubstr("--tls-cert and --tls-key"));
  const RunResult missing =
      RunMocast("streams" + server + " --tls-ca /no/such/ca.crt", dir);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("/no/such/ca.crt"));
}

}  // namespace
}  // namespace mocast::client
