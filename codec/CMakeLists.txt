# mocast_codec: per-group encoder/decoder, rate control, entropy coder,
# packet and file formats. Every .cc in this folder belongs to the library.
file(GLOB mocast_codec_sources CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM mocast_codec_sources ${CMAKE_CURRENT_SOURCE_DIR}/c_api.cc)
add_library(mocast_codec ${mocast_codec_sources})
# Linked into the shared libmocast_decoder below.
set_target_properties(mocast_codec PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(mocast_codec PUBLIC ${MOCAST_SOURCE_ROOT})
target_link_libraries(mocast_codec PUBLIC
  mocast_motion absl::status absl::statusor absl::strings absl::span
  ZLIB::ZLIB)

# The Laplace tables must be bit-identical on every platform: no fused
# multiply-add in their construction.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/laplace_model.cc
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# Coverage instrumentation for the libFuzzer targets in tests/fuzz.
if(MOCAST_FUZZ)
  target_compile_options(mocast_codec PRIVATE -fsanitize=fuzzer-no-link)
endif()

# Encoder and decoder reconstruct with the same floating-point code; no
# fused multiply-add, so that they agree bit for bit whatever the compiler
# chooses to contract.
target_compile_options(mocast_codec PRIVATE -ffp-contract=off)

# The codec is the server's and the clients' hot loop: -O3 where the build
# type asks for -O2 (RelWithDebInfo, the README's build); still no
# fast-math, so the same bytes (the golden files pass). The bench clip at
# 16 kbit/s, one pass (codec_speed under callgrind, instructions), -O2 ->
# -O3 (with GroupLayout::rotation as bytes, 1.5 % of low-delay encoding,
# in the same commit): low-delay encode 130.4 M -> 110.5 M, decode 46.0 M
# -> 39.2 M; block encode 158.8 M -> 142.8 M; lossless encode 90.6 M ->
# 73.5 M. Timed, eight interleaved runs each (M channel-samples/s,
# median): low-delay encode 5.28 -> 6.27, block encode 5.77 -> 6.37 (the
# -O2 build's slowest run 4.85, under the target of 5). Sanitizer and fuzz
# builds keep their own flags.
if(NOT MOCAST_SANITIZE AND NOT MOCAST_FUZZ)
  target_compile_options(mocast_codec PRIVATE $<$<CONFIG:RelWithDebInfo>:-O3>)
endif()

# libmocast_decoder: the C API of the decoder (c_api.h) as a shared library
# with the codec linked in; only the mocast_* C symbols are exported (the
# version script), so that it can sit beside another copy of Abseil.
add_library(mocast_decoder SHARED c_api.cc)
target_link_libraries(mocast_decoder PRIVATE mocast_codec)
# Users include <mocast/c_api.h>, in the build tree as when installed.
configure_file(c_api.h ${CMAKE_CURRENT_BINARY_DIR}/include/mocast/c_api.h
  COPYONLY)
target_include_directories(mocast_decoder PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(mocast_decoder PRIVATE MOCAST_DECODER_BUILD
  MOCAST_DECODER_VERSION="${PROJECT_VERSION}")
set_target_properties(mocast_decoder PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/c_api.map)
target_link_options(mocast_decoder PRIVATE
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/c_api.map
  -Wl,--exclude-libs,ALL)
if(NOT MOCAST_SANITIZE AND NOT MOCAST_FUZZ)
  target_link_options(mocast_decoder PRIVATE -Wl,--no-undefined)
endif()

include(GNUInstallDirs)
# The .pc finds the prefix from its own place, so that an install with
# `cmake --install --prefix DIR` works wherever DIR is.
file(RELATIVE_PATH MOCAST_PC_PREFIX_FROM_PCDIR
  /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
configure_file(c_api.pc.in ${CMAKE_CURRENT_BINARY_DIR}/mocast_decoder.pc @ONLY)
install(TARGETS mocast_decoder
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT mocast_decoder)
install(FILES c_api.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/mocast
  COMPONENT mocast_decoder)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/mocast_decoder.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT mocast_decoder)
