#include "vgrasp/net/auth.hpp"

#include <openssl/crypto.h>
#include <openssl/evp.h>

#include <array>

namespace vgrasp::net {
namespace {

std::array<unsigned char, 32> sha256(std::string_view s) {
  std::array<unsigned char, 32> out{};
  unsigned int n = 0;
  EVP_Digest(s.data(), s.size(), out.data(), &n, EVP_sha256(), nullptr);
  return out;
}

constexpr std::pair<v1::Role, const char*> kRoleNames[] = {
    {v1::ROLE_CONTROL_CLIENT, "control_client"}, {v1::ROLE_INSPECTOR, "inspector"},
    {v1::ROLE_OPERATOR, "operator"},             {v1::ROLE_VISION_SERVER, "vision_server"},
    {v1::ROLE_PLAYER, "player"},                 {v1::ROLE_SIMULATOR, "simulator"},
};

}  // namespace

bool tokens_equal(std::string_view a, std::string_view b) {
  const auto da = sha256(a), db = sha256(b);
  return CRYPTO_memcmp(da.data(), db.data(), da.size()) == 0;
}

std::string check_token(const std::vector<TokenGrant>& grants, const v1::Hello& hello) {
  if (grants.empty()) return {};
  if (hello.auth_token().empty()) return "authentication required: Hello carries no auth_token";
  const TokenGrant* match = nullptr;
  for (const TokenGrant& g : grants)  // all of them, whatever matched first
    if (tokens_equal(g.token, hello.auth_token()) && !match) match = &g;
  if (!match) return "authentication failed: wrong auth_token";
  if (match->role && *match->role != hello.role())
    return "authentication failed: this auth_token is for role " + role_name(*match->role) + ", the Hello says " +
           role_name(hello.role());
  return {};
}

std::string role_name(v1::Role role) {
  for (const auto& [r, name] : kRoleNames)
    if (r == role) return name;
  return "unspecified (" + std::to_string(static_cast<int>(role)) + ")";
}

std::optional<v1::Role> parse_role(std::string_view name) {
  for (const auto& [r, n] : kRoleNames)
    if (name == n) return r;
  return std::nullopt;
}

Permissions& Permissions::allow(v1::Envelope::PayloadCase payload, std::set<v1::Role> roles) {
  allowed_[payload] = std::move(roles);
  return *this;
}

std::string Permissions::check(v1::Role role, const v1::Envelope& e) const {
  const auto it = allowed_.find(e.payload_case());
  if (it == allowed_.end() || it->second.count(role)) return {};
  std::string who;
  for (v1::Role r : it->second) who += (who.empty() ? "" : ", ") + role_name(r);
  const auto* field = v1::Envelope::descriptor()->FindFieldByNumber(static_cast<int>(e.payload_case()));
  return "role " + role_name(role) + " may not send " + (field ? field->name() : std::string("this message")) +
         " (allowed: " + who + ")";
}

std::vector<std::string> Permissions::describe() const {
  std::vector<std::string> out;
  for (const auto& [payload, roles] : allowed_) {
    const auto* field = v1::Envelope::descriptor()->FindFieldByNumber(static_cast<int>(payload));
    std::string line = (field ? field->name() : std::to_string(static_cast<int>(payload))) + ":";
    for (v1::Role r : roles) line += " " + role_name(r);
    out.push_back(line);
  }
  return out;
}

std::uint64_t request_id_of(const v1::Envelope& e) {
  switch (e.payload_case()) {
    case v1::Envelope::kSetTarget: return e.set_target().request_id();
    case v1::Envelope::kModelRequest: return e.model_request().request_id();
    case v1::Envelope::kControlRequest: return e.control_request().request_id();
    case v1::Envelope::kImageRequest: return e.image_request().request_id();
    default: return 0;
  }
}

}  // namespace vgrasp::net
