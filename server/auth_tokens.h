// The token file of `mocastd --auth-tokens FILE` and what a token may do.
//
// One grant per line: `SECRET ROLE PATTERN`, separated by spaces or tabs.
// SECRET is the token itself (at least kMinTokenLength characters) or
// `sha256:HEX`, the 64 hex digits of the token's SHA-256 (a leaked file then
// does not leak the token); ROLE is `publish`, `subscribe` or `admin` (both);
// PATTERN is a stream-name glob (GlobMatch). A token may have several lines:
// its grants add up. `#` starts a comment; blank lines are skipped.
//
// Tokens are kept only as their SHA-256 digests and compared in constant
// time; no message of this file names a secret. Plain values, thread-safe
// for concurrent const use.
#ifndef MOCAST_SERVER_AUTH_TOKENS_H_
#define MOCAST_SERVER_AUTH_TOKENS_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocast::server {

enum class Role { kPublish, kSubscribe, kAdmin };

// "publish", "subscribe", "admin".
absl::string_view RoleName(Role role);
// InvalidArgument for anything else.
absl::StatusOr<Role> ParseRole(absl::string_view name);

// Shortest plain SECRET accepted: shorter tokens can be guessed.
inline constexpr int kMinTokenLength = 16;

using TokenDigest = std::array<uint8_t, 32>;

// SHA-256 (OpenSSL's libcrypto).
TokenDigest Sha256(absl::string_view bytes);
// 64 lowercase hex digits.
std::string DigestHex(const TokenDigest& digest);

// Stream-name glob: `*` matches any run of characters (`/` included), `?`
// any one character, every other character itself. "room1/*" matches
// "room1/a" and "room1/a/b", not "room1"; "*" matches every name.
bool GlobMatch(absl::string_view pattern, absl::string_view name);

struct TokenGrant {
  Role role = Role::kSubscribe;
  std::string pattern;
};

// What an authenticated call is: the digest of its token (never the token)
// and the token's grants when it was looked up.
class Identity {
 public:
  Identity(const TokenDigest& digest, std::vector<TokenGrant> grants)
      : digest_(digest), grants_(std::move(grants)) {}

  const TokenDigest& digest() const { return digest_; }
  const std::vector<TokenGrant>& grants() const { return grants_; }

  // True if a grant of `role` (or admin) has a pattern matching `stream`.
  // `role` is kPublish or kSubscribe.
  bool May(Role role, absl::string_view stream) const;

 private:
  TokenDigest digest_;
  std::vector<TokenGrant> grants_;
};

class TokenTable {
 public:
  // An empty table: no token is known.
  TokenTable() = default;

  // Parses the file's text; `source` names it in messages. InvalidArgument
  // "SOURCE:LINE: ..." for the first malformed line (never quoting its
  // secret); InvalidArgument for a file without any grant.
  static absl::StatusOr<TokenTable> Parse(absl::string_view text,
                                          absl::string_view source);
  // Reads and parses `path`. NotFound / PermissionDenied when it cannot be
  // read.
  static absl::StatusOr<TokenTable> ReadFile(const std::string& path);

  // The identity of `token`, or nullopt if no line names it. Every line's
  // digest is compared (CRYPTO_memcmp), so the time does not depend on
  // which line, if any, matches.
  std::optional<Identity> Find(absl::string_view token) const;
  // The identity whose token has `digest`, or nullopt.
  std::optional<Identity> FindDigest(const TokenDigest& digest) const;

  // Lines with a grant.
  size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    TokenDigest digest;
    TokenGrant grant;
  };
  std::vector<Entry> entries_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_AUTH_TOKENS_H_
