#include "server/auth_tokens.h"

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace mocast::server {
namespace {

constexpr absl::string_view kSha256Prefix = "sha256:";
// A token file is a few lines; anything this big is the wrong file.
constexpr size_t kMaxFileBytes = 1 << 20;

// Printable ASCII without the space: what a metadata value can carry.
bool IsTokenCharacters(absl::string_view text) {
  for (char c : text) {
    if (c < 0x21 || c > 0x7e) return false;
  }
  return true;
}

absl::StatusOr<TokenDigest> SecretDigest(absl::string_view secret) {
  if (absl::StartsWith(secret, kSha256Prefix)) {
    const absl::string_view hex = secret.substr(kSha256Prefix.size());
    if (hex.size() != 64 ||
        !std::all_of(hex.begin(), hex.end(), absl::ascii_isxdigit)) {
      return absl::InvalidArgumentError(
          "the secret after sha256: must be 64 hex digits");
    }
    const std::string bytes = absl::HexStringToBytes(hex);
    TokenDigest digest;
    std::memcpy(digest.data(), bytes.data(), digest.size());
    return digest;
  }
  if (!IsTokenCharacters(secret)) {
    return absl::InvalidArgumentError(
        "the secret has a character that is not printable ASCII");
  }
  if (secret.size() < static_cast<size_t>(kMinTokenLength)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the secret has ", secret.size(), " characters, fewer than ",
        kMinTokenLength, " (mocast token new makes one)"));
  }
  return Sha256(secret);
}

}  // namespace

absl::string_view RoleName(Role role) {
  switch (role) {
    case Role::kPublish:
      return "publish";
    case Role::kSubscribe:
      return "subscribe";
    case Role::kAdmin:
      return "admin";
  }
  return "unknown";
}

absl::StatusOr<Role> ParseRole(absl::string_view name) {
  for (Role role : {Role::kPublish, Role::kSubscribe, Role::kAdmin}) {
    if (name == RoleName(role)) return role;
  }
  // The field is not quoted: in a line whose fields are out of order it
  // may be the secret.
  return absl::InvalidArgumentError(
      "unknown role (the second field must be publish, subscribe or admin)");
}

TokenDigest Sha256(absl::string_view bytes) {
  TokenDigest digest;
  SHA256(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(),
         digest.data());
  return digest;
}

std::string DigestHex(const TokenDigest& digest) {
  return absl::BytesToHexString(absl::string_view(
      reinterpret_cast<const char*>(digest.data()), digest.size()));
}

bool GlobMatch(absl::string_view pattern, absl::string_view name) {
  // Greedy with one backtrack point, the last `*`: linear in practice and
  // at worst pattern length times name length.
  size_t p = 0, n = 0;
  size_t star = absl::string_view::npos, star_n = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p;
      ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      star_n = n;
    } else if (star != absl::string_view::npos) {
      p = star + 1;
      n = ++star_n;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

bool Identity::May(Role role, absl::string_view stream) const {
  for (const TokenGrant& grant : grants_) {
    if ((grant.role == role || grant.role == Role::kAdmin) &&
        GlobMatch(grant.pattern, stream)) {
      return true;
    }
  }
  return false;
}

absl::StatusOr<TokenTable> TokenTable::Parse(absl::string_view text,
                                             absl::string_view source) {
  TokenTable table;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    std::vector<absl::string_view> fields;
    for (absl::string_view field :
         absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty())) {
      if (absl::StartsWith(field, "#")) break;  // a comment to the line's end
      fields.push_back(field);
    }
    if (fields.empty()) continue;
    auto error = [&](absl::string_view what) {
      return absl::InvalidArgumentError(
          absl::StrCat(source, ":", line_number, ": ", what));
    };
    if (fields.size() != 3) {
      return error(absl::StrCat("expected SECRET ROLE PATTERN, found ",
                                fields.size(),
                                fields.size() == 1 ? " field" : " fields"));
    }
    absl::StatusOr<TokenDigest> digest = SecretDigest(fields[0]);
    if (!digest.ok()) return error(digest.status().message());
    absl::StatusOr<Role> role = ParseRole(fields[1]);
    if (!role.ok()) return error(role.status().message());
    if (!IsTokenCharacters(fields[2])) {
      return error("the pattern has a character that is not printable ASCII");
    }
    table.entries_.push_back(
        Entry{*digest, TokenGrant{*role, std::string(fields[2])}});
  }
  if (table.entries_.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        source,
        ": no token (lines of SECRET ROLE PATTERN): every call would "
        "be refused"));
  }
  return table;
}

absl::StatusOr<TokenTable> TokenTable::ReadFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    const int error = errno;
    const std::string why = std::strerror(error);
    if (error == EACCES) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot read ", path, ": ", why));
    }
    return absl::NotFoundError(absl::StrCat("cannot read ", path, ": ", why));
  }
  std::string text;
  char chunk[4096];
  while (file.read(chunk, sizeof chunk) || file.gcount() > 0) {
    text.append(chunk, static_cast<size_t>(file.gcount()));
    if (text.size() > kMaxFileBytes) {
      return absl::InvalidArgumentError(absl::StrCat(
          path, " is larger than ", kMaxFileBytes, " bytes: not a token file"));
    }
  }
  return Parse(text, path);
}

std::optional<Identity> TokenTable::Find(absl::string_view token) const {
  return FindDigest(Sha256(token));
}

std::optional<Identity> TokenTable::FindDigest(
    const TokenDigest& digest) const {
  std::vector<TokenGrant> grants;
  for (const Entry& entry : entries_) {
    if (CRYPTO_memcmp(entry.digest.data(), digest.data(), digest.size()) == 0) {
      grants.push_back(entry.grant);
    }
  }
  if (grants.empty()) return std::nullopt;
  return Identity(digest, std::move(grants));
}

}  // namespace mocast::server
