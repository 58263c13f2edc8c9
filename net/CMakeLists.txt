# vgrasp::net_protocol — the framed protocol's per-connection state machine, clock
# offset and authentication without any I/O (the session fuzzer links only this).
file(GLOB VGRASP_NET_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/protocol/*.cpp)
vgrasp_add_library(NAME net_protocol
  SOURCES ${VGRASP_NET_PROTOCOL_SOURCES}
  PUBLIC_DEPS vgrasp::proto OpenSSL::Crypto)

# vgrasp::net — TCP sessions (Boost.Asio, C++20 coroutines) carrying the framed
# protocol: handshake, bounded conflating send queue, heartbeats, server and
# reconnecting client, optionally over TLS (OpenSSL).
file(GLOB VGRASP_NET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
vgrasp_add_library(NAME net
  SOURCES ${VGRASP_NET_SOURCES}
  PUBLIC_DEPS vgrasp::net_protocol vgrasp::proto vgrasp::io Boost::boost OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
target_compile_definitions(vgrasp_net PUBLIC BOOST_ASIO_NO_DEPRECATED)
