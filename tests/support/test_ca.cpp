#include "tests/support/test_ca.hpp"

#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rsa.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <filesystem>

namespace campos::testing {
namespace {

struct KeyFree {
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
};
struct CertFree {
  void operator()(X509* p) const { X509_free(p); }
};
using Key = std::unique_ptr<EVP_PKEY, KeyFree>;
using Cert = std::unique_ptr<X509, CertFree>;

std::string LastError(const std::string& what) {
  unsigned long code = ERR_peek_last_error();
  ERR_clear_error();
  const char* reason = code == 0 ? nullptr : ERR_reason_error_string(code);
  return what + ": " + (reason != nullptr ? reason : "unknown OpenSSL error");
}

Key NewKey(KeyKind kind) {
  if (kind == KeyKind::kRsa) return Key(EVP_RSA_gen(2048));
  return Key(EVP_EC_gen("P-256"));
}

// Adds an extension in openssl.cnf's words ("critical,CA:TRUE").
bool AddExtension(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str());
  if (ext == nullptr) return false;
  const bool added = X509_add_ext(cert, ext, -1) == 1;
  X509_EXTENSION_free(ext);
  return added;
}

// A certificate for `key` named `common_name`, valid from an hour ago to 30 days on. Without an
// issuer it is its own (self-signed).
Cert NewCertificate(EVP_PKEY* key, const std::string& common_name, long serial, X509* issuer) {
  Cert cert(X509_new());
  if (!cert) return nullptr;
  X509_set_version(cert.get(), 2);  // v3
  ASN1_INTEGER_set(X509_get_serialNumber(cert.get()), serial);
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -3600);
  X509_gmtime_adj(X509_getm_notAfter(cert.get()), 30L * 24 * 3600);
  X509_set_pubkey(cert.get(), key);
  X509_NAME* name = X509_get_subject_name(cert.get());
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("campos tests"), -1, -1, 0);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>(common_name.c_str()), -1, -1,
                             0);
  X509_set_issuer_name(cert.get(), issuer ? X509_get_subject_name(issuer) : name);
  return cert;
}

bool WritePem(const std::string& path, X509* cert) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = PEM_write_X509(f, cert) == 1;
  return std::fclose(f) == 0 && ok;
}

bool WritePem(const std::string& path, EVP_PKEY* key, const std::string& passphrase) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const EVP_CIPHER* cipher = passphrase.empty() ? nullptr : EVP_aes_256_cbc();
  const bool ok =
      PEM_write_PKCS8PrivateKey(f, key, cipher, passphrase.empty() ? nullptr : passphrase.data(),
                                static_cast<int>(passphrase.size()), nullptr, nullptr) == 1;
  return std::fclose(f) == 0 && ok;
}

}  // namespace

struct TestCa::Impl {
  Key key;
  Cert cert;
};

TestCa::TestCa(const std::string& dir) : impl_(std::make_unique<Impl>()) {
  cert_file_ = (std::filesystem::path(dir) / "ca.pem").string();
  impl_->key = NewKey(KeyKind::kEcdsa);
  if (!impl_->key) {
    error_ = LastError("CA key");
    return;
  }
  impl_->cert = NewCertificate(impl_->key.get(), "campos test CA", 1, nullptr);
  X509* cert = impl_->cert.get();
  if (!cert || !AddExtension(cert, cert, NID_basic_constraints, "critical,CA:TRUE") ||
      !AddExtension(cert, cert, NID_key_usage, "critical,keyCertSign,cRLSign") ||
      !AddExtension(cert, cert, NID_subject_key_identifier, "hash") ||
      X509_sign(cert, impl_->key.get(), EVP_sha256()) == 0) {
    error_ = LastError("CA certificate");
    return;
  }
  if (!WritePem(cert_file_, cert) ||
      !WritePem((std::filesystem::path(dir) / "ca.key").string(), impl_->key.get(), "")) {
    error_ = "cannot write the CA's files in " + dir;
  }
}

TestCa::~TestCa() = default;

bool TestCa::Issue(const std::string& cert_path, const std::string& key_path,
                   const IssueOptions& options) {
  if (!ok()) return false;
  Key key = NewKey(options.key);
  if (!key) {
    error_ = LastError("server key");
    return false;
  }
  const std::string name = options.dns_names.empty() ? "campos" : options.dns_names.front();
  Cert cert = NewCertificate(key.get(), name, options.serial, impl_->cert.get());
  std::string san;
  for (const std::string& dns : options.dns_names) san += (san.empty() ? "DNS:" : ",DNS:") + dns;
  for (const std::string& ip : options.ip_addresses) san += (san.empty() ? "IP:" : ",IP:") + ip;
  X509* issuer = impl_->cert.get();
  if (!cert || !AddExtension(cert.get(), issuer, NID_basic_constraints, "critical,CA:FALSE") ||
      !AddExtension(cert.get(), issuer, NID_key_usage,
                    options.key == KeyKind::kRsa ? "critical,digitalSignature,keyEncipherment"
                                                 : "critical,digitalSignature") ||
      !AddExtension(cert.get(), issuer, NID_ext_key_usage, "serverAuth") ||
      (!san.empty() && !AddExtension(cert.get(), issuer, NID_subject_alt_name, san)) ||
      !AddExtension(cert.get(), issuer, NID_subject_key_identifier, "hash") ||
      !AddExtension(cert.get(), issuer, NID_authority_key_identifier, "keyid:always") ||
      X509_sign(cert.get(), impl_->key.get(), EVP_sha256()) == 0) {
    error_ = LastError("server certificate");
    return false;
  }
  if (!WritePem(cert_path, cert.get()) || !WritePem(key_path, key.get(), options.passphrase)) {
    error_ = "cannot write " + cert_path + " or " + key_path;
    return false;
  }
  return true;
}

std::string SerialHex(long serial) {
  ASN1_INTEGER* integer = ASN1_INTEGER_new();
  ASN1_INTEGER_set(integer, serial);
  BIGNUM* bn = ASN1_INTEGER_to_BN(integer, nullptr);
  char* hex = BN_bn2hex(bn);
  std::string out = hex;
  OPENSSL_free(hex);
  BN_free(bn);
  ASN1_INTEGER_free(integer);
  return out;
}

}  // namespace campos::testing
