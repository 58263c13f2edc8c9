# vgrasp::proto — the generated protobuf code for proto/vgrasp/v1/*.proto plus the
# pure framing codec (varint-delimited envelopes; no sockets).
vgrasp_add_library(NAME proto
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/vgrasp/v1/vgrasp.proto src/codec.cpp src/convert.cpp src/robot_convert.cpp
  PUBLIC_DEPS protobuf::libprotobuf vgrasp::vision vgrasp::control)
target_include_directories(vgrasp_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET vgrasp_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Generated code is not ours: no -Werror on it.
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/vgrasp/v1/vgrasp.pb.cc PROPERTIES COMPILE_OPTIONS "-Wno-error")

# Python bindings for the example client (scripts/examples/python_client.py).
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/python/vgrasp/v1/vgrasp_pb2.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/python
  COMMAND protobuf::protoc --python_out=${CMAKE_CURRENT_BINARY_DIR}/python
          -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/vgrasp/v1/vgrasp.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vgrasp/v1/vgrasp.proto
  COMMENT "Generating Python protobuf bindings")
add_custom_target(vgrasp_proto_python ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/python/vgrasp/v1/vgrasp_pb2.py)
