// A self-signed certificate for localhost / 127.0.0.1 and its private key, made with OpenSSL at
// test time (EC P-256: generated in microseconds, unlike RSA) and written as PEM files, so that
// no key material lives in the repository.
#pragma once

#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

namespace embody::test {

struct TestCertificate {
  std::filesystem::path cert;  // PEM certificate; also the client's only trusted root
  std::filesystem::path key;   // PEM private key, unencrypted
};

namespace detail {

inline void check(bool ok, const char* what) {
  if (!ok) throw std::runtime_error(std::string("test certificate: ") + what + " failed");
}

inline void add_extension(X509* x, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, x, x, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  check(ext != nullptr, value);
  check(X509_add_ext(x, ext, -1) == 1, "X509_add_ext");
  X509_EXTENSION_free(ext);
}

inline void write_pem(const std::filesystem::path& path, const std::function<int(FILE*)>& write) {
  FILE* f = std::fopen(path.c_str(), "w");
  check(f != nullptr, "fopen");
  const int ok = write(f);
  std::fclose(f);
  check(ok == 1, "PEM write");
}

}  // namespace detail

// Writes `<name>.crt` and `<name>.key` into `dir`. Each call makes a fresh key, so two calls give
// a certificate and a key that do not belong together (the mismatch test).
inline TestCertificate make_test_certificate(const std::filesystem::path& dir, const std::string& name = "server") {
  using detail::check;
  std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> key(EVP_EC_gen("P-256"), EVP_PKEY_free);
  check(key != nullptr, "EVP_EC_gen");
  std::unique_ptr<X509, decltype(&X509_free)> x(X509_new(), X509_free);
  check(x != nullptr, "X509_new");
  X509_set_version(x.get(), 2);  // v3, for the extensions
  ASN1_INTEGER_set(X509_get_serialNumber(x.get()), 1);
  X509_gmtime_adj(X509_getm_notBefore(x.get()), -60);        // a minute of clock skew
  X509_gmtime_adj(X509_getm_notAfter(x.get()), 24 * 3600);   // one day, as `openssl req -days 1`
  X509_set_pubkey(x.get(), key.get());
  X509_NAME* subject = X509_get_subject_name(x.get());
  X509_NAME_add_entry_by_txt(subject, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("localhost"), -1, -1, 0);
  X509_set_issuer_name(x.get(), subject);
  // What `openssl req -x509` writes, plus the names a client checks the server against.
  detail::add_extension(x.get(), NID_basic_constraints, "critical,CA:TRUE");
  detail::add_extension(x.get(), NID_subject_key_identifier, "hash");
  detail::add_extension(x.get(), NID_subject_alt_name, "DNS:localhost,IP:127.0.0.1");
  check(X509_sign(x.get(), key.get(), EVP_sha256()) > 0, "X509_sign");

  TestCertificate out{dir / (name + ".crt"), dir / (name + ".key")};
  detail::write_pem(out.cert, [&](FILE* f) { return PEM_write_X509(f, x.get()); });
  detail::write_pem(out.key, [&](FILE* f) {
    return PEM_write_PrivateKey(f, key.get(), nullptr, nullptr, 0, nullptr, nullptr);
  });
  return out;
}

}  // namespace embody::test
