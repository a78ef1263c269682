#include "client/grpc_channel.h"

#include <atomic>
#include <csignal>
#include <ctime>
#include <fstream>
#include <mutex>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/support/client_interceptor.h"
#include "motion/status_macros.h"

namespace mocast::client {
namespace {

// Lock-free, so the handler may write them.
std::atomic<bool> stop_requested{false};
std::atomic<int64_t> first_signal_ns{0};
static_assert(std::atomic<bool>::is_always_lock_free);
static_assert(std::atomic<int64_t>::is_always_lock_free);

void HandleStopSignal(int signal_number) {
  timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);  // async-signal-safe
  const int64_t ns = int64_t{now.tv_sec} * 1'000'000'000 + now.tv_nsec;
  int64_t first = 0;
  if (first_signal_ns.compare_exchange_strong(first, ns)) {
    stop_requested.store(true);
    return;
  }
  // A signal within a second of the first is the same request delivered
  // twice: timeout(1), asked to stop, signals its child and then its whole
  // process group, child included (the demo's ingest died of that). A later
  // one takes the default action (ends the process) in case the command is
  // stuck.
  if (ns - first < 1'000'000'000) return;
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

// Adds `authorization: Bearer TOKEN` to the initial metadata of every call.
// An interceptor rather than call credentials: gRPC sends those only over
// TLS, and a token may also be used on loopback without it.
class BearerTokenInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit BearerTokenInterceptor(const std::string* header)
      : header_(header) {}

  void Intercept(
      grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::
                PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->emplace("authorization", *header_);
    }
    methods->Proceed();
  }

 private:
  const std::string* const header_;  // the factory's
};

class BearerTokenInterceptorFactory final
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerTokenInterceptorFactory(const std::string& token)
      : header_(absl::StrCat("Bearer ", token)) {}

  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo* /*info*/) override {
    return new BearerTokenInterceptor(&header_);
  }

 private:
  const std::string header_;
};

absl::StatusOr<std::string> ReadPem(const std::string& path,
                                    absl::string_view flag) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    return absl::NotFoundError(absl::StrCat(flag, ": cannot read ", path));
  }
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> Credentials(
    const ChannelSecurity& security) {
  if (!security.tls()) return grpc::InsecureChannelCredentials();
  if (security.tls_cert_file.empty() != security.tls_key_file.empty()) {
    return absl::InvalidArgumentError(
        "--tls-cert and --tls-key go together: give both or neither");
  }
  grpc::SslCredentialsOptions options;
  if (!security.tls_ca_file.empty()) {
    ASSIGN_OR_RETURN(options.pem_root_certs,
                     ReadPem(security.tls_ca_file, "--tls-ca"));
  }
  if (!security.tls_cert_file.empty()) {
    ASSIGN_OR_RETURN(options.pem_cert_chain,
                     ReadPem(security.tls_cert_file, "--tls-cert"));
    ASSIGN_OR_RETURN(options.pem_private_key,
                     ReadPem(security.tls_key_file, "--tls-key"));
  }
  return grpc::SslCredentials(options);
}

}  // namespace

void AddSecurityOptions(CLI::App* cmd, ChannelSecurity* security) {
  cmd->add_option("--token", security->token,
                  "Token for a mocastd started with --auth-tokens (see "
                  "`mocast token new`); prefer the environment variable, "
                  "which other users cannot see in the process list")
      ->envname("MOCAST_TOKEN");
  cmd->add_option("--tls-ca", security->tls_ca_file,
                  "PEM CA certificate that signed the server's: connect "
                  "with TLS (mocastd --tls-cert)");
  cmd->add_option("--tls-cert", security->tls_cert_file,
                  "PEM client certificate, for mocastd --tls-client-ca "
                  "(mutual TLS; with --tls-key)");
  cmd->add_option("--tls-key", security->tls_key_file,
                  "PEM private key of --tls-cert");
}

void AddServerOption(CLI::App* cmd, std::string* address) {
  *address = kDefaultServerAddress;
  cmd->add_option("--server", *address,
                  "Address of mocastd, HOST:PORT (what mocastd --listen "
                  "printed)")
      ->capture_default_str();
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(
    const std::string& address, const ChannelSecurity& security,
    std::chrono::milliseconds timeout) {
  if (address.empty()) {
    return absl::InvalidArgumentError("--server must not be empty");
  }
  for (char c : security.token) {
    if (c < 0x21 || c > 0x7e) {
      return absl::InvalidArgumentError(
          "--token (or MOCAST_TOKEN) has a space or a character that is not "
          "printable ASCII");
    }
  }
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::ChannelCredentials> credentials,
                   Credentials(security));
  grpc::ChannelArguments args;
  // Stats and frame batches are small, but a decoded frame of a large
  // skeleton is 16 KiB; leave room for big batches.
  args.SetMaxReceiveMessageSize(64 << 20);
  std::vector<
      std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>>
      interceptors;
  if (!security.token.empty()) {
    interceptors.push_back(
        std::make_unique<BearerTokenInterceptorFactory>(security.token));
  }
  std::shared_ptr<grpc::Channel> channel =
      grpc::experimental::CreateCustomChannelWithInterceptors(
          address, credentials, args, std::move(interceptors));
  // Fails at the first failed attempt (a refused connection) rather than
  // retrying until the deadline: a command wants a quick, clear error.
  const auto deadline = DeadlineAfter(timeout);
  grpc_connectivity_state state = channel->GetState(/*try_to_connect=*/true);
  while (state != GRPC_CHANNEL_READY) {
    if (state == GRPC_CHANNEL_TRANSIENT_FAILURE ||
        state == GRPC_CHANNEL_SHUTDOWN) {
      return absl::UnavailableError(absl::StrCat(
          "cannot connect to mocastd at ", address,
          security.tls() ? " (connection or TLS handshake failed; is it "
                           "running with TLS, and does --tls-ca sign its "
                           "certificate? see --server)"
                         : " (connection failed; is it running, without "
                           "TLS? see --server, --tls-ca)"));
    }
    if (!channel->WaitForStateChange(state, deadline)) {
      return absl::UnavailableError(absl::StrCat(
          "cannot connect to mocastd at ", address, " (no answer within ",
          timeout.count() / 1000.0, " s; see --server)"));
    }
    state = channel->GetState(/*try_to_connect=*/true);
  }
  return channel;
}

absl::Status FromGrpcStatus(const grpc::Status& status,
                            absl::string_view what) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      absl::StrCat(what, ": ", status.error_message()));
}

std::chrono::system_clock::time_point DeadlineAfter(
    std::chrono::milliseconds timeout) {
  return std::chrono::system_clock::now() + timeout;
}

int64_t WallMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void InstallStopSignalHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    std::signal(SIGINT, HandleStopSignal);
    std::signal(SIGTERM, HandleStopSignal);
  });
}

bool StopRequested() { return stop_requested.load(); }

}  // namespace mocast::client
