// `mocast play --server ADDR --stream NAME [--stream NAME...] [--rate BPS]
// [--groups LIST] [--decoded] [--out FILE.bvh] [--frames N | --seconds S]
// [--wait]`: subscribes to a stream, decodes it and prints per-second
// statistics (client/play.h). Several --stream: one SubscribeMany call for
// all of them, a Player and a line per stream.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/commands.h"
#include "client/grpc_channel.h"
#include "client/play.h"
#include "codec/codec_config.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "motion/bvh.h"
#include "motion/status_macros.h"
#include "proto/convert.h"

namespace mocast::client {
namespace {

struct PlayArgs {
  std::string server;
  ChannelSecurity security;
  std::vector<std::string> streams;
  std::string stream;  // the one of streams, for a single stream
  double rate_bps = 0;
  std::string groups;
  bool decoded = false;
  std::string out;
  std::optional<int64_t> frames;
  std::optional<double> seconds;
  bool wait = false;
  uint32_t max_delay_ms = 0;
};

absl::StatusOr<v1::SubscribeRequest> BuildRequest(const PlayArgs& args) {
  if (!(std::isfinite(args.rate_bps) && args.rate_bps >= 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rate must be >= 0 bit/s (0: the highest tier), got ",
                     args.rate_bps));
  }
  if (args.frames.has_value() && *args.frames <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--frames must be positive, got ", *args.frames));
  }
  if (args.seconds.has_value() &&
      !(std::isfinite(*args.seconds) && *args.seconds > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--seconds must be positive, got ", *args.seconds));
  }
  v1::SubscribeRequest request;
  request.set_stream(args.stream);
  request.set_target_bitrate_bps(args.rate_bps);
  request.set_delivery(args.decoded ? v1::DECODED : v1::ENCODED);
  request.set_wait_for_stream(args.wait);
  request.set_max_delay_ms(args.max_delay_ms);
  if (!args.groups.empty()) {
    std::string error;
    std::optional<codec::GroupMask> mask =
        codec::ParseGroupList(args.groups, &error);
    if (!mask.has_value()) {
      return absl::InvalidArgumentError(absl::StrCat("--groups: ", error));
    }
    if (*mask == 0) {
      return absl::InvalidArgumentError("--groups names no group");
    }
    if (*mask != codec::kAllGroups) {
      for (const std::string& name : proto::GroupNames(*mask)) {
        request.add_groups(name);
      }
    }
  }
  return request;
}

std::string FormatLatencySummary(const char* label,
                                 const std::vector<double>& samples) {
  if (samples.empty()) return absl::StrCat(label, " -");
  return absl::StrFormat("%s p50 %.1f ms, p99 %.1f ms", label,
                         Percentile(samples, 50), Percentile(samples, 99));
}

// The stub of a play call, with the stop signals (Ctrl-C ends the call
// cleanly) installed.
absl::StatusOr<std::unique_ptr<v1::MotionService::Stub>> ConnectForPlay(
    const PlayArgs& args) {
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::Channel> channel,
                   ConnectToServer(args.server, args.security));
  InstallStopSignalHandlers();
  return v1::MotionService::NewStub(channel);
}

// --seconds as the call's deadline.
void SetPlayDeadline(const PlayArgs& args, grpc::ClientContext& context) {
  if (!args.seconds.has_value()) return;
  context.set_deadline(DeadlineAfter(
      std::chrono::milliseconds(static_cast<int64_t>(*args.seconds * 1000))));
}

absl::Status RunPlayMany(const PlayArgs& args);

absl::Status RunPlay(const PlayArgs& args) {
  if (args.streams.size() > 1) return RunPlayMany(args);
  ASSIGN_OR_RETURN(v1::SubscribeRequest request, BuildRequest(args));
  ASSIGN_OR_RETURN(std::unique_ptr<v1::MotionService::Stub> stub,
                   ConnectForPlay(args));
  grpc::ClientContext context;
  SetPlayDeadline(args, context);
  if (args.wait) {
    std::printf("play: waiting for stream '%s' on %s\n", args.stream.c_str(),
                args.server.c_str());
    std::fflush(stdout);
  }
  std::unique_ptr<grpc::ClientReader<v1::SubscribeResponse>> reader =
      stub->Subscribe(&context, request);

  std::mutex mu;
  std::condition_variable done_cv;
  bool done = false;                 // guarded by mu
  Player player(!args.out.empty());  // guarded by mu
  int64_t start_us = 0;              // guarded by mu; 0 before the start
  bool cancelled_by_us = false;      // guarded by mu

  // Prints a line per second and turns a signal into a cancellation.
  std::thread ticker([&] {
    std::unique_lock<std::mutex> lock(mu);
    int64_t last_us = WallMicros();
    while (!done) {
      done_cv.wait_for(lock, std::chrono::milliseconds(100));
      if (done) break;
      if (StopRequested() && !cancelled_by_us) {
        cancelled_by_us = true;
        context.TryCancel();
      }
      const int64_t now_us = WallMicros();
      if (now_us - last_us < 1'000'000) continue;
      const double window_s = (now_us - last_us) / 1e6;
      last_us = now_us;
      if (start_us == 0) continue;
      const PlayStats window = player.TakeWindow();
      std::printf(
          "%s\n",
          FormatPlayLine((now_us - start_us) / 1e6, window, window_s).c_str());
      std::fflush(stdout);
    }
  });

  absl::Status consume_status;
  v1::SubscribeResponse response;
  while (reader->Read(&response)) {
    const int64_t receive_us = WallMicros();
    std::lock_guard<std::mutex> lock(mu);
    const bool was_started = player.started();
    consume_status = player.Consume(response, receive_us);
    if (!consume_status.ok()) {
      cancelled_by_us = true;
      context.TryCancel();
      break;
    }
    if (!was_started && player.started()) {
      start_us = receive_us;
      const v1::SubscriptionStart& start = player.start();
      std::printf(
          "play: '%s' at %s: tier %g bit/s, %s delivery, groups %s, first "
          "frame %llu; %d joints, %d channels at %g Hz\n%s\n",
          args.stream.c_str(), args.server.c_str(), start.tier_bitrate_bps(),
          args.decoded ? "decoded" : "encoded",
          start.groups().empty() ||
                  start.groups_size() == motion::kNumJointGroups
              ? "all"
              : absl::StrJoin(start.groups(), ",").c_str(),
          static_cast<unsigned long long>(start.first_sequence()),
          player.skeleton().num_joints(), player.skeleton().num_channels(),
          player.sample_rate_hz(), FormatPlayHeader(args.decoded).c_str());
      std::fflush(stdout);
    }
    if (args.frames.has_value() && player.totals().frames >= *args.frames) {
      cancelled_by_us = true;
      context.TryCancel();
      break;
    }
  }
  const grpc::Status finish = reader->Finish();
  {
    std::lock_guard<std::mutex> lock(mu);
    done = true;
  }
  done_cv.notify_all();
  ticker.join();

  const bool normal_end =
      finish.ok() ||
      (cancelled_by_us && finish.error_code() == grpc::StatusCode::CANCELLED) ||
      (args.seconds.has_value() &&
       finish.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED);
  absl::Status status = consume_status;
  if (status.ok() && !normal_end) {
    status = FromGrpcStatus(finish, absl::StrCat("subscribe to '", args.stream,
                                                 "' at ", args.server));
  }

  const PlayStats& totals = player.totals();
  if (player.started()) {
    const double seconds = (WallMicros() - start_us) / 1e6;
    std::printf(
        "play: done: %lld frames, %lld gaps (%lld frames skipped), %lld "
        "bytes (%.2f kbit/s over %.1f s), %lld decode errors; latency %s; "
        "%s\n",
        static_cast<long long>(totals.frames),
        static_cast<long long>(totals.gaps),
        static_cast<long long>(totals.frames_skipped),
        static_cast<long long>(totals.bytes),
        seconds > 0 ? totals.bytes * 8.0 / seconds / 1000.0 : 0.0, seconds,
        static_cast<long long>(totals.decode_errors),
        FormatLatencySummary("srv", totals.server_latency_ms).c_str(),
        FormatLatencySummary("e2e", totals.receive_latency_ms).c_str());
  }
  if (!player.first_decode_error().empty()) {
    std::printf("play: first decode error: %s\n",
                player.first_decode_error().c_str());
  }
  if (!args.out.empty() && player.started()) {
    ASSIGN_OR_RETURN(motion::Clip clip, player.clip());
    if (args.frames.has_value() && clip.num_frames() > *args.frames) {
      clip.frames.conservativeResize(*args.frames, Eigen::NoChange);
    }
    RETURN_IF_ERROR(motion::WriteBvhFile(clip, args.out));
    std::printf("play: wrote %s (%d frames, %lld held in place of lost ones)\n",
                args.out.c_str(), clip.num_frames(),
                static_cast<long long>(player.held_frames()));
  }
  std::fflush(stdout);
  return status;
}

void PrintStart(const std::string& stream, const PlayArgs& args,
                const Player& player) {
  const v1::SubscriptionStart& start = player.start();
  std::printf(
      "play: '%s' at %s: tier %g bit/s, %s delivery, groups %s, first "
      "frame %llu; %d joints, %d channels at %g Hz\n",
      stream.c_str(), args.server.c_str(), start.tier_bitrate_bps(),
      args.decoded ? "decoded" : "encoded",
      start.groups().empty() || start.groups_size() == motion::kNumJointGroups
          ? "all"
          : absl::StrJoin(start.groups(), ",").c_str(),
      static_cast<unsigned long long>(start.first_sequence()),
      player.skeleton().num_joints(), player.skeleton().num_channels(),
      player.sample_rate_hz());
}

// Several streams on one SubscribeMany call: a Player per stream, each
// second a line per started stream (prefixed with its name), a summary per
// stream at the end. --frames stops once every stream has that many. A
// stream that ends with an error fails the command (after the others).
absl::Status RunPlayMany(const PlayArgs& args) {
  if (!args.out.empty()) {
    return absl::InvalidArgumentError("--out takes a single --stream");
  }
  v1::SubscribeManyRequest request;
  for (const std::string& name : args.streams) {
    PlayArgs one = args;
    one.stream = name;
    one.max_delay_ms = 0;  // the call's
    ASSIGN_OR_RETURN(*request.add_streams(), BuildRequest(one));
  }
  request.set_max_delay_ms(args.max_delay_ms);
  ASSIGN_OR_RETURN(std::unique_ptr<v1::MotionService::Stub> stub,
                   ConnectForPlay(args));
  grpc::ClientContext context;
  SetPlayDeadline(args, context);
  if (args.wait) {
    std::printf("play: waiting for %zu streams on %s\n", args.streams.size(),
                args.server.c_str());
    std::fflush(stdout);
  }
  std::unique_ptr<grpc::ClientReader<v1::SubscribeManyResponse>> reader =
      stub->SubscribeMany(&context, request);

  const size_t n = args.streams.size();
  std::mutex mu;
  std::condition_variable done_cv;
  bool done = false;  // guarded by mu
  // Guarded by mu.
  std::vector<std::unique_ptr<Player>> players;
  for (size_t i = 0; i < n; ++i)
    players.push_back(std::make_unique<Player>(false));
  std::vector<int64_t> start_us(n, 0);
  std::vector<std::optional<absl::Status>> ends(n);
  bool cancelled_by_us = false;

  std::thread ticker([&] {
    std::unique_lock<std::mutex> lock(mu);
    int64_t last_us = WallMicros();
    while (!done) {
      done_cv.wait_for(lock, std::chrono::milliseconds(100));
      if (done) break;
      if (StopRequested() && !cancelled_by_us) {
        cancelled_by_us = true;
        context.TryCancel();
      }
      const int64_t now_us = WallMicros();
      if (now_us - last_us < 1'000'000) continue;
      const double window_s = (now_us - last_us) / 1e6;
      last_us = now_us;
      for (size_t i = 0; i < n; ++i) {
        if (start_us[i] == 0 || ends[i].has_value()) continue;
        const PlayStats window = players[i]->TakeWindow();
        std::printf(
            "%s: %s\n", args.streams[i].c_str(),
            FormatPlayLine((now_us - start_us[i]) / 1e6, window, window_s)
                .c_str());
      }
      std::fflush(stdout);
    }
  });

  absl::Status consume_status;
  v1::SubscribeManyResponse response;
  bool header_printed = false;
  while (consume_status.ok() && reader->Read(&response)) {
    const int64_t receive_us = WallMicros();
    std::lock_guard<std::mutex> lock(mu);
    for (const v1::StreamMessage& m : response.messages()) {
      if (m.index() >= n) {
        consume_status = absl::DataLossError(
            absl::StrCat("a message of stream index ", m.index(), " of ", n));
        break;
      }
      const size_t i = m.index();
      const std::string& name = args.streams[i];
      if (m.has_end()) {
        ends[i] = absl::Status(static_cast<absl::StatusCode>(m.end().code()),
                               m.end().message());
        if (!ends[i]->ok()) {
          std::printf("play: '%s' ended: %s\n", name.c_str(),
                      ends[i]->ToString().c_str());
        }
        continue;
      }
      Player& player = *players[i];
      const bool was_started = player.started();
      consume_status = player.Consume(m.response(), receive_us);
      if (!consume_status.ok()) {
        consume_status = absl::Status(
            consume_status.code(),
            absl::StrCat("stream '", name, "': ", consume_status.message()));
        break;
      }
      if (!was_started && player.started()) {
        start_us[i] = receive_us;
        PrintStart(name, args, player);
        if (!header_printed) {
          std::printf("%s\n", FormatPlayHeader(args.decoded).c_str());
          header_printed = true;
        }
        std::fflush(stdout);
      }
    }
    if (args.frames.has_value() &&
        std::all_of(players.begin(), players.end(), [&](const auto& p) {
          return p->totals().frames >= *args.frames;
        })) {
      cancelled_by_us = true;
      context.TryCancel();
      break;
    }
  }
  if (!consume_status.ok()) {
    std::lock_guard<std::mutex> lock(mu);
    cancelled_by_us = true;
    context.TryCancel();
  }
  const grpc::Status finish = reader->Finish();
  {
    std::lock_guard<std::mutex> lock(mu);
    done = true;
  }
  done_cv.notify_all();
  ticker.join();

  const bool normal_end =
      finish.ok() ||
      (cancelled_by_us && finish.error_code() == grpc::StatusCode::CANCELLED) ||
      (args.seconds.has_value() &&
       finish.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED);
  absl::Status status = consume_status;
  if (status.ok() && !normal_end) {
    status = FromGrpcStatus(
        finish, absl::StrCat("subscribe to ", n, " streams at ", args.server));
  }
  for (size_t i = 0; i < n; ++i) {
    const Player& player = *players[i];
    const PlayStats& totals = player.totals();
    if (player.started()) {
      const double seconds = (WallMicros() - start_us[i]) / 1e6;
      std::printf(
          "play: '%s' done: %lld frames, %lld gaps (%lld frames skipped), "
          "%lld bytes (%.2f kbit/s over %.1f s), %lld decode errors; latency "
          "%s; %s\n",
          args.streams[i].c_str(), static_cast<long long>(totals.frames),
          static_cast<long long>(totals.gaps),
          static_cast<long long>(totals.frames_skipped),
          static_cast<long long>(totals.bytes),
          seconds > 0 ? totals.bytes * 8.0 / seconds / 1000.0 : 0.0, seconds,
          static_cast<long long>(totals.decode_errors),
          FormatLatencySummary("srv", totals.server_latency_ms).c_str(),
          FormatLatencySummary("e2e", totals.receive_latency_ms).c_str());
    }
    if (status.ok() && ends[i].has_value() && !ends[i]->ok()) {
      status = absl::Status(
          ends[i]->code(), absl::StrCat("stream '", args.streams[i], "' at ",
                                        args.server, ": ", ends[i]->message()));
    }
  }
  std::fflush(stdout);
  return status;
}

}  // namespace

void AddPlayCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "play",
      "Subscribe to a live stream of mocastd at a rate, decode it, and print "
      "each second the frames received, gaps (frames skipped because this "
      "client was too slow), the bit rate of the data received and the "
      "latency p50/p99 (at the server: server time - capture time; here: "
      "receive time - capture time). Ends when the publisher finishes, after "
      "--frames or --seconds, or on SIGINT; optionally writes what it "
      "received as BVH (lost frames hold the previous one).");
  static PlayArgs args;
  AddServerOption(cmd, &args.server);
  AddSecurityOptions(cmd, &args.security);
  cmd->add_option("--stream", args.streams,
                  "Name of the stream; repeat it to watch several streams "
                  "on one call (SubscribeMany: a line per stream each "
                  "second; --max-delay-ms then holds messages to send the "
                  "streams together)")
      ->required()
      ->take_all();
  cmd->add_option("--rate", args.rate_bps,
                  "Target bit rate, bit/s: joins the highest tier at most "
                  "this rate (0: the stream's highest tier)")
      ->capture_default_str();
  cmd->add_option("--groups", args.groups,
                  "Joint groups to receive, comma-separated (root_torso, "
                  "neck_head, left_arm, left_hand, right_arm, right_hand, "
                  "left_leg, right_leg, or all); others decode as 0");
  cmd->add_flag("--decoded", args.decoded,
                "Ask the server for decoded frames instead of codec packets");
  cmd->add_option("--out", args.out,
                  "Write the frames received to this BVH file at the end");
  auto* frames =
      cmd->add_option("--frames", args.frames, "Stop after N frames");
  cmd->add_option("--seconds", args.seconds,
                  "Stop after S seconds (from subscribing)")
      ->excludes(frames);
  cmd->add_option("--max-delay-ms", args.max_delay_ms,
                  "Batched delivery: the server may hold a frame up to this "
                  "many ms to send several per message (0: each at once; at "
                  "most 1000)")
      ->capture_default_str()
      ->check(CLI::Range(0u, 1000u));
  cmd->add_flag("--wait", args.wait,
                "Wait for the stream to appear instead of failing with "
                "NOT_FOUND");
  cmd->callback([] {
    if (!args.streams.empty()) args.stream = args.streams.front();
    if (absl::Status status = RunPlay(args); !status.ok()) {
      std::fprintf(stderr, "mocast play: %s\n", status.ToString().c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
