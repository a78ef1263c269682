# Example programs that use mocast from outside: examples/cpp is built here;
# examples/python gets its gRPC stubs generated here; examples/js is run by
# node with the packages of its lock file. Tests: tests/examples.

# C++: a subscriber on the encoded path, decoding with the C API.
add_executable(example_subscribe cpp/subscribe.cc)
target_link_libraries(example_subscribe PRIVATE mocast_proto mocast_decoder
  gRPC::grpc++)
set_target_properties(example_subscribe PROPERTIES OUTPUT_NAME subscribe
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/cpp)

# Python: mocast/v1/mocast_pb2.py and mocast_pb2_grpc.py in
# build/examples/python (PYTHONPATH), from Debian's protoc and
# grpc_python_plugin; nothing generated is committed.
find_program(MOCAST_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(MOCAST_GRPC_PYTHON_PLUGIN)
  set(proto ${MOCAST_SOURCE_ROOT}/proto/mocast/v1/mocast.proto)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/python)
  add_custom_command(
    OUTPUT ${out}/mocast/v1/mocast_pb2.py ${out}/mocast/v1/mocast_pb2_grpc.py
    COMMAND ${CMAKE_COMMAND} -E make_directory ${out}
    COMMAND protobuf::protoc -I ${MOCAST_SOURCE_ROOT}/proto
            --python_out=${out} --grpc_python_out=${out}
            --plugin=protoc-gen-grpc_python=${MOCAST_GRPC_PYTHON_PLUGIN}
            ${proto}
    DEPENDS ${proto}
    COMMENT "Python stubs of mocast.proto for examples/python")
  add_custom_target(example_python_stubs ALL DEPENDS
    ${out}/mocast/v1/mocast_pb2.py ${out}/mocast/v1/mocast_pb2_grpc.py)
endif()
