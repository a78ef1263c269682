// Authorizer: the gate in front of MotionService when mocastd runs with
// --auth-tokens (the token file: server/auth_tokens.h). It turns a call's
// `authorization: Bearer TOKEN` metadata into an Identity, checks a role on
// a stream, and keeps the open streaming calls (Publish, Subscribe,
// WatchStats) so that a reload of the file ends those whose right it
// withdrew: UNAUTHENTICATED when their token is gone, PERMISSION_DENIED when
// it no longer grants the role on the stream. The calls of tokens still valid
// go on.
//
// The hub never sees a token; the service holds a CallAuth per call.
// Thread-safe. The authorizer must outlive its CallAuths.
#ifndef MOCAST_SERVER_AUTHORIZER_H_
#define MOCAST_SERVER_AUTHORIZER_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "server/auth_tokens.h"

namespace mocast::server {

// The reasons passed to the reject hook.
inline constexpr absl::string_view kRejectUnauthenticated = "unauthenticated";
inline constexpr absl::string_view kRejectPermissionDenied =
    "permission_denied";
inline constexpr absl::string_view kRejectWithdrawn = "token_withdrawn";

class Authorizer {
 public:
  // Called once per refused or ended call with one of the kReject* reasons
  // (never a token or a stream name), on the thread that refused it.
  using RejectHook = std::function<void(absl::string_view reason)>;

  struct ReloadSummary {
    size_t grants = 0;       // lines of the new file
    size_t calls_ended = 0;  // open calls whose right it withdrew
  };

  // Reads the token file at `path` (TokenTable::ReadFile's errors).
  static absl::StatusOr<std::unique_ptr<Authorizer>> FromFile(std::string path);
  // `path` is what Reload() reads; empty: Reload() is FailedPrecondition.
  explicit Authorizer(TokenTable table, std::string path = "");

  Authorizer(const Authorizer&) = delete;
  Authorizer& operator=(const Authorizer&) = delete;

  // Set before serving; not synchronised with the calls.
  void set_on_reject(RejectHook hook) { on_reject_ = std::move(hook); }

  // Re-reads the file and Replace()s the table. A file that does not parse
  // changes nothing: its error is returned and the old tokens stay.
  absl::StatusOr<ReloadSummary> Reload();
  // Takes `table` and ends the tracked calls it no longer allows (their end
  // callbacks run on this thread, after the lock is released). Returns how
  // many it ended.
  size_t Replace(TokenTable table);

  // `authorization`: every value of the call's "authorization" metadata.
  // UNAUTHENTICATED without exactly one value, for a value that is not
  // "Bearer TOKEN", or an unknown token.
  absl::StatusOr<Identity> Authenticate(
      const std::vector<absl::string_view>& authorization) const;

  // PERMISSION_DENIED naming the role and the stream unless `identity` may.
  absl::Status Permit(const Identity& identity, Role role,
                      absl::string_view stream) const;

  // Open calls being tracked.
  size_t tracked_calls() const;

 private:
  friend class CallAuth;

  struct TrackedCall {
    TokenDigest digest;
    Role role;
    std::string stream;
    std::function<void(const absl::Status&)> end;
    std::atomic<bool> withdrawn{false};
    absl::Status withdrawn_status;  // written before `withdrawn` is set
  };

  // Registers `call`, or ends it at once (this thread) if the current table
  // no longer allows it. Returns its key.
  uint64_t Track(const std::shared_ptr<TrackedCall>& call);
  void Untrack(uint64_t key);
  // OK if the table allows `call`, else the status it must end with.
  absl::Status Allows(const TokenTable& table, const TrackedCall& call) const;
  void Reject(absl::string_view reason) const;

  const std::string path_;
  RejectHook on_reject_;
  mutable absl::Mutex mu_;
  TokenTable table_ ABSL_GUARDED_BY(mu_);
  std::map<uint64_t, std::shared_ptr<TrackedCall>> calls_ ABSL_GUARDED_BY(mu_);
  uint64_t next_key_ ABSL_GUARDED_BY(mu_) = 1;
};

// The authorization of one call, owned by its reactor (or its handler):
// the identity it was authenticated as and, once Track()ed, its place among
// the authorizer's open calls, left when the CallAuth is destroyed.
//
// Thread-compatible (one reactor); withdrawn() may be called from any thread.
class CallAuth {
 public:
  // `authorizer` outlives the CallAuth.
  CallAuth(Authorizer* authorizer, Identity identity)
      : authorizer_(authorizer), identity_(std::move(identity)) {}
  ~CallAuth();

  CallAuth(const CallAuth&) = delete;
  CallAuth& operator=(const CallAuth&) = delete;

  const Identity& identity() const { return identity_; }

  // Authorizer::Permit for this call's identity.
  absl::Status Permit(Role role, absl::string_view stream) const;

  // Tracks the call as using `role` on `stream` (once per CallAuth). When a
  // reload withdraws that right, `end` is called once with the status the
  // call must end with, on the reloading thread, possibly while or just
  // after the CallAuth is destroyed: it must hold only what outlives the
  // call (shared pointers), never the reactor.
  void Track(Role role, std::string stream,
             std::function<void(const absl::Status&)> end);

  // OK, or the status a reload withdrew the tracked right with.
  absl::Status withdrawn() const;

 private:
  Authorizer* const authorizer_;
  const Identity identity_;
  std::shared_ptr<Authorizer::TrackedCall> call_;
  uint64_t key_ = 0;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_AUTHORIZER_H_
