#include "server/http/tls_context.hpp"

#include <openssl/bio.h>
#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace campos::server::http_internal {
namespace {

namespace ssl = boost::asio::ssl;
using engine::InvalidArgument;

// TLS 1.2's suites: ECDHE key exchange (ECDSA or RSA certificates) and AEAD ciphers only, the
// strongest first; what Mozilla's "intermediate" configuration lists, less its DHE suites. TLS
// 1.3's own suites are all AEAD with ephemeral keys: OpenSSL's default list stays.
constexpr char kTls12Ciphers[] =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:"
    "ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-RSA-AES256-GCM-SHA384:"
    "ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";
constexpr char kGroups[] = "X25519:prime256v1:secp384r1";
constexpr long kMaxPemBytes = 1 << 20;

template <typename T, void (*Free)(T*)>
struct OpenSslDeleter {
  void operator()(T* p) const { Free(p); }
};
using Bio = std::unique_ptr<BIO, OpenSslDeleter<BIO, BIO_free_all>>;
using Key = std::unique_ptr<EVP_PKEY, OpenSslDeleter<EVP_PKEY, EVP_PKEY_free>>;

// The reason of OpenSSL's last error on this thread ("no start line"), and the queue emptied.
std::string OpenSslReason() {
  unsigned long code = ERR_peek_last_error();
  ERR_clear_error();
  const char* reason = code == 0 ? nullptr : ERR_reason_error_string(code);
  return reason != nullptr ? reason : "unknown OpenSSL error";
}

// The file's bytes; the error names it, as `what` ("certificate", "key").
engine::Result<std::string> ReadFile(const std::string& what, const std::string& path) {
  const std::string named = "the TLS " + what + " '" + path + "'";
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return InvalidArgument("cannot read " + named + ": " + std::strerror(errno));
  std::string content;
  char buffer[8192];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, file)) > 0) {
    content.append(buffer, n);
    if (content.size() > static_cast<std::size_t>(kMaxPemBytes)) break;
  }
  const bool failed = std::ferror(file) != 0;
  const int error = errno;
  std::fclose(file);
  if (failed) return InvalidArgument("cannot read " + named + ": " + std::strerror(error));
  if (content.size() > static_cast<std::size_t>(kMaxPemBytes)) {
    return InvalidArgument(named + " is larger than 1 MiB: not a PEM file");
  }
  return content;
}

// No key is ever decrypted: without this OpenSSL would ask for a passphrase on the terminal.
int NoPassphrase(char*, int, int, void*) { return 0; }

std::string Rfc2253(X509_NAME* name) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (!bio || X509_NAME_print_ex(bio.get(), name, 0, XN_FLAG_RFC2253) < 0) return "";
  char* data = nullptr;
  long size = BIO_get_mem_data(bio.get(), &data);
  return size > 0 ? std::string(data, static_cast<std::size_t>(size)) : "";
}

TlsCertificateInfo Describe(X509* certificate) {
  TlsCertificateInfo info;
  info.subject = Rfc2253(X509_get_subject_name(certificate));
  if (BIGNUM* bn = ASN1_INTEGER_to_BN(X509_get_serialNumber(certificate), nullptr)) {
    if (char* hex = BN_bn2hex(bn)) {
      info.serial = hex;
      OPENSSL_free(hex);
    }
    BN_free(bn);
  }
  const ASN1_TIME* not_after = X509_get0_notAfter(certificate);
  std::tm tm{};
  if (ASN1_TIME_to_tm(not_after, &tm) == 1) {
    char text[32];
    std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
    info.not_after = text;
  }
  info.expired = X509_cmp_current_time(not_after) < 0;
  return info;
}

}  // namespace

engine::Result<std::shared_ptr<ssl::context>> MakeTlsContext(const TlsOptions& options,
                                                             TlsCertificateInfo* info) {
  ERR_clear_error();
  engine::Result<std::string> cert_pem = ReadFile("certificate", options.cert_file);
  if (!cert_pem.ok()) return cert_pem.status();
  engine::Result<std::string> key_pem = ReadFile("key", options.key_file);
  if (!key_pem.ok()) return key_pem.status();

  auto context = std::make_shared<ssl::context>(ssl::context::tls_server);
  SSL_CTX* ctx = context->native_handle();
  SSL_CTX_set_default_passwd_cb(ctx, NoPassphrase);
  if (SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION) != 1 ||
      SSL_CTX_set_cipher_list(ctx, kTls12Ciphers) != 1 ||
      SSL_CTX_set1_groups_list(ctx, kGroups) != 1) {
    return engine::Internal("OpenSSL refused campos's TLS settings: " + OpenSslReason());
  }
  SSL_CTX_set_options(ctx, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION |
                               SSL_OP_CIPHER_SERVER_PREFERENCE | SSL_OP_NO_TICKET);
  // An idle keep-alive connection then holds no read and write buffers (some 34 KiB each).
  SSL_CTX_set_mode(ctx, SSL_MODE_RELEASE_BUFFERS);

  // The certificate, then the chain after it (a Let's Encrypt fullchain.pem).
  boost::system::error_code ec;
  context->use_certificate_chain(boost::asio::buffer(*cert_pem), ec);
  if (ec) {
    ERR_clear_error();
    return InvalidArgument("cannot load the TLS certificate '" + options.cert_file +
                           "': " + ec.message() +
                           " (it must hold PEM certificates, -----BEGIN CERTIFICATE-----, the "
                           "server's first)");
  }
  X509* leaf = SSL_CTX_get0_certificate(ctx);

  Bio key_bio(BIO_new_mem_buf(key_pem->data(), static_cast<int>(key_pem->size())));
  Key key(key_bio ? PEM_read_bio_PrivateKey(key_bio.get(), nullptr, NoPassphrase, nullptr)
                  : nullptr);
  if (!key) {
    std::string reason = OpenSslReason();
    if (key_pem->find("ENCRYPTED") != std::string::npos) {
      return InvalidArgument("the TLS key '" + options.key_file +
                             "' is encrypted: campos needs it without a passphrase (openssl "
                             "pkey -in KEY -out PLAIN_KEY, then keep PLAIN_KEY readable by "
                             "campos alone)");
    }
    return InvalidArgument("cannot load the TLS key '" + options.key_file + "': " + reason +
                           " (it must hold a PEM private key, -----BEGIN PRIVATE KEY-----)");
  }
  if (leaf == nullptr || X509_check_private_key(leaf, key.get()) != 1) {
    ERR_clear_error();
    return InvalidArgument("the TLS key '" + options.key_file +
                           "' does not match the certificate '" + options.cert_file + "'");
  }
  if (SSL_CTX_use_PrivateKey(ctx, key.get()) != 1) {
    return InvalidArgument("cannot use the TLS key '" + options.key_file + "': " + OpenSslReason());
  }
  if (info != nullptr) *info = Describe(leaf);
  return context;
}

}  // namespace campos::server::http_internal
