include(GoogleTest)
# Pure-algorithm tests: one executable per *_test.cpp under tests/common/<area>/.
vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/common/*/*_test.cpp DEPS vgrasp::common vgrasp::stereo_experiments LABELS unit)
# The experiment drivers (the paper's experiments reproduced).
vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/experiments/*_test.cpp DEPS vgrasp::stereo_experiments LABELS unit)

if(NOT VGRASP_COMMON_ONLY)
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/proto/*_test.cpp DEPS vgrasp::proto LABELS unit)
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/io/*_test.cpp DEPS vgrasp::io vgrasp::stereo_experiments LABELS unit)
  # The protocol's state machine, clock offset and authentication, without sockets.
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/net_protocol/*_test.cpp DEPS vgrasp::net_protocol LABELS unit)
endif()

if(NOT VGRASP_COMMON_ONLY)
  # Loopback integration tests: real servers on ephemeral ports, real clients.
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/net/*_test.cpp
    DEPS vgrasp::vision_server_lib vgrasp::inspect_lib vgrasp::stereo_experiments LABELS integration TIMEOUT 120 SERIAL)
  target_compile_definitions(tls_test PRIVATE VGRASP_MAKE_CERTS="${PROJECT_SOURCE_DIR}/scripts/make-certs")
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/control_client_net/*_test.cpp
    DEPS vgrasp::vision_server_lib vgrasp::control_client_lib vgrasp::sim_world LABELS integration TIMEOUT 120 SERIAL)
endif()

if(NOT VGRASP_COMMON_ONLY AND EXISTS /usr/bin/python3)
  # The protocol from another language: Debian's python3-protobuf against a live server.
  add_test(NAME python_example_client
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.sh $<TARGET_FILE:vision_server> ${PROJECT_BINARY_DIR}/proto/python)
  set_tests_properties(python_example_client PROPERTIES LABELS integration TIMEOUT 60)
  # inspect record under SIGINT / SIGTERM: nothing received is lost, no partial tail.
  add_test(NAME inspect_record_signals
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/record_signal_test.py ${PROJECT_BINARY_DIR})
  set_tests_properties(inspect_record_signals PROPERTIES LABELS integration TIMEOUT 60)
  # The plotting scripts (matplotlib): the figures they draw and their errors on bad data.
  add_test(NAME plot_scripts COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/plot_scripts_test.py ${PROJECT_SOURCE_DIR})
  set_tests_properties(plot_scripts PROPERTIES LABELS integration TIMEOUT 120)
  # TLS through the command lines: make-certs, vision_server, inspect, control_client.
  add_test(NAME tls_processes COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/tls_processes_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(tls_processes PROPERTIES LABELS integration TIMEOUT 120 RUN_SERIAL TRUE)
  # The issue-2 streaming demo: two processes on loopback.
  add_test(NAME demo_two_processes COMMAND ${PROJECT_SOURCE_DIR}/scripts/demo-stream 2)
  set_tests_properties(demo_two_processes PROPERTIES LABELS integration TIMEOUT 120
    ENVIRONMENT "BUILD_DIR=${PROJECT_BINARY_DIR}" RUN_SERIAL TRUE)
endif()

if(NOT VGRASP_COMMON_ONLY)
  # The control client's behaviour against fake robots (no sockets).
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/control_client/*_test.cpp
    DEPS vgrasp::control_client_lib LABELS unit TIMEOUT 120)
endif()

if(NOT VGRASP_COMMON_ONLY)
  # Command-line tools end to end.
  vgrasp_add_test(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/tools/calibrate_tool_test.cpp
    DEPS vgrasp::io vgrasp::vision opencv_imgcodecs LABELS integration TIMEOUT 120)
  target_compile_definitions(calibrate_tool_test PRIVATE VGRASP_CALIBRATE_BIN="$<TARGET_FILE:calibrate>")
  add_dependencies(calibrate_tool_test calibrate)
  vgrasp_add_test(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/tools/detect_tool_test.cpp
    DEPS vgrasp::io vgrasp::inspect_lib nlohmann_json::nlohmann_json opencv_imgcodecs opencv_videoio
    LABELS integration TIMEOUT 120)
  target_compile_definitions(detect_tool_test PRIVATE VGRASP_DETECT_BIN="$<TARGET_FILE:detect>")
  add_dependencies(detect_tool_test detect)
  # The detect example (README, docs/perception.md) on the shipped photos: nine frames, some FOUND.
  add_test(NAME detect_shipped_example
    COMMAND detect --calib ${PROJECT_SOURCE_DIR}/examples/markers/camera.yaml
            --picks ${PROJECT_SOURCE_DIR}/examples/markers/picks.csv -o ${PROJECT_BINARY_DIR}/detect_example.jsonl
            ${PROJECT_SOURCE_DIR}/examples/markers)
  set_tests_properties(detect_shipped_example PROPERTIES LABELS integration TIMEOUT 60
    PASS_REGULAR_EXPRESSION "detect: 9 frames: FOUND [1-9]")
  vgrasp_add_test(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/tools/model_tool_test.cpp
    DEPS vgrasp::io vgrasp::stereo_experiments nlohmann_json::nlohmann_json LABELS integration TIMEOUT 120)
  target_compile_definitions(model_tool_test PRIVATE VGRASP_MODEL_BIN="$<TARGET_FILE:model>"
    VGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(model_tool_test model)
  # The example that ships with the repository, in one line (README).
  add_test(NAME model_shipped_example
    COMMAND model run ${PROJECT_SOURCE_DIR}/examples/stereo/scene.yaml --out ${PROJECT_BINARY_DIR}/model_example_out)
  set_tests_properties(model_shipped_example PROPERTIES LABELS integration TIMEOUT 60)
endif()

if(NOT VGRASP_COMMON_ONLY)
  # The simulator's world and judge (no sockets).
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/sim/*_test.cpp DEPS vgrasp::sim_world LABELS unit TIMEOUT 120)
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/sim_physics/*_test.cpp DEPS vgrasp::sim_physics vgrasp::sim_world LABELS unit TIMEOUT 300)
  # Whole trials in one process (world, detector, behaviour): placements the trials found failing.
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/sim_trials/*_test.cpp DEPS vgrasp::sim_trials_lib LABELS unit TIMEOUT 120)
endif()

if(NOT VGRASP_COMMON_ONLY AND EXISTS /usr/bin/python3)
  # The tests' fault-injecting proxy as a process (between network namespaces).
  add_executable(fault_proxy ${CMAKE_CURRENT_SOURCE_DIR}/support/fault_proxy_main.cpp)
  target_link_libraries(fault_proxy PRIVATE CLI11::CLI11 Threads::Threads)
  # The main job's closed loop: robot_sim, vision_server and control_client as three
  # processes on loopback (lockstep clock), asserting the judge's outcome; two_machines puts
  # the control client in another network namespace, behind the fault proxy (skipped, exit
  # 77, without root and iproute2).
  foreach(scenario easy physics unreachable kill_vision restart_vision secured two_machines)
    add_test(NAME closed_loop_${scenario}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/sim/closed_loop_test.py ${PROJECT_BINARY_DIR} ${scenario})
    set_tests_properties(closed_loop_${scenario} PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE
      SKIP_RETURN_CODE 77)
  endforeach()
endif()

if(NOT VGRASP_COMMON_ONLY)
  # dds_bridge: conversions and the wire bytes (in-process, loopback-only DDS), the ROS 2
  # interface package against the IDL.
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/dds_bridge/*_test.cpp DEPS vgrasp::dds_bridge_lib LABELS unit TIMEOUT 60)
  # Vision servers, bridges, a control client and DDS subscribers as processes on one domain.
  add_test(NAME dds_bridge_processes COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/dds_bridge_test.py ${PROJECT_BINARY_DIR})
  set_tests_properties(dds_bridge_processes PROPERTIES LABELS integration TIMEOUT 180 RUN_SERIAL TRUE)
endif()

if(NOT VGRASP_COMMON_ONLY AND TARGET console_web AND EXISTS /usr/bin/chromium)
  # The operator console in a real browser (chromium headless, puppeteer-core from npm)
  # against robot_sim, vision_server, the console and control_client on loopback.
  find_program(NODE node REQUIRED)
  add_test(NAME console_browser
    COMMAND ${NODE} ${PROJECT_SOURCE_DIR}/console/web/test/console_test.mjs ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/console_screenshots)
  set_tests_properties(console_browser PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE)
endif()
if(NOT VGRASP_COMMON_ONLY AND EXISTS ${PROJECT_SOURCE_DIR}/console/web/node_modules/gltf-validator)
  # The shipped example's scene.gltf through the Khronos glTF-Validator (npm).
  find_program(NODE node REQUIRED)
  set_tests_properties(model_shipped_example PROPERTIES FIXTURES_SETUP model_example_gltf)
  add_test(NAME gltf_validator
    COMMAND ${NODE} ${PROJECT_SOURCE_DIR}/console/web/test/gltf_validate.mjs ${PROJECT_BINARY_DIR}/model_example_out/scene.gltf)
  set_tests_properties(gltf_validator PROPERTIES LABELS integration TIMEOUT 60 FIXTURES_REQUIRED model_example_gltf
    PASS_REGULAR_EXPRESSION "scene.gltf: 0 errors")
endif()
