# Control benchmarks: plain executables that print their figures (see README of each file).
#   walking_bench: per-tick cost and ZMP tracking of the walking generators.
#   arm_ik_bench:  analytic arm IK against orocos KDL's NR_JL and LMA solvers (when found).
vgrasp_add_executable(NAME walking_bench SOURCES walking_bench.cpp DEPS vgrasp::common)

# Debian's liborocos-kdl-dev ships a CMake config (orocos_kdl-config.cmake) that sets
# orocos_kdl_INCLUDE_DIRS and orocos_kdl_LIBRARIES (= orocos-kdl); no imported target.
find_package(orocos_kdl QUIET)
if(orocos_kdl_FOUND)
  vgrasp_add_executable(NAME arm_ik_bench SOURCES arm_ik_bench.cpp DEPS vgrasp::common ${orocos_kdl_LIBRARIES})
  target_include_directories(arm_ik_bench SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
else()
  message(STATUS "orocos_kdl not found: arm_ik_bench (IK vs KDL) is not built")
endif()
