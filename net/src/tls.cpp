#include "vgrasp/net/tls.hpp"

#include <sys/stat.h>

#include <filesystem>
#include <stdexcept>

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include "vgrasp/io/log.hpp"

namespace vgrasp::net {

namespace {

[[noreturn]] void fail(const std::string& flag, const std::string& file, const std::string& what) {
  throw std::runtime_error(flag + " '" + file + "': " + what);
}

void require_readable(const std::string& flag, const std::string& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) fail(flag, file, "no such file (expected a PEM file)");
}

// The last OpenSSL error on this thread, for messages; clears the queue.
std::string openssl_error(const boost::system::error_code& ec) {
  std::string text = ec.message();
  ERR_clear_error();
  return text;
}

std::shared_ptr<ssl::context> base_context(ssl::context::method method) {
  auto ctx = std::make_shared<ssl::context>(method);
  ctx->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                   ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
  SSL_CTX_set_min_proto_version(ctx->native_handle(), TLS1_2_VERSION);
  return ctx;
}

void load_identity(ssl::context& ctx, const TlsFiles& f, const std::string& cert_flag, const std::string& key_flag) {
  if (f.private_key.empty()) throw std::runtime_error(cert_flag + " needs " + key_flag + " (its private key)");
  require_readable(cert_flag, f.certificate);
  require_readable(key_flag, f.private_key);
  boost::system::error_code ec;
  ctx.use_certificate_chain_file(f.certificate, ec);
  if (ec) fail(cert_flag, f.certificate, "not a PEM certificate chain: " + openssl_error(ec));
  ctx.use_private_key_file(f.private_key, ssl::context::pem, ec);
  const bool mismatch = ec && ERR_GET_REASON(static_cast<unsigned long>(ec.value())) == X509_R_KEY_VALUES_MISMATCH;
  if (ec && !mismatch) fail(key_flag, f.private_key, "not a PEM private key: " + openssl_error(ec));
  if (mismatch || SSL_CTX_check_private_key(ctx.native_handle()) != 1) {
    ERR_clear_error();
    fail(key_flag, f.private_key, "does not match the certificate in " + f.certificate);
  }
  struct stat st {};
  if (::stat(f.private_key.c_str(), &st) == 0 && (st.st_mode & 077) != 0)
    log::warn("{} '{}' is readable by group or others (chmod 600 it)", key_flag, f.private_key);
}

void load_ca(ssl::context& ctx, const std::string& flag, const std::string& file) {
  require_readable(flag, file);
  boost::system::error_code ec;
  ctx.load_verify_file(file, ec);
  if (ec) fail(flag, file, "not a PEM CA certificate: " + openssl_error(ec));
}

}  // namespace

std::shared_ptr<ssl::context> make_server_tls_context(const TlsFiles& f) {
  const std::string& p = f.flag_prefix;
  if (f.certificate.empty()) throw std::runtime_error(p + "tls-cert: a server certificate is required for TLS");
  auto ctx = base_context(ssl::context::tls_server);
  load_identity(*ctx, f, p + "tls-cert", p + "tls-key");
  if (f.require_client_certificate && f.ca.empty())
    throw std::runtime_error(p + "tls-require-client-cert needs " + p +
                             "tls-client-ca (the CA to check client certificates against)");
  if (!f.ca.empty()) {
    load_ca(*ctx, p + "tls-client-ca", f.ca);
    // Offer the CA's name to clients so they pick the right certificate.
    if (STACK_OF(X509_NAME)* names = SSL_load_client_CA_file(f.ca.c_str())) SSL_CTX_set_client_CA_list(ctx->native_handle(), names);
    ctx->set_verify_mode(f.require_client_certificate ? ssl::verify_peer | ssl::verify_fail_if_no_peer_cert
                                                      : ssl::verify_peer);
  } else {
    ctx->set_verify_mode(ssl::verify_none);
  }
  return ctx;
}

std::shared_ptr<ssl::context> make_client_tls_context(const TlsFiles& f) {
  const std::string& p = f.flag_prefix;
  if (f.ca.empty())
    throw std::runtime_error(p + "tls-ca: the CA that signed the server's certificate is required for TLS "
                                 "(an unverified server could be anyone)");
  auto ctx = base_context(ssl::context::tls_client);
  load_ca(*ctx, p + "tls-ca", f.ca);
  ctx->set_verify_mode(ssl::verify_peer);
  if (!f.certificate.empty()) load_identity(*ctx, f, p + "tls-cert", p + "tls-key");
  else if (!f.private_key.empty()) throw std::runtime_error(p + "tls-key needs " + p + "tls-cert (the client certificate)");
  return ctx;
}

std::shared_ptr<ssl::context> server_tls_context_from_flags(const TlsFiles& f) {
  if (f.server_enabled()) return make_server_tls_context(f);
  if (!f.ca.empty() || !f.private_key.empty() || f.require_client_certificate)
    throw std::runtime_error(f.flag_prefix + "tls-client-ca / " + f.flag_prefix + "tls-key / " + f.flag_prefix +
                             "tls-require-client-cert need " + f.flag_prefix + "tls-cert (the server certificate)");
  return nullptr;
}

std::shared_ptr<ssl::context> client_tls_context_from_flags(const TlsFiles& f) {
  if (f.client_enabled()) return make_client_tls_context(f);
  if (!f.certificate.empty() || !f.private_key.empty() || !f.server_name.empty())
    throw std::runtime_error(f.flag_prefix + "tls-cert / " + f.flag_prefix + "tls-key / " + f.flag_prefix +
                             "tls-server-name need " + f.flag_prefix + "tls-ca (TLS is off without it)");
  return nullptr;
}

std::string describe_tls_error(const boost::system::error_code& ec, SSL* ssl) {
  std::string text = ec.message();
  if (ssl != nullptr) {
    const long v = SSL_get_verify_result(ssl);
    if (v != X509_V_OK) text += ": " + std::string(X509_verify_cert_error_string(v));
  }
  ERR_clear_error();
  return text;
}

}  // namespace vgrasp::net
