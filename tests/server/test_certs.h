// Throw-away certificates for the TLS tests, made with Debian's openssl at
// test time in a directory of the test's: two CAs, a server certificate for
// 127.0.0.1 and localhost, and a client certificate from each CA. Nothing
// secret is kept in the repository. Header-only, used by the server and the
// client tests.
#ifndef MOCAST_TESTS_SERVER_TEST_CERTS_H_
#define MOCAST_TESTS_SERVER_TEST_CERTS_H_

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace mocast::testing {

struct TestCerts {
  std::string ca;           // the CA of the server and client certificates
  std::string server_cert;  // SAN IP:127.0.0.1, DNS:localhost, from `ca`
  std::string server_key;
  std::string client_cert;  // from `ca`
  std::string client_key;
  std::string other_ca;           // an unrelated CA
  std::string other_client_cert;  // from `other_ca`
  std::string other_client_key;
  std::string error;  // empty when every file was made
};

// Reads a whole file; empty if it cannot be read.
inline std::string ReadCertFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// Makes the certificates in `dir` (an existing directory without spaces or
// quotes in its path). P-256 keys, valid for a day.
inline TestCerts MakeTestCerts(const std::string& dir) {
  TestCerts certs;
  const std::string d = dir + "/";
  const std::string key =
      " -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 "
      "-nodes";
  auto run = [&](const std::string& command) {
    if (!certs.error.empty()) return;
    const std::string line = command + " >>" + d + "openssl.log 2>&1";
    const int status = std::system(line.c_str());
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      certs.error =
          "failed: " + command + "\n" + ReadCertFile(d + "openssl.log");
    }
  };
  auto make_ca = [&](const std::string& name) {
    run("openssl req -x509" + key + " -keyout " + d + name + ".key -out " + d +
        name + ".crt -days 1 -subj /CN=mocast-test-" + name);
  };
  // A key and a certificate signed by `ca`, with the extensions in `ext`.
  auto make_leaf = [&](const std::string& name, const std::string& ca,
                       const std::string& ext) {
    std::ofstream(d + name + ".ext") << ext;
    run("openssl req" + key + " -keyout " + d + name + ".key -out " + d + name +
        ".csr -subj /CN=" + name);
    run("openssl x509 -req -in " + d + name + ".csr -CA " + d + ca +
        ".crt -CAkey " + d + ca + ".key -CAcreateserial -days 1 -out " + d +
        name + ".crt -extfile " + d + name + ".ext");
  };
  make_ca("ca");
  make_ca("other-ca");
  make_leaf("server", "ca",
            "subjectAltName=IP:127.0.0.1,DNS:localhost\n"
            "extendedKeyUsage=serverAuth\n");
  make_leaf("client", "ca", "extendedKeyUsage=clientAuth\n");
  make_leaf("other-client", "other-ca", "extendedKeyUsage=clientAuth\n");
  certs.ca = d + "ca.crt";
  certs.server_cert = d + "server.crt";
  certs.server_key = d + "server.key";
  certs.client_cert = d + "client.crt";
  certs.client_key = d + "client.key";
  certs.other_ca = d + "other-ca.crt";
  certs.other_client_cert = d + "other-client.crt";
  certs.other_client_key = d + "other-client.key";
  return certs;
}

}  // namespace mocast::testing

#endif  // MOCAST_TESTS_SERVER_TEST_CERTS_H_
