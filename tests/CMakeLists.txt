include(GoogleTest)

# Test data: the bundled clips in tests/data, and the development set in
# ../shared/data/bvh when it exists (tests that sweep it skip otherwise).
set(MOCAST_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
get_filename_component(MOCAST_DEV_BVH_DIR
  ${MOCAST_SOURCE_ROOT}/../shared/data/bvh ABSOLUTE)

# One test executable per library folder: tests/<library>/*_test.cc.
function(mocast_test_suite name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cc)
  if(NOT sources)
    return()
  endif()
  add_executable(${name}_test ${sources})
  target_link_libraries(${name}_test PRIVATE ${ARGN} GTest::gmock GTest::gtest_main)
  target_include_directories(${name}_test PRIVATE ${MOCAST_SOURCE_ROOT})
  # GCC 12's -Wmaybe-uninitialized misfires on std::regex and std::function
  # in sanitized builds (no such warning without the sanitizers).
  if(MOCAST_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${name}_test PRIVATE -Wno-maybe-uninitialized)
  endif()
  target_compile_definitions(${name}_test PRIVATE
    MOCAST_TEST_DATA_DIR="${MOCAST_TEST_DATA_DIR}"
    MOCAST_DEV_BVH_DIR="${MOCAST_DEV_BVH_DIR}"
    MOCAST_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60)
endfunction()

mocast_test_suite(motion mocast_motion)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/metrics)
  mocast_test_suite(metrics mocast_metrics)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/client)
  mocast_test_suite(client mocast_client)
  add_dependencies(client_test mocast)  # tests/client/*_cli_test.cc run it
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/codec)
  mocast_test_suite(codec mocast_codec)
  target_link_libraries(codec_test PRIVATE mocast_decoder)  # c_api_cpp_test
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server)
  mocast_test_suite(server mocast_server)
  add_dependencies(server_test mocastd)  # tests/server/mocastd_test.cc runs it
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cluster)
  # Real nats-server and mocastd processes (tests/cluster/cluster_util.h).
  mocast_test_suite(cluster mocast_server)
  add_dependencies(cluster_test mocastd mocast)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench)
  mocast_test_suite(bench mocast_bench_util)
endif()
add_subdirectory(c_api)
add_subdirectory(examples)
if(MOCAST_FUZZ)
  add_subdirectory(fuzz)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/deploy)
  add_subdirectory(deploy)  # checks of deploy/ (scripts run by CTest)
endif()
