// libFuzzer target for the decoder's C API (codec/c_api.h): the input is a
// sequence of packets, each prefixed by one length byte, given through
// mocast_decoder_decode to fresh decoders of the golden files' stream
// headers (low-delay, block, lossless: the bundled clip's 31-joint
// skeleton), for all groups and for two; every tenth packet goes first into
// a buffer one value short, then through the double entry point. Every
// outcome is fine except a crash, a hang, a sanitizer report, a status
// outside the documented ones or a frame count above the block length.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "codec/byte_io.h"
#include "codec/mcs_file.h"
#include "mocast/c_api.h"

#ifndef MOCAST_TEST_DATA_DIR
#define MOCAST_TEST_DATA_DIR "tests/data"
#endif

namespace {

struct Target {
  std::string header;
  uint32_t groups = 0;
  std::vector<float> frames;
  std::vector<double> doubles;
};

std::vector<Target> MakeTargets() {
  std::vector<Target> targets;
  for (const char* name : {"golden_low_delay_8k.mcs", "golden_block_4k.mcs",
                           "golden_lossless.mcs"}) {
    std::ifstream in(std::string(MOCAST_TEST_DATA_DIR) + "/" + name,
                     std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    const std::string file = bytes.str();
    auto mcs = mocast::codec::ReadMcs(mocast::codec::AsBytes(file));
    if (!mcs.ok()) std::abort();
    const std::string header =
        mocast::codec::SerializeStreamHeader(mcs->header);
    for (uint32_t groups : {static_cast<uint32_t>(MOCAST_ALL_GROUPS),
                            static_cast<uint32_t>(MOCAST_GROUP_LEFT_ARM |
                                                  MOCAST_GROUP_RIGHT_LEG)}) {
      Target t;
      t.header = header;
      t.groups = groups;
      const size_t capacity = static_cast<size_t>(mcs->header.block_frames) *
                              mcs->header.skeleton.num_channels();
      t.frames.resize(capacity);
      t.doubles.resize(capacity);
      targets.push_back(std::move(t));
    }
  }
  return targets;
}

void Check(mocast_status s) {
  if (s != MOCAST_OK && s != MOCAST_DATA_LOSS && s != MOCAST_NEED_INTRA &&
      s != MOCAST_BUFFER_TOO_SMALL) {
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static std::vector<Target> targets = MakeTargets();
  for (Target& t : targets) {
    mocast_decoder* decoder = nullptr;
    if (mocast_decoder_create(mocast::codec::AsBytes(t.header).data(),
                              t.header.size(), t.groups, &decoder, nullptr,
                              0) != MOCAST_OK) {
      std::abort();
    }
    size_t pos = 0;
    int index = 0;
    while (pos < size) {
      const size_t n = std::min<size_t>(data[pos], size - pos - 1);
      const uint8_t* packet = data + pos + 1;
      pos += 1 + n;
      int frames = 0;
      if (index++ % 10 == 9) {
        Check(mocast_decoder_decode(decoder, packet, n, t.frames.data(),
                                    t.frames.size() - 1, &frames));
        Check(mocast_decoder_decode_double(decoder, packet, n, t.doubles.data(),
                                           t.doubles.size(), &frames));
      } else {
        Check(mocast_decoder_decode(decoder, packet, n, t.frames.data(),
                                    t.frames.size(), &frames));
      }
      if (frames < 0 || frames > mocast_decoder_max_frames(decoder)) {
        std::abort();
      }
    }
    mocast_decoder_destroy(decoder);
  }
  return 0;
}
