#include "server/auth_config.h"

#include <arpa/inet.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace mocast::server {
namespace {

// The host of "host:port", without brackets: "[::1]:0" gives "::1".
absl::string_view HostOf(absl::string_view listen) {
  absl::string_view host = listen;
  if (absl::ConsumePrefix(&host, "[")) {
    const size_t close = host.find(']');
    return close == absl::string_view::npos ? host : host.substr(0, close);
  }
  absl::ConsumePrefix(&host, "ipv4:");
  const size_t colon = host.rfind(':');
  // One colon: host:port. More: a bare IPv6 address, taken whole.
  if (colon != absl::string_view::npos && host.find(':') == colon) {
    host = host.substr(0, colon);
  }
  return host;
}

}  // namespace

bool IsLoopbackListen(absl::string_view listen) {
  if (absl::StartsWith(listen, "unix:")) return true;
  const std::string host = absl::AsciiStrToLower(HostOf(listen));
  if (host == "localhost") return true;
  in_addr v4;
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;
  }
  in6_addr v6;
  if (inet_pton(AF_INET6, host.c_str(), &v6) == 1) {
    return IN6_IS_ADDR_LOOPBACK(&v6);
  }
  return false;
}

absl::Status ValidateAuthConfig(const AuthConfig& config,
                                absl::string_view listen) {
  if (config.tls_cert_file.empty() != config.tls_key_file.empty()) {
    return absl::InvalidArgumentError(
        "--tls-cert and --tls-key go together: give both or neither");
  }
  if (!config.tls_client_ca_file.empty() && !config.tls()) {
    return absl::InvalidArgumentError(
        "--tls-client-ca needs --tls-cert and --tls-key (mutual TLS is TLS)");
  }
  if (config.tokens_file.empty() && !config.insecure_allow_remote &&
      !IsLoopbackListen(listen)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--listen ", listen,
        " is reachable from other machines and no --auth-tokens file is "
        "given: anyone could publish and read every stream. Give "
        "--auth-tokens FILE, listen on 127.0.0.1, or pass "
        "--insecure-allow-remote"));
  }
  return absl::OkStatus();
}

std::vector<std::string> AuthWarnings(const AuthConfig& config,
                                      absl::string_view listen) {
  std::vector<std::string> warnings;
  if (IsLoopbackListen(listen)) return warnings;
  if (config.tokens_file.empty()) {
    warnings.push_back(absl::StrCat(
        "--insecure-allow-remote: ", listen,
        " serves every client without a token: anyone who reaches it can "
        "publish and read every stream"));
  } else if (!config.tls()) {
    warnings.push_back(absl::StrCat(
        listen,
        " takes tokens without TLS: they cross the network in plaintext "
        "(see --tls-cert, --tls-key)"));
  }
  return warnings;
}

void AddAuthFlags(CLI::App* app, AuthConfig* config) {
  app->add_option("--auth-tokens", config->tokens_file,
                  "Token file: lines of SECRET ROLE PATTERN (SECRET: the "
                  "token or sha256:HEX of it; ROLE: publish, subscribe or "
                  "admin; PATTERN: a stream-name glob such as room1/*). "
                  "Calls then need `authorization: Bearer TOKEN`. SIGHUP "
                  "reloads it. Make a token with `mocast token new`");
  app->add_flag("--insecure-allow-remote", config->insecure_allow_remote,
                "Allow a --listen address other than loopback without "
                "--auth-tokens (anyone who reaches it may publish and read)");
  app->add_option("--tls-cert", config->tls_cert_file,
                  "PEM certificate chain of the server: serve TLS (with "
                  "--tls-key)");
  app->add_option("--tls-key", config->tls_key_file,
                  "PEM private key of --tls-cert");
  app->add_option("--tls-client-ca", config->tls_client_ca_file,
                  "PEM CA certificates: mutual TLS, every client must show a "
                  "certificate signed by one of them");
}

}  // namespace mocast::server
