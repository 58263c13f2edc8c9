#pragma once
// The same TLS flags on every tool (header only; the tools link CLI11 themselves).

#include <CLI/CLI.hpp>

#include "vgrasp/net/tls.hpp"

namespace vgrasp::net {

/// --tls-cert, --tls-key, --tls-client-ca, --tls-require-client-cert.
inline void add_tls_server_flags(CLI::App& app, TlsFiles& f) {
  app.add_option("--tls-cert", f.certificate, "serve TLS with this certificate chain (PEM; see scripts/make-certs)");
  app.add_option("--tls-key", f.private_key, "private key of --tls-cert (PEM, chmod 600)");
  app.add_option("--tls-client-ca", f.ca, "verify client certificates against this CA (PEM)");
  app.add_flag("--tls-require-client-cert", f.require_client_certificate,
               "refuse clients without a certificate signed by --tls-client-ca");
}

/// --tls-ca, --tls-cert, --tls-key, --tls-server-name.
inline void add_tls_client_flags(CLI::App& app, TlsFiles& f) {
  app.add_option("--tls-ca", f.ca, "connect with TLS and verify the server against this CA (PEM)");
  app.add_option("--tls-cert", f.certificate, "client certificate to present (PEM; with --tls-ca)");
  app.add_option("--tls-key", f.private_key, "private key of --tls-cert (PEM, chmod 600)");
  app.add_option("--tls-server-name", f.server_name,
                 "name the server's certificate must carry (default: the host in --server)");
}

}  // namespace vgrasp::net
