#include "net/tls_context.hpp"

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include <cerrno>
#include <cstring>
#include <fstream>

namespace embody::server {

namespace ssl = boost::asio::ssl;

namespace {

// "" when `path` can be opened for reading, else why not (as the OS says it).
std::string unreadable(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (in) return "";
  return std::strerror(errno);
}

TlsSetup failed(std::string error) { return {nullptr, std::move(error)}; }

}  // namespace

TlsSetup make_tls_context(const std::string& cert_file, const std::string& key_file) {
  // Readability first: OpenSSL's own message for a missing file is "system lib", which names
  // neither the file nor the cause.
  if (auto why = unreadable(cert_file); !why.empty()) return failed("tls-cert '" + cert_file + "': cannot read: " + why);
  if (auto why = unreadable(key_file); !why.empty()) return failed("tls-key '" + key_file + "': cannot read: " + why);

  auto ctx = std::make_unique<ssl::context>(ssl::context::tls_server);
  // TLS 1.2 is the oldest version without known protocol breaks; every current browser speaks 1.3.
  ctx->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                   ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
  SSL_CTX_set_min_proto_version(ctx->native_handle(), TLS1_2_VERSION);

  boost::system::error_code ec;
  ctx->use_certificate_chain_file(cert_file, ec);
  if (ec) return failed("tls-cert '" + cert_file + "': not a PEM certificate (" + ec.message() + ")");
  ctx->use_private_key_file(key_file, ssl::context::pem, ec);
  // OpenSSL 3 checks the key against the certificate as it loads it; say which of the two it was.
  if (ec && ec.category() == boost::asio::error::get_ssl_category() &&
      ERR_GET_REASON(static_cast<unsigned long>(ec.value())) == X509_R_KEY_VALUES_MISMATCH)
    return failed("tls-key '" + key_file + "' is not the private key of tls-cert '" + cert_file + "'");
  if (ec) return failed("tls-key '" + key_file + "': not a PEM private key, or encrypted (" + ec.message() + ")");
  if (SSL_CTX_check_private_key(ctx->native_handle()) != 1) {
    ERR_clear_error();
    return failed("tls-key '" + key_file + "' is not the private key of tls-cert '" + cert_file + "'");
  }
  return {std::move(ctx), ""};
}

}  // namespace embody::server
