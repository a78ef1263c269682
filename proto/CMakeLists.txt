# mocast_proto: the public wire API (mocast/v1/*.proto), its generated C++
# and gRPC code, and convert.h, the one place that converts between proto
# messages and domain types. Generated headers are included as
# "mocast/v1/mocast.pb.h" and "mocast/v1/mocast.grpc.pb.h".
set(MOCAST_PROTO_FILES mocast/v1/mocast.proto)
set(MOCAST_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR})

set(MOCAST_PROTO_SOURCES)
foreach(proto ${MOCAST_PROTO_FILES})
  get_filename_component(dir ${proto} DIRECTORY)
  get_filename_component(stem ${proto} NAME_WE)
  set(base ${MOCAST_PROTO_OUT}/${dir}/${stem})
  set(outputs ${base}.pb.cc ${base}.pb.h ${base}.grpc.pb.cc ${base}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${MOCAST_PROTO_OUT}
      --grpc_out=${MOCAST_PROTO_OUT}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      ${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "Generating C++ and gRPC code from ${proto}"
    VERBATIM)
  # Generated code is not held to the project's warning flags.
  set_source_files_properties(${base}.pb.cc ${base}.grpc.pb.cc
    PROPERTIES COMPILE_OPTIONS "-w")
  list(APPEND MOCAST_PROTO_SOURCES ${base}.pb.cc ${base}.grpc.pb.cc)
endforeach()

add_library(mocast_proto ${MOCAST_PROTO_SOURCES} convert.cc)
target_include_directories(mocast_proto PUBLIC ${MOCAST_SOURCE_ROOT})
# SYSTEM: the generated headers do not trip -Wpedantic -Werror in users.
target_include_directories(mocast_proto SYSTEM PUBLIC ${MOCAST_PROTO_OUT})
target_link_libraries(mocast_proto PUBLIC
  protobuf::libprotobuf gRPC::grpc++ mocast_motion mocast_codec
  mocast_metrics absl::status absl::statusor absl::strings absl::span)
