#pragma once
// TLS for the framed protocol (OpenSSL through Boost.Asio's ssl::stream).
//
// The threat: without it, anyone on the robot's network can read the marker
// stream, replay it, or connect as a vision server and forge poses that the
// control client would walk on. TLS gives the client a server it has verified
// against a CA it was given (and the name in the certificate), encrypts the
// stream (so the shared token in Hello is no longer clear text), and, with
// client certificates required, lets only holders of a certificate from the
// client CA connect at all. `scripts/make-certs DIR` makes a test CA and a
// server and client pair.
//
// A context is built once per process from PEM files and shared by every
// session (server) or connection (client); it is immutable once built.

#include <memory>
#include <string>

#include <boost/asio/ssl.hpp>

#include "vgrasp/net/asio.hpp"

namespace vgrasp::net {

namespace ssl = asio::ssl;

/// PEM files naming one side's identity and whom it trusts. The command-line
/// flags of every tool map one to one onto these fields (security_cli.hpp).
struct TlsFiles {
  std::string certificate;  ///< our certificate chain (server: required; client: optional client certificate)
  std::string private_key;  ///< its private key (required with `certificate`)
  std::string ca;           ///< server: CA for client certificates; client: CA the server's certificate must chain to
  bool require_client_certificate = false;  ///< server: refuse clients without a certificate from `ca`
  std::string server_name;  ///< client: name the server's certificate must carry (default: the host connected to)
  std::string flag_prefix = "--";  ///< client: how its flags are spelt in messages ("--robot-" for --robot-tls-ca)

  bool server_enabled() const { return !certificate.empty(); }
  bool client_enabled() const { return !ca.empty(); }
};

/// TLS ≥ 1.2 server context. Throws std::runtime_error naming the flag, the file
/// and what was expected when a file is missing, unreadable, not PEM, or the key
/// does not match the certificate; also when client certificates are required
/// without a CA to check them against.
std::shared_ptr<ssl::context> make_server_tls_context(const TlsFiles& files);

/// TLS ≥ 1.2 client context that verifies the server against `files.ca` (required:
/// an unverified TLS connection would protect nothing), optionally presenting a
/// client certificate. Throws std::runtime_error like make_server_tls_context.
std::shared_ptr<ssl::context> make_client_tls_context(const TlsFiles& files);

/// From the command-line flags: the server context when --tls-cert is given, null (plain
/// TCP) when no TLS flag is; throws std::runtime_error when a flag is given without the
/// one that turns TLS on, or for a bad file.
std::shared_ptr<ssl::context> server_tls_context_from_flags(const TlsFiles& files);
/// The same for a client: TLS when --tls-ca is given.
std::shared_ptr<ssl::context> client_tls_context_from_flags(const TlsFiles& files);

/// How one session uses TLS: no context = plain TCP.
struct TlsSide {
  std::shared_ptr<ssl::context> context;
  bool client = false;      ///< which side of the handshake this session is
  std::string verify_name;  ///< client: the name checked against the server's certificate (and sent as SNI)
  explicit operator bool() const { return static_cast<bool>(context); }
};

/// Readable text for a TLS error, with OpenSSL's verification result when the
/// peer's certificate was the reason ("certificate verify failed: self-signed
/// certificate in certificate chain").
std::string describe_tls_error(const boost::system::error_code& ec, SSL* ssl);

}  // namespace vgrasp::net
