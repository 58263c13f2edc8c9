#pragma once
// The same security flags on every process (CLI11; header plus security_cli.cpp).
//
// A server (vision_server, robot_sim, inspect play):
//   --auth-token-file FILE | ROLE=FILE   tokens (auth.hpp), repeatable
//   --tls-cert, --tls-key, --tls-client-ca, --tls-require-client-cert
//   --max-clients N, --max-pending N     sessions / connections not yet admitted
//   --pending-timeout-ms MS              their TLS handshake and Hello within this
// A client, once per server it talks to (`prefix` "" for --server, "robot-" for
// the control client's --robot sim://, "source-" for vision_server --source sim://):
//   --PREFIXauth-token-file FILE, --PREFIXtls-ca, --PREFIXtls-cert, --PREFIXtls-key,
//   --PREFIXtls-server-name
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "vgrasp/net/auth.hpp"
#include "vgrasp/net/client.hpp"
#include "vgrasp/net/server.hpp"
#include "vgrasp/net/tls.hpp"

namespace vgrasp::net {

struct ServerSecurityFlags {
  std::vector<std::string> token_specs;
  TlsFiles tls;
};

struct ClientSecurityFlags {
  std::string token_file;
  TlsFiles tls;
};

/// `prefix` spells the flags of a second server in one process ("observe-" for the
/// control client's --observe-auth-token-file and so on); "" for the process's own.
inline void add_server_security_flags(CLI::App& app, ServerSecurityFlags& f, ServerOptions& o,
                                      const std::string& prefix = "") {
  const std::string p = "--" + prefix;
  f.tls.flag_prefix = p;
  app.add_option(p + "auth-token-file", f.token_specs,
                 "require a token in every Hello: FILE (any role) or ROLE=FILE (the token also proves the role: "
                 "control_client, operator, inspector, vision_server, player, simulator); repeatable; the file's "
                 "first line, chmod 600")
      ->allow_extra_args(false);
  app.add_option(p + "tls-cert", f.tls.certificate, "serve TLS with this certificate chain (PEM; see scripts/make-certs)");
  app.add_option(p + "tls-key", f.tls.private_key, "private key of " + p + "tls-cert (PEM, chmod 600)");
  app.add_option(p + "tls-client-ca", f.tls.ca, "verify client certificates against this CA (PEM)");
  app.add_flag(p + "tls-require-client-cert", f.tls.require_client_certificate,
               "refuse clients without a certificate signed by " + p + "tls-client-ca");
  app.add_option(p + "max-clients", o.max_clients, "admitted sessions at most; the next gets Error RESOURCE_EXHAUSTED")
      ->capture_default_str();
  app.add_option(p + "max-pending", o.max_pending,
                 "connections still in their TLS handshake or Hello at most; a new one pushes out the oldest")
      ->capture_default_str();
  app.add_option_function<int>(
         p + "pending-timeout-ms", [&o](int ms) { o.pending_timeout = std::chrono::milliseconds(ms); },
         "a connection must finish its TLS handshake and Hello within this (default 3000)")
      ->check(CLI::Range(100, 60000));
}

inline void add_client_security_flags(CLI::App& app, ClientSecurityFlags& f, const std::string& prefix = "",
                                      const std::string& target = "--server") {
  f.tls.flag_prefix = "--" + prefix;
  app.add_option("--" + prefix + "auth-token-file", f.token_file,
                 "token for " + target + " when it requires one (file, first line, chmod 600)");
  app.add_option("--" + prefix + "tls-ca", f.tls.ca, "connect to " + target + " with TLS, verified against this CA (PEM)");
  app.add_option("--" + prefix + "tls-cert", f.tls.certificate, "client certificate to present to " + target + " (PEM)");
  app.add_option("--" + prefix + "tls-key", f.tls.private_key, "private key of --" + prefix + "tls-cert (PEM, chmod 600)");
  app.add_option("--" + prefix + "tls-server-name", f.tls.server_name,
                 "name " + target + "'s certificate must carry (default: its host)");
}

/// Loads each FILE or ROLE=FILE; throws std::runtime_error naming the flag, the role or
/// the file (io::load_token_file's checks), or two roles sharing one token.
std::vector<TokenGrant> token_grants_from_flags(const std::vector<std::string>& specs);

/// Tokens and TLS context into `o` from the flags, and the warnings of a server that
/// listens beyond loopback without authentication or without TLS. Throws like
/// token_grants_from_flags and server_tls_context_from_flags.
void apply_server_security(const ServerSecurityFlags& f, ServerOptions& o);

/// Token (into `hello`) and TLS context (into `o`) from a client's flags.
void apply_client_security(const ClientSecurityFlags& f, ClientOptions& o, v1::Hello& hello);

}  // namespace vgrasp::net
