// The server's TLS settings: one OpenSSL context built at start from --tls-cert/--tls-key and
// shared by every connection (OpenSSL contexts are safe to use from many threads once built).
#pragma once

#include <boost/asio/ssl/context.hpp>
#include <memory>
#include <string>

namespace embody::server {

struct TlsSetup {
  std::unique_ptr<boost::asio::ssl::context> context;  // null on error
  std::string error;                                    // names the file and what is wrong with it
};

// A TLS 1.2+ server context with `cert_file` (PEM, leaf first, then any intermediates) and its
// private key `key_file` (PEM, unencrypted). Errors: a file that cannot be read, is not PEM of
// the right kind, or a key that does not belong to the certificate; never throws.
TlsSetup make_tls_context(const std::string& cert_file, const std::string& key_file);

}  // namespace embody::server
