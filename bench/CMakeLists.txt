# mocast_bench_util: what the benchmarks share (mocast's own codec runner, the
# four baselines, the rate-distortion curve); the executables are thin.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

add_library(mocast_bench_util
  baseline_d16.cc
  baseline_p.cc
  baseline_raw.cc
  baseline_shared.cc
  baseline_zstd.cc
  dct.cc
  mocast_codec_runner.cc
  rd_curve.cc)
target_include_directories(mocast_bench_util PUBLIC ${MOCAST_SOURCE_ROOT})
target_link_libraries(mocast_bench_util PUBLIC mocast_codec mocast_metrics
  PRIVATE PkgConfig::ZSTD)

add_executable(codec_probe codec_probe.cc)
target_link_libraries(codec_probe PRIVATE mocast_bench_util)

add_executable(codec_oracle codec_oracle.cc)
target_link_libraries(codec_oracle PRIVATE mocast_bench_util)

add_executable(codec_rd codec_rd.cc)
target_link_libraries(codec_rd PRIVATE mocast_bench_util CLI11::CLI11
  nlohmann_json::nlohmann_json Threads::Threads)

add_executable(codec_speed codec_speed.cc)
target_link_libraries(codec_speed PRIVATE mocast_bench_util CLI11::CLI11)

# Defaults of the benchmarks' clip arguments: the development set next to the
# repository and a bundled clip.
get_filename_component(MOCAST_BENCH_BVH_DIR
  ${MOCAST_SOURCE_ROOT}/../shared/data/bvh ABSOLUTE)
target_compile_definitions(codec_rd PRIVATE
  MOCAST_DEFAULT_BVH_DIR="${MOCAST_BENCH_BVH_DIR}")
target_compile_definitions(codec_speed PRIVATE
  MOCAST_DEFAULT_SPEED_CLIP="${MOCAST_SOURCE_ROOT}/tests/data/cmu-max_131_01.bvh")

# load: the fan-out benchmark against NATS; runs the built mocastd and
# Debian's nats-server.
find_library(MOCAST_NATS_LIBRARY nats REQUIRED)
add_executable(load load.cc)
target_include_directories(load PRIVATE ${MOCAST_SOURCE_ROOT})
target_link_libraries(load PRIVATE mocast_codec mocast_proto gRPC::grpc++
  CLI11::CLI11 ${MOCAST_NATS_LIBRARY} Threads::Threads)
add_dependencies(load mocastd)
target_compile_definitions(load PRIVATE
  MOCAST_LOAD_DEFAULT_CLIP="${MOCAST_SOURCE_ROOT}/tests/data/cmu-max_131_01.bvh"
  MOCAST_LOAD_DEFAULT_MOCASTD="$<TARGET_FILE:mocastd>"
  MOCAST_LOAD_DEFAULT_OUTPUT="${MOCAST_SOURCE_ROOT}/bench/results/load.md")
