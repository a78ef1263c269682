// A subscriber that takes ENCODED delivery (the low-bandwidth path) and
// decodes the packets with the decoder's C API (libmocast_decoder,
// <mocast/c_api.h>), as an engine in any language would. Prints each second
// the frames decoded and their sequence numbers, and gaps.
//
//   subscribe --server 127.0.0.1:50051 --stream demo [--rate 16000]
//             [--groups left_arm,right_arm] [--wait] [--out frames.txt]
//
// --out writes one line per frame: its sequence number, then its values.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "grpcpp/grpcpp.h"
#include "mocast/c_api.h"
#include "mocast/v1/mocast.grpc.pb.h"

namespace {

struct Args {
  std::string server = "127.0.0.1:50051";
  std::string stream;
  double rate_bps = 0;
  std::string groups;
  bool wait = false;
  std::string out;
};

bool ParseArgs(int argc, char** argv, Args* args) {
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    const bool has_value = i + 1 < argc;
    if (flag == "--wait") {
      args->wait = true;
    } else if (flag == "--server" && has_value) {
      args->server = argv[++i];
    } else if (flag == "--stream" && has_value) {
      args->stream = argv[++i];
    } else if (flag == "--rate" && has_value) {
      args->rate_bps = std::atof(argv[++i]);
    } else if (flag == "--groups" && has_value) {
      args->groups = argv[++i];
    } else if (flag == "--out" && has_value) {
      args->out = argv[++i];
    } else {
      return false;
    }
  }
  return !args->stream.empty();
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!ParseArgs(argc, argv, &args)) {
    std::fprintf(stderr,
                 "usage: subscribe --stream NAME [--server HOST:PORT] "
                 "[--rate BPS] [--groups LIST] [--wait] [--out FILE]\n");
    return 2;
  }
  auto stub = mocast::v1::MotionService::NewStub(
      grpc::CreateChannel(args.server, grpc::InsecureChannelCredentials()));
  mocast::v1::SubscribeRequest request;
  request.set_stream(args.stream);
  request.set_target_bitrate_bps(args.rate_bps);
  request.set_delivery(mocast::v1::ENCODED);
  request.set_wait_for_stream(args.wait);
  for (size_t begin = 0; begin < args.groups.size();) {
    size_t end = args.groups.find(',', begin);
    if (end == std::string::npos) end = args.groups.size();
    if (end > begin) request.add_groups(args.groups.substr(begin, end - begin));
    begin = end + 1;
  }
  FILE* out = args.out.empty() ? nullptr : std::fopen(args.out.c_str(), "w");

  grpc::ClientContext context;
  auto reader = stub->Subscribe(&context, request);
  mocast_decoder* decoder = nullptr;
  std::vector<float> frames;
  long total = 0, window = 0, gaps = 0, waiting = 0;
  long long first = -1, last = -1, window_first = -1;
  auto tick = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  mocast::v1::SubscribeResponse message;
  while (reader->Read(&message)) {
    if (message.has_start()) {
      const mocast::v1::SubscriptionStart& start = message.start();
      std::string groups;
      for (const std::string& g : start.groups()) {
        groups += (groups.empty() ? "" : ",") + g;
      }
      uint32_t mask = MOCAST_ALL_GROUPS;
      if (mocast_group_mask_from_names(groups.c_str(), &mask) != MOCAST_OK) {
        std::fprintf(stderr, "bad group list '%s'\n", groups.c_str());
        return 1;
      }
      const std::string& header = start.codec_header();
      char error[256];
      if (mocast_decoder_create(reinterpret_cast<const uint8_t*>(header.data()),
                                header.size(), mask, &decoder, error,
                                sizeof error) != MOCAST_OK) {
        std::fprintf(stderr, "codec header: %s\n", error);
        return 1;
      }
      frames.resize(static_cast<size_t>(mocast_decoder_max_frames(decoder)) *
                    mocast_decoder_channels(decoder));
      std::printf(
          "start: %s, tier %.0f bit/s, groups %s, %d channels at %g Hz, "
          "first sequence %llu\n",
          start.header().stream().c_str(), start.tier_bitrate_bps(),
          groups.c_str(), mocast_decoder_channels(decoder),
          mocast_decoder_sample_rate(decoder),
          static_cast<unsigned long long>(start.first_sequence()));
    } else if (message.has_gap()) {
      ++gaps;
      std::printf(
          "gap: %llu frames skipped, resuming at %llu\n",
          static_cast<unsigned long long>(message.gap().frames_skipped()),
          static_cast<unsigned long long>(message.gap().resume_sequence()));
    } else if (message.has_packet() && decoder != nullptr) {
      const mocast::v1::Packet& packet = message.packet();
      int n = 0;
      const mocast_status status = mocast_decoder_decode(
          decoder, reinterpret_cast<const uint8_t*>(packet.data().data()),
          packet.data().size(), frames.data(), frames.size(), &n);
      if (status == MOCAST_NEED_INTRA) {
        ++waiting;  // joined or resumed between intra packets
        continue;
      }
      if (status != MOCAST_OK) {
        std::fprintf(stderr, "packet %llu: %s: %s\n",
                     static_cast<unsigned long long>(packet.first_sequence()),
                     mocast_status_name(status), mocast_last_error(decoder));
        continue;
      }
      const int channels = mocast_decoder_channels(decoder);
      for (int k = 0; k < n; ++k) {
        // The publisher's sequence numbers are consecutive within a packet.
        const long long sequence =
            k == n - 1 ? static_cast<long long>(packet.last_sequence())
                       : static_cast<long long>(packet.first_sequence()) + k;
        if (first < 0) first = sequence;
        if (window_first < 0) window_first = sequence;
        last = sequence;
        if (out != nullptr) {
          std::fprintf(out, "%lld", sequence);
          for (int c = 0; c < channels; ++c) {
            std::fprintf(out, " %.9g", frames[k * channels + c]);
          }
          std::fputc('\n', out);
        }
      }
      total += n;
      window += n;
    }
    if (window > 0 && std::chrono::steady_clock::now() >= tick) {
      std::printf("%ld frames, sequences %lld..%lld\n", window, window_first,
                  last);
      std::fflush(stdout);
      window = 0;
      window_first = -1;
      tick = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    }
  }
  if (window > 0) {
    std::printf("%ld frames, sequences %lld..%lld\n", window, window_first,
                last);
  }
  const grpc::Status status = reader->Finish();
  std::printf(
      "end: %ld frames, sequences %lld..%lld, %ld gaps, %ld packets "
      "before the first intra; %s\n",
      total, first, last, gaps, waiting,
      status.ok() ? "OK" : status.error_message().c_str());
  if (out != nullptr) std::fclose(out);
  mocast_decoder_destroy(decoder);
  return status.ok() ? 0 : 1;
}
