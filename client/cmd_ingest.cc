// `mocast ingest --server ADDR --stream NAME (FILE.bvh | --synthetic TYPE)
// [--loop] [--speed X] [--tiers LIST] [--batch N] [--seconds S]`: publishes
// a clip or the synthetic source to mocastd (client/ingest.h).
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/commands.h"
#include "client/grpc_channel.h"
#include "client/ingest.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "motion/bvh.h"
#include "motion/status_macros.h"

namespace mocast::client {
namespace {

struct IngestArgs {
  std::string server;
  ChannelSecurity security;
  std::string file;
  std::string synthetic;
  uint64_t seed = 1;
  bool loop = false;
  std::string tiers;
  IngestOptions options;
};

// "4000,16000" (bit/s; a k suffix multiplies by 1000).
absl::StatusOr<std::vector<double>> ParseTierList(const std::string& list) {
  std::vector<double> tiers;
  if (list.empty()) return tiers;
  for (absl::string_view item : absl::StrSplit(list, ',')) {
    std::string text(absl::StripAsciiWhitespace(item));
    double scale = 1;
    if (!text.empty() && (text.back() == 'k' || text.back() == 'K')) {
      scale = 1000;
      text.pop_back();
    }
    double value = 0;
    if (!absl::SimpleAtod(text, &value)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--tiers: \"", item, "\" is not a rate in bit/s (e.g. 4000,16k)"));
    }
    tiers.push_back(value * scale);
  }
  return tiers;
}

absl::Status RunIngestCommand(IngestArgs& args) {
  ASSIGN_OR_RETURN(args.options.tier_bitrates_bps, ParseTierList(args.tiers));
  RETURN_IF_ERROR(ValidateIngestOptions(args.options));
  if (args.file.empty() == args.synthetic.empty()) {
    return absl::InvalidArgumentError(
        "give either FILE.bvh or --synthetic conversational|dance");
  }
  std::unique_ptr<FrameSource> source;
  std::string what;
  if (!args.synthetic.empty()) {
    ASSIGN_OR_RETURN(motion::MotionType type, ParseMotionType(args.synthetic));
    source = std::make_unique<SyntheticFrameSource>(type, args.seed);
    what = absl::StrCat("synthetic ", args.synthetic, " motion");
  } else {
    ASSIGN_OR_RETURN(motion::Clip clip, motion::ReadBvhFile(args.file));
    what = absl::StrCat(args.file, " (", clip.num_frames(), " frames)");
    source = std::make_unique<ClipSource>(std::move(clip), args.loop);
  }
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::Channel> channel,
                   ConnectToServer(args.server, args.security));
  std::unique_ptr<v1::MotionService::Stub> stub =
      v1::MotionService::NewStub(channel);

  std::printf(
      "ingest: publishing %s as '%s' to %s: %d channels at %g Hz, "
      "speed %s%s\n",
      what.c_str(), args.options.stream.c_str(), args.server.c_str(),
      source->skeleton().num_channels(), source->sample_rate_hz(),
      args.options.speed == 0 ? "max"
                              : absl::StrCat(args.options.speed, "x").c_str(),
      args.loop ? ", looping" : "");
  std::fflush(stdout);

  InstallStopSignalHandlers();
  grpc::ClientContext context;
  v1::PublishResponse response;
  std::unique_ptr<grpc::ClientWriter<v1::PublishRequest>> writer =
      stub->Publish(&context, &response);
  IngestHooks hooks;
  hooks.stop = [] { return StopRequested(); };
  hooks.progress = [](const IngestProgress& progress) {
    std::printf("%s\n", FormatIngestProgress(progress).c_str());
    std::fflush(stdout);
  };
  IngestResult result =
      RunIngest(*source, args.options, *writer, SystemIngestClock(), hooks);
  if (!result.status.ok()) {
    return absl::Status(result.status.code(),
                        absl::StrCat(result.status.message(), " (after ",
                                     result.frames_sent, " frames sent)"));
  }
  std::printf("ingest: done: %lld frames sent, %llu accepted by the server%s\n",
              static_cast<long long>(result.frames_sent),
              static_cast<unsigned long long>(response.frames_accepted()),
              StopRequested() ? " (stopped by signal)" : "");
  return absl::OkStatus();
}

}  // namespace

void AddIngestCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "ingest",
      "Publish a BVH clip (or the synthetic source of chapter 5) to mocastd "
      "as a live stream, at the clip's real rate times --speed. Sequence "
      "numbers increase across loops; capture times are the send times. "
      "The stream header gives the first frame as the reference pose that "
      "the server codes intra frames relative to. "
      "Prints the frames sent each second, then the server's count of "
      "frames accepted (or its error). SIGINT/SIGTERM end the stream "
      "cleanly.");
  static IngestArgs args;
  AddServerOption(cmd, &args.server);
  AddSecurityOptions(cmd, &args.security);
  cmd->add_option("--stream", args.options.stream,
                  "Name of the stream (1 to 128 printable ASCII characters)")
      ->required();
  cmd->add_option("FILE", args.file, "BVH clip to publish");
  cmd->add_option("--synthetic", args.synthetic,
                  "Publish the endless synthetic source instead of a file: "
                  "conversational or dance (thesis skeleton, 30 Hz)");
  cmd->add_option("--seed", args.seed, "Seed of the synthetic source")
      ->capture_default_str();
  cmd->add_flag("--loop", args.loop,
                "Start the clip again at its end (until --seconds or a "
                "signal)");
  cmd->add_option("--speed", args.options.speed,
                  "Playback speed: 1 real time, 2 twice as fast, 0 as fast "
                  "as the server takes frames")
      ->capture_default_str();
  cmd->add_option("--tiers", args.tiers,
                  "Rate tiers to ask for, bit/s, comma-separated (e.g. "
                  "4000,16k); default: the server's ladder");
  cmd->add_option("--batch", args.options.batch,
                  "Frames per message (larger batches cost delay, save "
                  "overhead)")
      ->capture_default_str();
  cmd->add_option("--seconds", args.options.seconds,
                  "Stop after S seconds of motion (S * rate frames)");
  cmd->callback([] {
    if (absl::Status status = RunIngestCommand(args); !status.ok()) {
      std::fprintf(stderr, "mocast ingest: %s\n", status.ToString().c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
