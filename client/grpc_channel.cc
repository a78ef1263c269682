#include "client/grpc_channel.h"

#include <atomic>
#include <csignal>
#include <ctime>
#include <mutex>

#include "absl/strings/str_cat.h"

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

}  // namespace

void AddServerOption(CLI::App* cmd, std::string* address) {
  *address = kDefaultServerAddress;
  cmd->add_option("--server", *address,
                  "Address of mocastd, HOST:PORT (what mocastd --listen "
                  "printed)")
      ->capture_default_str();
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(
    const std::string& address, std::chrono::milliseconds timeout) {
  if (address.empty()) {
    return absl::InvalidArgumentError("--server must not be empty");
  }
  grpc::ChannelArguments args;
  // Stats and frame batches are small, but a decoded frame of a large
  // skeleton is 16 KiB; leave room for big batches.
  args.SetMaxReceiveMessageSize(64 << 20);
  std::shared_ptr<grpc::Channel> channel = grpc::CreateCustomChannel(
      address, grpc::InsecureChannelCredentials(), args);
  // Fails at the first failed attempt (a refused connection) rather than
  // retrying until the deadline: a command wants a quick, clear error.
  const auto deadline = DeadlineAfter(timeout);
  grpc_connectivity_state state = channel->GetState(/*try_to_connect=*/true);
  while (state != GRPC_CHANNEL_READY) {
    if (state == GRPC_CHANNEL_TRANSIENT_FAILURE ||
        state == GRPC_CHANNEL_SHUTDOWN) {
      return absl::UnavailableError(
          absl::StrCat("cannot connect to mocastd at ", address,
                       " (connection failed; is it running? see --server)"));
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
