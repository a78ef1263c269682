#include "server/authorizer.h"

#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace mocast::server {
namespace {

constexpr absl::string_view kBearer = "bearer ";

}  // namespace

absl::StatusOr<std::unique_ptr<Authorizer>> Authorizer::FromFile(
    std::string path) {
  absl::StatusOr<TokenTable> table = TokenTable::ReadFile(path);
  if (!table.ok()) return table.status();
  return std::make_unique<Authorizer>(*std::move(table), std::move(path));
}

Authorizer::Authorizer(TokenTable table, std::string path)
    : path_(std::move(path)), table_(std::move(table)) {}

absl::StatusOr<Authorizer::ReloadSummary> Authorizer::Reload() {
  if (path_.empty()) {
    return absl::FailedPreconditionError("no token file to reload");
  }
  absl::StatusOr<TokenTable> table = TokenTable::ReadFile(path_);
  if (!table.ok()) return table.status();
  ReloadSummary summary;
  summary.grants = table->size();
  summary.calls_ended = Replace(*std::move(table));
  return summary;
}

size_t Authorizer::Replace(TokenTable table) {
  std::vector<std::shared_ptr<TrackedCall>> ended;
  {
    absl::MutexLock lock(&mu_);
    table_ = std::move(table);
    for (auto it = calls_.begin(); it != calls_.end();) {
      absl::Status allowed = Allows(table_, *it->second);
      if (allowed.ok()) {
        ++it;
        continue;
      }
      it->second->withdrawn_status = std::move(allowed);
      it->second->withdrawn.store(true);
      ended.push_back(std::move(it->second));
      it = calls_.erase(it);
    }
  }
  for (const std::shared_ptr<TrackedCall>& call : ended) {
    Reject(kRejectWithdrawn);
    call->end(call->withdrawn_status);
  }
  return ended.size();
}

absl::StatusOr<Identity> Authorizer::Authenticate(
    const std::vector<absl::string_view>& authorization) const {
  absl::Status refused;
  if (authorization.empty()) {
    refused = absl::UnauthenticatedError(
        "no token: this server wants `authorization: Bearer TOKEN` metadata "
        "(mocast --token or MOCAST_TOKEN)");
  } else if (authorization.size() > 1) {
    refused = absl::UnauthenticatedError(
        "more than one authorization metadata value");
  } else if (!absl::StartsWithIgnoreCase(authorization[0], kBearer)) {
    refused = absl::UnauthenticatedError(
        "the authorization metadata is not `Bearer TOKEN`");
  } else {
    const absl::string_view token =
        absl::StripAsciiWhitespace(authorization[0].substr(kBearer.size()));
    std::optional<Identity> identity;
    {
      absl::ReaderMutexLock lock(&mu_);
      identity = table_.Find(token);
    }
    if (identity.has_value()) return *std::move(identity);
    refused = absl::UnauthenticatedError("unknown token");
  }
  Reject(kRejectUnauthenticated);
  return refused;
}

absl::Status Authorizer::Permit(const Identity& identity, Role role,
                                absl::string_view stream) const {
  if (identity.May(role, stream)) return absl::OkStatus();
  Reject(kRejectPermissionDenied);
  return absl::PermissionDeniedError(absl::StrCat(
      "this token may not ", RoleName(role), " stream \"", stream, "\""));
}

size_t Authorizer::tracked_calls() const {
  absl::MutexLock lock(&mu_);
  return calls_.size();
}

uint64_t Authorizer::Track(const std::shared_ptr<TrackedCall>& call) {
  {
    absl::MutexLock lock(&mu_);
    absl::Status allowed = Allows(table_, *call);
    if (allowed.ok()) {
      const uint64_t key = next_key_++;
      calls_.emplace(key, call);
      return key;
    }
    call->withdrawn_status = std::move(allowed);
    call->withdrawn.store(true);
  }
  // Withdrawn between the call's authentication and now.
  Reject(kRejectWithdrawn);
  call->end(call->withdrawn_status);
  return 0;
}

void Authorizer::Untrack(uint64_t key) {
  absl::MutexLock lock(&mu_);
  calls_.erase(key);
}

absl::Status Authorizer::Allows(const TokenTable& table,
                                const TrackedCall& call) const {
  std::optional<Identity> now = table.FindDigest(call.digest);
  if (!now.has_value()) {
    return absl::UnauthenticatedError(
        "the token of this call was withdrawn (the server reloaded its "
        "--auth-tokens file)");
  }
  if (!now->May(call.role, call.stream)) {
    return absl::PermissionDeniedError(absl::StrCat(
        "this token may no longer ", RoleName(call.role), " stream \"",
        call.stream, "\" (the server reloaded its --auth-tokens file)"));
  }
  return absl::OkStatus();
}

void Authorizer::Reject(absl::string_view reason) const {
  if (on_reject_) on_reject_(reason);
}

CallAuth::~CallAuth() {
  if (key_ != 0) authorizer_->Untrack(key_);
}

absl::Status CallAuth::Permit(Role role, absl::string_view stream) const {
  return authorizer_->Permit(identity_, role, stream);
}

void CallAuth::Track(Role role, std::string stream,
                     std::function<void(const absl::Status&)> end) {
  call_ = std::make_shared<Authorizer::TrackedCall>();
  call_->digest = identity_.digest();
  call_->role = role;
  call_->stream = std::move(stream);
  call_->end = std::move(end);
  key_ = authorizer_->Track(call_);
}

absl::Status CallAuth::withdrawn() const {
  if (call_ == nullptr || !call_->withdrawn.load()) return absl::OkStatus();
  return call_->withdrawn_status;
}

}  // namespace mocast::server
