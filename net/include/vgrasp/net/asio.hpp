#pragma once
// Boost 1.74's asio/awaitable.hpp uses std::exchange without including <utility>.
#include <utility>

#include <boost/asio.hpp>

namespace vgrasp::net {
namespace asio = boost::asio;
using tcp = asio::ip::tcp;
}  // namespace vgrasp::net
