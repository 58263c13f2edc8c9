# vgrasp::net — TCP sessions (Boost.Asio, C++20 coroutines) carrying the framed
# protocol: handshake, bounded conflating send queue, heartbeats, server and
# reconnecting client, optionally over TLS (OpenSSL).
file(GLOB_RECURSE VGRASP_NET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
vgrasp_add_library(NAME net
  SOURCES ${VGRASP_NET_SOURCES}
  PUBLIC_DEPS vgrasp::proto vgrasp::io Boost::boost OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
target_compile_definitions(vgrasp_net PUBLIC BOOST_ASIO_NO_DEPRECATED)
