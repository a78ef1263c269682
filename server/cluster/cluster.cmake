#server / cluster / : the relay between a node's stream hub and a NATS cluster,
#in mocast_server.Its own wire messages(cluster.proto, internal to
#mocastd) and Debian's nats.c (libnats-dev).
#Debian ships a broken CMake config for nats.c(its static library is
#missing) : the shared library is found directly.
find_library(MOCAST_NATS_LIBRARY nats REQUIRED)

set(MOCAST_CLUSTER_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/cluster/cluster.proto)
set(MOCAST_CLUSTER_OUT ${CMAKE_CURRENT_BINARY_DIR}/cluster_gen)
set(MOCAST_CLUSTER_GEN
  ${MOCAST_CLUSTER_OUT}/cluster.pb.cc ${MOCAST_CLUSTER_OUT}/cluster.pb.h)
add_custom_command(
  OUTPUT ${MOCAST_CLUSTER_GEN}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${MOCAST_CLUSTER_OUT}
  COMMAND protobuf::protoc
    --proto_path=${MOCAST_SOURCE_ROOT}/proto
    --proto_path=${CMAKE_CURRENT_SOURCE_DIR}/cluster
    --cpp_out=${MOCAST_CLUSTER_OUT}
    ${MOCAST_CLUSTER_PROTO}
  DEPENDS ${MOCAST_CLUSTER_PROTO}
  COMMENT "Generating C++ code from server/cluster/cluster.proto"
  VERBATIM)
set_source_files_properties(${MOCAST_CLUSTER_OUT}/cluster.pb.cc
  PROPERTIES COMPILE_OPTIONS "-w")

file(GLOB MOCAST_CLUSTER_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/cluster/*.cc)
target_sources(mocast_server PRIVATE
  ${MOCAST_CLUSTER_SOURCES} ${MOCAST_CLUSTER_OUT}/cluster.pb.cc)
target_include_directories(mocast_server SYSTEM PRIVATE ${MOCAST_CLUSTER_OUT})
target_link_libraries(mocast_server PUBLIC ${MOCAST_NATS_LIBRARY})
