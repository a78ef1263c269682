file(GLOB MOCAST_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM MOCAST_CLIENT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
add_library(mocast_client ${MOCAST_CLIENT_SOURCES})
target_include_directories(mocast_client PUBLIC ${MOCAST_SOURCE_ROOT})
target_link_libraries(mocast_client PUBLIC
  mocast_motion mocast_metrics mocast_codec mocast_proto gRPC::grpc++
  CLI11::CLI11 nlohmann_json::nlohmann_json OpenSSL::Crypto)

add_executable(mocast main.cc)
target_link_libraries(mocast PRIVATE mocast_client)
