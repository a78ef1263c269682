// The gRPC server credentials of mocastd: insecure, TLS (--tls-cert,
// --tls-key) or mutual TLS (--tls-client-ca: a client certificate signed by
// that CA is required and verified). The PEM files are read and checked at
// start, so a wrong file is named there and not at the first handshake.
// Plain functions, thread-safe.
#ifndef MOCAST_SERVER_AUTH_TLS_H_
#define MOCAST_SERVER_AUTH_TLS_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "grpcpp/security/server_credentials.h"
#include "server/auth_config.h"

namespace mocast::server {

// Insecure credentials without config.tls(). NotFound for a file that cannot
// be read; InvalidArgument naming the flag for a file without a PEM
// certificate (or key), or a key that is not the certificate's.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const AuthConfig& config);

// The whole file; NotFound naming `flag` and the path when it cannot be
// read.
absl::StatusOr<std::string> ReadPemFile(const std::string& path,
                                        absl::string_view flag);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_AUTH_TLS_H_
