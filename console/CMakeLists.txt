# console: the operator's web console (Boost.Beast HTTP + WebSocket) and its page.
vgrasp_add_library(NAME console_lib
  SOURCES src/console.cpp
  PUBLIC_DEPS vgrasp::net vgrasp::io vgrasp::common nlohmann_json::nlohmann_json OpenSSL::Crypto)
vgrasp_add_executable(NAME console SOURCES src/main.cpp DEPS vgrasp::console_lib CLI11::CLI11)

# The page: src/ bundled by esbuild (from npm, pinned by package-lock.json; scripts/setup
# runs `npm ci`) into the build folder, which the console serves by default. Without the
# npm packages the console still builds; it then needs --web DIR.
set(web_src ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_out ${CMAKE_CURRENT_BINARY_DIR}/web)
file(GLOB web_sources CONFIGURE_DEPENDS ${web_src}/src/*)
if(EXISTS ${web_src}/node_modules/.bin/esbuild)
  add_custom_command(OUTPUT ${web_out}/console.js ${web_out}/index.html ${web_out}/console.css
    COMMAND ${CMAKE_COMMAND} -E make_directory ${web_out}
    COMMAND ${web_src}/node_modules/.bin/esbuild ${web_src}/src/main.js --bundle --format=esm --target=es2020
            --log-level=warning --outfile=${web_out}/console.js
    COMMAND ${CMAKE_COMMAND} -E copy ${web_src}/src/index.html ${web_src}/src/console.css ${web_out}/
    DEPENDS ${web_sources} ${web_src}/package-lock.json
    COMMENT "console: bundling the page with esbuild")
  add_custom_target(console_web ALL DEPENDS ${web_out}/console.js ${web_out}/index.html ${web_out}/console.css)
  add_dependencies(console console_web)
else()
  message(STATUS "console: ${web_src}/node_modules missing (run scripts/setup): the page is not built")
endif()
target_compile_definitions(console PRIVATE VGRASP_CONSOLE_WEB_DIR="${web_out}"
  VGRASP_CONSOLE_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples/stereo")
