# Tests of the decoder's C API from C: against the build tree's library,
# and against the library installed with `cmake --install` and found with
# pkg-config.
add_executable(c_api_test c_api_test.c)
set_target_properties(c_api_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)
target_link_libraries(c_api_test PRIVATE mocast_decoder m)
add_test(NAME c_api_test COMMAND c_api_test ${MOCAST_TEST_DATA_DIR})

find_program(MOCAST_PKG_CONFIG pkg-config)
if(MOCAST_PKG_CONFIG)
  add_test(NAME c_api_installed_test
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/installed_test.sh ${CMAKE_BINARY_DIR}
            ${CMAKE_CURRENT_SOURCE_DIR}/c_api_test.c ${MOCAST_TEST_DATA_DIR}
            ${CMAKE_C_COMPILER} ${CMAKE_CURRENT_BINARY_DIR}/installed)
  set_tests_properties(c_api_installed_test PROPERTIES TIMEOUT 300)
endif()
