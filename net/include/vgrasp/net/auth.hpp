#pragma once
// Who a peer is and what it may send.
//
// Tokens: a server holds one or more grants, each a shared secret optionally bound
// to one role. A Hello must carry the secret of some grant, and when that grant
// names a role the Hello must declare that role: with bound tokens the role in
// Hello is vouched for, not self-declared. Secrets are compared through SHA-256
// digests with OpenSSL's CRYPTO_memcmp, so neither the content nor the length of a
// wrong guess shows in the time taken.
//
// Permissions: each server lists, per command, the roles that may send it; a
// command from any other role is answered with Error PERMISSION_DENIED (not fatal)
// and not executed. Without tokens the role is whatever the peer says, which guards
// against mistakes, not attackers.
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "vgrasp/v1/vgrasp.pb.h"

namespace vgrasp::net {

struct TokenGrant {
  std::string token;
  std::optional<v1::Role> role;  ///< empty: the token is valid for any role
  std::string source;            ///< where it came from (a file name), for messages only
};

/// Constant-time equality of two secrets of any lengths.
bool tokens_equal(std::string_view a, std::string_view b);

/// Empty when `hello` is authenticated by one of `grants` (always when `grants` is
/// empty); else the reason, for Error UNAUTHENTICATED. Every grant is compared, so
/// the time does not tell which one nearly matched.
std::string check_token(const std::vector<TokenGrant>& grants, const v1::Hello& hello);

/// "control_client", "inspector", "operator", "vision_server", "player", "simulator".
std::string role_name(v1::Role role);
std::optional<v1::Role> parse_role(std::string_view name);

/// Per payload, the roles allowed to send it; payloads not listed are left to the
/// server's own handler (which answers UNEXPECTED_MESSAGE for what it does not take).
class Permissions {
 public:
  Permissions& allow(v1::Envelope::PayloadCase payload, std::set<v1::Role> roles);
  /// Empty when `role` may send `e`, else the reason.
  std::string check(v1::Role role, const v1::Envelope& e) const;
  /// One line per listed payload: "set_target: control_client, operator".
  std::vector<std::string> describe() const;

 private:
  std::map<v1::Envelope::PayloadCase, std::set<v1::Role>> allowed_;
};

/// The request id a command carries (SetTarget, ModelRequest), 0 for others: for replies.
std::uint64_t request_id_of(const v1::Envelope& e);

}  // namespace vgrasp::net
