# Checks of deploy/: promtool, the dashboard's JSON, its and the alerts'
# queries against a real Prometheus scraping a live mocastd, the Kubernetes
# manifests against mocastd --help and the Dockerfile, the systemd unit,
# `mocast health`, and (with MOCAST_IMAGE_TEST=1) the container image.
# Exit code 77 means skipped (a tool is missing), with the reason printed.
set(dir ${CMAKE_CURRENT_SOURCE_DIR})
# Python 3 (with python3-yaml, scripts/setup) runs most of them; a machine
# without it still configures and builds, and those tests skip saying so.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  set(python ${Python3_EXECUTABLE})
else()
  set(python sh -c "echo 'SKIP: python3 was not found when CMake ran' && exit 77" sh)
endif()
set(mocastd $<TARGET_FILE:mocastd>)
set(mocast $<TARGET_FILE:mocast>)

add_test(NAME deploy_promtool COMMAND bash ${dir}/promtool_test.sh)
add_test(NAME deploy_dashboard_lint
  COMMAND ${python} ${dir}/dashboard_lint_test.py)
add_test(NAME deploy_live_queries
  COMMAND ${python} ${dir}/live_queries_test.py ${mocastd} ${mocast})
add_test(NAME deploy_manifests
  COMMAND ${python} ${dir}/manifests_test.py ${mocastd} ${mocast})
add_test(NAME deploy_systemd COMMAND bash ${dir}/systemd_test.sh ${mocastd})
add_test(NAME deploy_health
  COMMAND ${python} ${dir}/health_test.py ${mocastd} ${mocast})
# Slow (debootstrap and a full compile in the build stage): only with
# MOCAST_IMAGE_TEST=1, otherwise it skips saying so.
add_test(NAME deploy_image COMMAND bash ${dir}/image_test.sh)

set_tests_properties(deploy_promtool deploy_dashboard_lint deploy_systemd
  PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
set_tests_properties(deploy_live_queries deploy_manifests deploy_health
  PROPERTIES TIMEOUT 400 SKIP_RETURN_CODE 77)
set_tests_properties(deploy_image PROPERTIES TIMEOUT 5400 SKIP_RETURN_CODE 77)
