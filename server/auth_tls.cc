#include "server/auth_tls.h"

#include <openssl/bio.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "grpcpp/security/server_credentials.h"
#include "motion/status_macros.h"

namespace mocast::server {
namespace {

struct BioFree {
  void operator()(BIO* bio) const { BIO_free(bio); }
};
struct X509Free {
  void operator()(X509* x509) const { X509_free(x509); }
};
struct KeyFree {
  void operator()(EVP_PKEY* key) const { EVP_PKEY_free(key); }
};

std::unique_ptr<BIO, BioFree> MemoryBio(const std::string& pem) {
  return std::unique_ptr<BIO, BioFree>(
      BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
}

// The first certificate of `pem`, or null.
std::unique_ptr<X509, X509Free> FirstCertificate(const std::string& pem) {
  auto bio = MemoryBio(pem);
  return std::unique_ptr<X509, X509Free>(
      PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
}

// Checks that the key pair is usable: a certificate, a private key, and
// the key is the certificate's.
absl::Status CheckKeyPair(const AuthConfig& config, const std::string& cert,
                          const std::string& key) {
  std::unique_ptr<X509, X509Free> x509 = FirstCertificate(cert);
  if (x509 == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--tls-cert ", config.tls_cert_file, " holds no PEM certificate"));
  }
  auto bio = MemoryBio(key);
  std::unique_ptr<EVP_PKEY, KeyFree> pkey(
      PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
  if (pkey == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat("--tls-key ", config.tls_key_file,
                     " holds no PEM private key (or it is encrypted)"));
  }
  if (X509_check_private_key(x509.get(), pkey.get()) != 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("--tls-key ", config.tls_key_file,
                     " is not the key of --tls-cert ", config.tls_cert_file));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::string> ReadPemFile(const std::string& path,
                                        absl::string_view flag) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    return absl::NotFoundError(absl::StrCat(flag, ": cannot read ", path));
  }
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const AuthConfig& config) {
  if (!config.tls()) return grpc::InsecureServerCredentials();
  ASSIGN_OR_RETURN(std::string cert,
                   ReadPemFile(config.tls_cert_file, "--tls-cert"));
  ASSIGN_OR_RETURN(std::string key,
                   ReadPemFile(config.tls_key_file, "--tls-key"));
  RETURN_IF_ERROR(CheckKeyPair(config, cert, key));
  grpc::SslServerCredentialsOptions options(
      GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  options.pem_key_cert_pairs.push_back({std::move(key), std::move(cert)});
  if (!config.tls_client_ca_file.empty()) {
    ASSIGN_OR_RETURN(options.pem_root_certs,
                     ReadPemFile(config.tls_client_ca_file, "--tls-client-ca"));
    if (FirstCertificate(options.pem_root_certs) == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("--tls-client-ca ", config.tls_client_ca_file,
                       " holds no PEM certificate"));
    }
    options.client_certificate_request =
        GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

}  // namespace mocast::server
