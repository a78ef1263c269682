# Tests of examples/: each runs an example against a live mocastd started on
# a free loopback port and checks what it prints against the server.
# Debian's python3-grpcio is under /usr/bin/python3 (not a pyenv python).
find_program(MOCAST_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT MOCAST_SYSTEM_PYTHON)
  return()
endif()
# docs/API.md covers every RPC, message, field and enum value of the .proto.
add_test(NAME api_doc_test
  COMMAND ${MOCAST_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/api_doc_test.py
          ${MOCAST_SOURCE_ROOT}/proto/mocast/v1/mocast.proto
          ${MOCAST_SOURCE_ROOT}/docs/API.md)

if(NOT TARGET example_python_stubs)
  return()
endif()
set(stubs ${CMAKE_BINARY_DIR}/examples/python)
set(env PYTHONPATH=${stubs}:${CMAKE_CURRENT_SOURCE_DIR})

add_test(NAME examples_python_cpp_test
  COMMAND ${MOCAST_SYSTEM_PYTHON}
          ${CMAKE_CURRENT_SOURCE_DIR}/python_cpp_examples_test.py
          $<TARGET_FILE:mocastd> $<TARGET_FILE:example_subscribe>
          ${MOCAST_SOURCE_ROOT} ${CMAKE_CURRENT_BINARY_DIR}/python_cpp)
set_tests_properties(examples_python_cpp_test PROPERTIES
  ENVIRONMENT "${env}" TIMEOUT 600)

# examples/python/subscribe_many.py: two streams on one SubscribeMany call.
add_test(NAME examples_python_many_test
  COMMAND ${MOCAST_SYSTEM_PYTHON}
          ${CMAKE_CURRENT_SOURCE_DIR}/python_many_test.py
          $<TARGET_FILE:mocastd> ${MOCAST_SOURCE_ROOT})
set_tests_properties(examples_python_many_test PROPERTIES
  ENVIRONMENT "${env}" TIMEOUT 600)

# JavaScript: `npm ci` of examples/js/package-lock.json into the build tree
# (a fixture: it needs the npm registry), then the examples run by node with
# NODE_PATH there.
find_program(MOCAST_NODE node)
find_program(MOCAST_NPM npm)
if(MOCAST_NODE AND MOCAST_NPM)
  set(js ${CMAKE_BINARY_DIR}/examples/js)
  add_test(NAME examples_js_npm_ci
    COMMAND sh -c "mkdir -p '${js}' && cp '${MOCAST_SOURCE_ROOT}/examples/js/package.json' '${MOCAST_SOURCE_ROOT}/examples/js/package-lock.json' '${js}/' && cd '${js}' && '${MOCAST_NPM}' ci --ignore-scripts --no-audit --no-fund")
  set_tests_properties(examples_js_npm_ci PROPERTIES
    FIXTURES_SETUP examples_js TIMEOUT 600)
  add_test(NAME examples_js_test
    COMMAND ${MOCAST_SYSTEM_PYTHON}
            ${CMAKE_CURRENT_SOURCE_DIR}/js_examples_test.py
            $<TARGET_FILE:mocastd> ${MOCAST_NODE} ${MOCAST_SOURCE_ROOT})
  set_tests_properties(examples_js_test PROPERTIES
    ENVIRONMENT "${env};NODE_PATH=${js}/node_modules"
    FIXTURES_REQUIRED examples_js TIMEOUT 600)
endif()
