// `mocast token new --role ROLE --streams PATTERN`: a fresh random token
// for mocastd --auth-tokens, and the lines to add to its token file (the
// sha256 form, which keeps the token out of the file, and the plain one).
// The token is 32 bytes of the kernel's CSPRNG (getrandom), base64url.
#include <openssl/sha.h>
#include <sys/random.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "motion/status_macros.h"

namespace mocast::client {
namespace {

// Marks the string as a mocast token (for people and secret scanners).
constexpr char kTokenPrefix[] = "mct_";
constexpr size_t kTokenBytes = 32;

absl::StatusOr<std::string> RandomBytes(size_t count) {
  std::string bytes(count, '\0');
  size_t filled = 0;
  // getrandom of at most 256 bytes returns all of them once the pool is
  // ready, but a signal may interrupt the wait for it.
  for (int attempt = 0; attempt < 100 && filled < count; ++attempt) {
    const ssize_t n = getrandom(bytes.data() + filled, count - filled, 0);
    if (n > 0) {
      filled += static_cast<size_t>(n);
    } else if (n < 0 && errno != EINTR) {
      return absl::InternalError(
          absl::StrCat("getrandom failed: ", std::strerror(errno)));
    }
  }
  if (filled < count) {
    return absl::InternalError("getrandom gave too few bytes");
  }
  return bytes;
}

std::string Sha256Hex(const std::string& text) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(),
         digest);
  return absl::BytesToHexString(
      absl::string_view(reinterpret_cast<const char*>(digest), sizeof digest));
}

// What mocastd accepts as a PATTERN field: printable ASCII without spaces,
// not starting a comment.
absl::Status ValidatePattern(const std::string& pattern) {
  if (pattern.empty()) {
    return absl::InvalidArgumentError("--streams must not be empty");
  }
  for (char c : pattern) {
    if (c < 0x21 || c > 0x7e) {
      return absl::InvalidArgumentError(
          "--streams must be printable ASCII without spaces (a glob such as "
          "room1/* or *)");
    }
  }
  if (pattern[0] == '#') {
    return absl::InvalidArgumentError(
        "--streams must not start with # (it would start a comment)");
  }
  return absl::OkStatus();
}

absl::Status RunTokenNew(const std::string& role, const std::string& pattern) {
  RETURN_IF_ERROR(ValidatePattern(pattern));
  ASSIGN_OR_RETURN(std::string bytes, RandomBytes(kTokenBytes));
  const std::string token =
      absl::StrCat(kTokenPrefix, absl::WebSafeBase64Escape(bytes));
  std::printf(
      "# A new token: give it to the client (mocast --token, or the "
      "environment variable MOCAST_TOKEN). It is shown only now.\n"
      "%s\n"
      "# Add this line to the mocastd --auth-tokens file, then send mocastd "
      "SIGHUP (the sha256 form keeps the token out of the file):\n"
      "sha256:%s %s %s\n"
      "# or this one, with the token itself:\n"
      "%s %s %s\n",
      token.c_str(), Sha256Hex(token).c_str(), role.c_str(), pattern.c_str(),
      token.c_str(), role.c_str(), pattern.c_str());
  return absl::OkStatus();
}

}  // namespace

void AddTokenCommand(CLI::App& app) {
  auto* token = app.add_subcommand(
      "token", "Tokens for mocastd --auth-tokens: `mocast token new`.");
  token->require_subcommand(1);
  auto* make = token->add_subcommand(
      "new",
      "Print a fresh random token (32 bytes from the kernel's CSPRNG) and "
      "the token-file lines that grant it ROLE on the streams matching "
      "PATTERN.");
  static std::string role;
  static std::string pattern;
  make->add_option("--role", role, "publish, subscribe or admin (both)")
      ->required()
      ->check(CLI::IsMember({"publish", "subscribe", "admin"}));
  make->add_option("--streams", pattern,
                   "Stream-name glob: * any characters (/ too), ? one; "
                   "e.g. room1/* or *")
      ->required();
  make->callback([] {
    if (absl::Status status = RunTokenNew(role, pattern); !status.ok()) {
      std::fprintf(stderr, "mocast token new: %s\n", status.ToString().c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
