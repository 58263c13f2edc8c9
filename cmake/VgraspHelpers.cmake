# Project-wide helpers: warnings, one call per library, test and benchmark.

# vgrasp_warnings(target): -Wall -Wextra on our own code; errors when VGRASP_WERROR.
function(vgrasp_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
  if(VGRASP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(VGRASP_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# vgrasp_add_library(NAME name SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# Creates target vgrasp_<name> with alias vgrasp::<name>; headers under include/.
function(vgrasp_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(vgrasp_${ARG_NAME} STATIC ${ARG_SOURCES})
  add_library(vgrasp::${ARG_NAME} ALIAS vgrasp_${ARG_NAME})
  target_include_directories(vgrasp_${ARG_NAME} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(vgrasp_${ARG_NAME} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(vgrasp_${ARG_NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  vgrasp_warnings(vgrasp_${ARG_NAME})
endfunction()

# vgrasp_add_executable(NAME name SOURCES ... DEPS ...)
function(vgrasp_add_executable)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS})
  vgrasp_warnings(${ARG_NAME})
endfunction()

# vgrasp_add_test(SOURCE file.cpp DEPS ... [LABELS ...] [TIMEOUT s] [SERIAL])
# One executable per test file, named after it; every TEST in it becomes a CTest test.
# SERIAL: never run beside other tests (timing-sensitive loopback tests).
function(vgrasp_add_test)
  cmake_parse_arguments(ARG "SERIAL" "SOURCE;TIMEOUT" "DEPS;LABELS" ${ARGN})
  get_filename_component(name ${ARG_SOURCE} NAME_WE)
  add_executable(${name} ${ARG_SOURCE})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  vgrasp_warnings(${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set(serial FALSE)
  if(ARG_SERIAL)
    set(serial TRUE)
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}" RUN_SERIAL ${serial}
    DISCOVERY_TIMEOUT 60)
endfunction()

# vgrasp_add_tests(GLOB pattern DEPS ... [LABELS ...] [SERIAL]): every *_test.cpp matching the pattern.
function(vgrasp_add_tests)
  cmake_parse_arguments(ARG "SERIAL" "GLOB;TIMEOUT" "DEPS;LABELS" ${ARGN})
  file(GLOB files CONFIGURE_DEPENDS ${ARG_GLOB})
  set(serial)
  if(ARG_SERIAL)
    set(serial SERIAL)
  endif()
  foreach(f ${files})
    vgrasp_add_test(SOURCE ${f} DEPS ${ARG_DEPS} LABELS ${ARG_LABELS} TIMEOUT ${ARG_TIMEOUT} ${serial})
  endforeach()
endfunction()

# vgrasp_add_bench(SOURCE file.cpp DEPS ...): a Google Benchmark executable.
function(vgrasp_add_bench)
  cmake_parse_arguments(ARG "" "SOURCE;MAIN" "DEPS" ${ARGN})
  get_filename_component(name ${ARG_SOURCE} NAME_WE)
  add_executable(${name} ${ARG_SOURCE})
  if(ARG_MAIN STREQUAL "own")
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  else()
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main)
  endif()
  vgrasp_warnings(${name})
endfunction()
