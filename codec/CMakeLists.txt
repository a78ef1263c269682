# mocast_codec: per-group encoder/decoder, rate control, entropy coder,
# packet and file formats. Every .cc in this folder belongs to the library.
file(GLOB mocast_codec_sources CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mocast_codec ${mocast_codec_sources})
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
