// A certificate authority made for one test, and the server certificates it signs, as PEM files:
// what the TLS tests give `campos serve --tls-cert --tls-key` and what their clients trust. Made
// with OpenSSL's API (no `openssl` command, no fixed files that expire). Not thread-safe.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace campos::testing {

enum class KeyKind {
  kEcdsa,  // P-256
  kRsa,    // 2048 bits: the one kind of certificate with which OpenSSL would also agree to the
           // old RSA key exchange suites (AES128-SHA), had the server not refused them
};

struct IssueOptions {
  long serial = 2;
  KeyKind key = KeyKind::kEcdsa;
  std::vector<std::string> dns_names = {"localhost"};
  std::vector<std::string> ip_addresses = {"127.0.0.1"};
  std::string passphrase;  // not empty: the key file is encrypted with it (AES-256-CBC)
};

class TestCa {
 public:
  // A new CA: a P-256 key and a self-signed certificate ("campos test CA", valid from an hour
  // ago to 30 days on) written to `dir`/ca.pem (and its key to `dir`/ca.key).
  explicit TestCa(const std::string& dir);
  ~TestCa();
  TestCa(const TestCa&) = delete;
  TestCa& operator=(const TestCa&) = delete;

  // False when the CA could not be made; error() says why.
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& cert_file() const { return cert_file_; }

  // A server certificate signed by this CA (the names as subjectAltName, serverAuth, valid from
  // an hour ago to 30 days on) and its new key, written to the two paths (replacing what is
  // there). False, with error() set, when it could not be made or written.
  bool Issue(const std::string& cert_path, const std::string& key_path,
             const IssueOptions& options = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string cert_file_;
  std::string error_;
};

// The serial number of a certificate as OpenSSL prints it in hexadecimal (BN_bn2hex: upper
// case, no leading zeros): what the TLS clients report of the server's certificate.
std::string SerialHex(long serial);

}  // namespace campos::testing
