# The web viewer (server/web/): its endpoint's sources join mocast_server;
# its static files, and three.js from Debian's libjs-three, are copied into
# the build output (never fetched from a CDN), where the endpoint serves
# them from: ${MOCAST_WEB_STATIC_DIR}.
find_package(civetweb CONFIG REQUIRED)
file(GLOB MOCAST_WEB_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/web/*.cc)
target_sources(mocast_server PRIVATE ${MOCAST_WEB_SOURCES})
target_link_libraries(mocast_server PUBLIC
  civetweb::civetweb nlohmann_json::nlohmann_json)

set(MOCAST_WEB_STATIC_DIR ${CMAKE_CURRENT_BINARY_DIR}/web/static)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/web/web_endpoint.cc
  PROPERTIES COMPILE_DEFINITIONS
  "MOCAST_WEB_STATIC_DIR=\"${MOCAST_WEB_STATIC_DIR}\"")

set(MOCAST_THREE_JS_DIR /usr/share/javascript/three CACHE PATH
  "three.js (Debian's libjs-three), vendored into the web viewer")
file(GLOB MOCAST_WEB_STATIC_FILES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/web/static/*)
set(MOCAST_WEB_OUTPUTS)
foreach(source ${MOCAST_WEB_STATIC_FILES})
  get_filename_component(name ${source} NAME)
  list(APPEND MOCAST_WEB_COPIES "${source}|${name}")
endforeach()
# The relative import in OrbitControls.js ("../../../build/three.module.js")
# holds in this layout.
foreach(vendored build/three.module.js examples/jsm/controls/OrbitControls.js)
  if(EXISTS ${MOCAST_THREE_JS_DIR}/${vendored})
    list(APPEND MOCAST_WEB_COPIES
      "${MOCAST_THREE_JS_DIR}/${vendored}|vendor/three/${vendored}")
  else()
    message(WARNING "${MOCAST_THREE_JS_DIR}/${vendored} is missing "
      "(install libjs-three: scripts/setup); the web viewer cannot draw")
  endif()
endforeach()
foreach(copy ${MOCAST_WEB_COPIES})
  string(REPLACE "|" ";" pair ${copy})
  list(GET pair 0 source)
  list(GET pair 1 target)
  add_custom_command(OUTPUT ${MOCAST_WEB_STATIC_DIR}/${target}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source}
      ${MOCAST_WEB_STATIC_DIR}/${target}
    DEPENDS ${source}
    COMMENT "web viewer: ${target}")
  list(APPEND MOCAST_WEB_OUTPUTS ${MOCAST_WEB_STATIC_DIR}/${target})
endforeach()
add_custom_target(mocast_web_static ALL DEPENDS ${MOCAST_WEB_OUTPUTS})
add_dependencies(mocast_server mocast_web_static)
