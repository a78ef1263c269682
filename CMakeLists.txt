cmake_minimum_required(VERSION 3.25)
project(mocast VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(MOCAST_WERROR "Treat warnings as errors" OFF)
set(MOCAST_SANITIZE "" CACHE STRING
    "Sanitizers to build with, e.g. address,undefined (empty: none)")
option(MOCAST_FUZZ "Build libFuzzer targets (needs clang)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

add_compile_options(-Wall -Wextra -Wpedantic)
if(MOCAST_WERROR)
  add_compile_options(-Werror)
endif()
if(MOCAST_SANITIZE)
  add_compile_options(-fsanitize=${MOCAST_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${MOCAST_SANITIZE})
endif()

find_package(absl REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)
find_package(GTest REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)

# Headers are included as "motion/bvh.h", "metrics/error_measures.h", ...
set(MOCAST_SOURCE_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(motion)
add_subdirectory(proto)
add_subdirectory(codec)
add_subdirectory(metrics)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(bench)
add_subdirectory(examples)

enable_testing()
add_subdirectory(tests)
