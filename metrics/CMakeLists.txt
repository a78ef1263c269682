# Sources are globbed so that each measure can live in its own file.
file(GLOB MOCAST_METRICS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mocast_metrics ${MOCAST_METRICS_SOURCES})
target_include_directories(mocast_metrics PUBLIC ${MOCAST_SOURCE_ROOT})
target_link_libraries(mocast_metrics PUBLIC mocast_motion)
