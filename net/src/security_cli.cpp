#include "vgrasp/net/security_cli.hpp"

#include <filesystem>
#include <stdexcept>

#include "vgrasp/io/log.hpp"
#include "vgrasp/io/token_file.hpp"

namespace vgrasp::net {

std::vector<TokenGrant> token_grants_from_flags(const std::vector<std::string>& specs) {
  std::vector<TokenGrant> out;
  for (const std::string& spec : specs) {
    TokenGrant g;
    std::string file = spec;
    const auto eq = spec.find('=');
    // ROLE=FILE, unless the whole thing names an existing file (a path with '=' in it).
    if (eq != std::string::npos && !std::filesystem::exists(spec)) {
      const std::string role = spec.substr(0, eq);
      g.role = parse_role(role);
      if (!g.role)
        throw std::runtime_error("--auth-token-file " + spec + ": unknown role '" + role +
                                 "' (expected control_client, operator, inspector, vision_server, player or simulator)");
      file = spec.substr(eq + 1);
    }
    try {
      g.token = io::load_token_file(file);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("--auth-token-file: ") + e.what());
    }
    g.source = file;
    for (const TokenGrant& other : out)
      if (tokens_equal(other.token, g.token) && other.role != g.role)
        throw std::runtime_error("--auth-token-file: " + file + " holds the same token as " + other.source +
                                 " for another role; give each role its own token");
    out.push_back(std::move(g));
  }
  return out;
}

void apply_server_security(const ServerSecurityFlags& f, ServerOptions& o) {
  try {
    o.session.tokens = token_grants_from_flags(f.token_specs);
  } catch (const std::exception& e) {
    std::string what = e.what();
    if (f.tls.flag_prefix != "--" && what.rfind("--auth-token-file", 0) == 0) what = f.tls.flag_prefix + what.substr(2);
    throw std::runtime_error(what);
  }
  o.tls = server_tls_context_from_flags(f.tls);
  const bool loopback = o.bind_address == "127.0.0.1" || o.bind_address == "::1";
  if (!loopback && o.session.tokens.empty() && !f.tls.require_client_certificate)
    log::warn("listening on {} without --auth-token-file or --tls-require-client-cert: anyone on the network can "
              "read the stream and send commands",
              o.bind_address);
  if (!loopback && !o.tls)
    log::warn("listening on {} without TLS (--tls-cert): the stream and the token travel in clear text", o.bind_address);
}

void apply_client_security(const ClientSecurityFlags& f, ClientOptions& o, v1::Hello& hello) {
  if (!f.token_file.empty()) hello.set_auth_token(io::load_token_file(f.token_file));
  o.tls = client_tls_context_from_flags(f.tls);
  o.tls_server_name = f.tls.server_name;
}

}  // namespace vgrasp::net
