# mocast_server: the gRPC service (a thin adapter), the stream hub (streams,
# rate tiers, subscribers, fan-out), the metrics endpoint and the config.
# mocastd: the server executable. Every .cc but main.cc is the library.
file(GLOB MOCAST_SERVER_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM MOCAST_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
add_library(mocast_server ${MOCAST_SERVER_SOURCES})
target_include_directories(mocast_server PUBLIC ${MOCAST_SOURCE_ROOT})
target_link_libraries(mocast_server PUBLIC
  mocast_proto mocast_codec mocast_metrics mocast_motion
  gRPC::grpc++ gRPC::grpc++_reflection
  prometheus-cpp::core prometheus-cpp::pull
  CLI11::CLI11 OpenSSL::Crypto
  absl::status absl::statusor absl::strings absl::synchronization absl::time)

add_executable(mocastd main.cc)
target_link_libraries(mocastd PRIVATE mocast_server)

# server/web/: the web viewer's endpoint, in mocast_server (web/web.cmake).
include(${CMAKE_CURRENT_SOURCE_DIR}/web/web.cmake)

# server/cluster/: the NATS relay, in mocast_server (cluster/cluster.cmake).
include(${CMAKE_CURRENT_SOURCE_DIR}/cluster/cluster.cmake)
