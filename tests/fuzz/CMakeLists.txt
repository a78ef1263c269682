# libFuzzer targets (configure with -DMOCAST_FUZZ=ON and clang):
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ \
#     -DMOCAST_FUZZ=ON -DMOCAST_SANITIZE=address,undefined
#   ninja -C build-fuzz fuzz_container fuzz_entropy
#   build-fuzz/tests/fuzz/fuzz_container -max_total_time=60
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOCAST_FUZZ needs clang (libFuzzer); "
                      "set -DCMAKE_CXX_COMPILER=clang++")
endif()

foreach(target fuzz_container fuzz_entropy fuzz_stream)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE mocast_codec)
  target_compile_options(${target} PRIVATE
    -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()

# The decoder's C API on packet input (seed with the golden files' packets
# or nothing: the decoders start from the golden files' headers).
add_executable(fuzz_c_api fuzz_c_api.cc)
target_link_libraries(fuzz_c_api PRIVATE mocast_codec mocast_decoder)
target_compile_definitions(fuzz_c_api PRIVATE
  MOCAST_TEST_DATA_DIR="${MOCAST_TEST_DATA_DIR}")
target_compile_options(fuzz_c_api PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
target_link_options(fuzz_c_api PRIVATE -fsanitize=fuzzer,address,undefined)
# The BVH reader and the proto-to-domain conversion (tests/data/*.bvh seed
# fuzz_bvh's corpus in .ci/run).
add_executable(fuzz_bvh fuzz_bvh.cc)
target_link_libraries(fuzz_bvh PRIVATE mocast_motion)
add_executable(fuzz_convert fuzz_convert.cc)
target_link_libraries(fuzz_convert PRIVATE mocast_proto)
foreach(target fuzz_bvh fuzz_convert)
  target_compile_options(${target} PRIVATE
    -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
