// AuthConfig: how mocastd authenticates and encrypts: the token file, the
// TLS key pair and the client CA of mutual TLS, and the one way to listen on
// a non-loopback address without tokens. Its flags (CLI11), validation and
// the warnings mocastd prints at start. Plain values.
#ifndef MOCAST_SERVER_AUTH_CONFIG_H_
#define MOCAST_SERVER_AUTH_CONFIG_H_

#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace mocast::server {

struct AuthConfig {
  // Token file (server/auth_tokens.h); empty: every call is let in.
  std::string tokens_file;
  // Serve without tokens on an address other than loopback.
  bool insecure_allow_remote = false;
  // PEM files. cert and key: TLS; client_ca too: mutual TLS (a client
  // certificate signed by that CA is required).
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_client_ca_file;

  bool tls() const { return !tls_cert_file.empty(); }
};

// True for a host only this machine reaches: 127.0.0.0/8, ::1, localhost
// (with or without brackets), and unix: socket addresses. `listen` is a
// mocastd --listen value, "host:port".
bool IsLoopbackListen(absl::string_view listen);

// InvalidArgument naming the flag: half a TLS key pair, a client CA without
// TLS, and a non-loopback `listen` without a token file unless
// insecure_allow_remote.
absl::Status ValidateAuthConfig(const AuthConfig& config,
                                absl::string_view listen);

// What mocastd should warn about at start (no secret in them): serving
// remote clients without tokens, or tokens in plaintext.
std::vector<std::string> AuthWarnings(const AuthConfig& config,
                                      absl::string_view listen);

// Adds --auth-tokens, --insecure-allow-remote, --tls-cert, --tls-key and
// --tls-client-ca to `app`, writing into *config (which must outlive the
// parse).
void AddAuthFlags(CLI::App* app, AuthConfig* config);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_AUTH_CONFIG_H_
