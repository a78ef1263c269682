# Checks of deploy/ and of the tools it uses (scripts run by CTest).
# Exit code 77 means skipped (a tool is missing), with the reason printed.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(dir ${CMAKE_CURRENT_SOURCE_DIR})
set(mocastd $<TARGET_FILE:mocastd>)
set(mocast $<TARGET_FILE:mocast>)

add_test(NAME deploy_health
  COMMAND ${Python3_EXECUTABLE} ${dir}/health_test.py ${mocastd} ${mocast})
set_tests_properties(deploy_health PROPERTIES TIMEOUT 400 SKIP_RETURN_CODE 77)
