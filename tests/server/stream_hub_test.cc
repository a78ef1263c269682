#include "server/stream_hub.h"

#include <chrono>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "gtest/gtest.h"
#include "server/delivery.h"
#include "server/subscriber.h"
#include "server/tier.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

// A sink whose writes complete only when the test says so
// (Subscriber::OnWriteDone), as a subscriber that reads slowly.
class HeldSink : public SubscriberSink {
 public:
  size_t WriteMessage(const OutboundMessage& message) override {
    absl::MutexLock lock(&mu_);
    if (message.kind == OutboundMessage::Kind::kPacket) {
      frames_ += message.packet->num_frames();
    }
    ++writes_;
    return 1;
  }
  void FinishCall(const absl::Status& status) override {
    absl::MutexLock lock(&mu_);
    finished_ = status;
  }
  int frames() const {
    absl::MutexLock lock(&mu_);
    return frames_;
  }
  int writes() const {
    absl::MutexLock lock(&mu_);
    return writes_;
  }
  std::optional<absl::Status> finished() const {
    absl::MutexLock lock(&mu_);
    return finished_;
  }

 private:
  mutable absl::Mutex mu_;
  int frames_ ABSL_GUARDED_BY(mu_) = 0;
  int writes_ ABSL_GUARDED_BY(mu_) = 0;
  std::optional<absl::Status> finished_ ABSL_GUARDED_BY(mu_);
};

// A shutdown ends each subscription after what is queued for it: a
// subscriber behind by a second at SIGTERM used to lose it (the queues were
// dropped; mocastd's SIGTERM test on a loaded machine got 89 of 100
// packets).
TEST(StreamHubTest, ShutdownDeliversWhatIsQueuedThenUnavailable) {
  const motion::Clip clip = testing::LoadTestClip();
  ASSERT_GT(clip.num_frames(), 30);
  StreamHub hub{HubOptions{}};
  proto::StreamDescription description;
  description.name = "live";
  description.skeleton = clip.skeleton;
  description.sample_rate_hz = clip.sample_rate_hz;
  description.tier_bitrates_bps = {4000};
  absl::StatusOr<std::shared_ptr<Stream>> stream =
      hub.CreateStream(description);
  ASSERT_TRUE(stream.ok()) << stream.status();

  HeldSink sink;
  SubscribeOptions options;
  options.stream = "live";
  options.target_bitrate_bps = 4000;
  auto subscriber = std::make_shared<Subscriber>(options, &sink);
  ASSERT_TRUE(hub.Subscribe(subscriber).ok());

  constexpr int kFrames = 30;
  FrameBatch batch;
  batch.values = testing::FloatRounded(clip.frames.topRows(kFrames));
  for (int f = 0; f < kFrames; ++f) {
    batch.sequences.push_back(static_cast<uint64_t>(f) + 1);
    batch.capture_times_us.push_back(0);
  }
  batch.received = std::chrono::steady_clock::now();
  ASSERT_TRUE((*stream)->Ingest(batch).ok());
  // The first message (the subscription's start) is in flight; the
  // packets wait behind it.
  ASSERT_EQ(sink.writes(), 1);
  ASSERT_EQ(sink.frames(), 0);

  hub.Shutdown();
  // The writes complete one by one; the call ends after the last packet.
  for (int i = 0; i < 10 * kFrames && !sink.finished().has_value(); ++i) {
    subscriber->OnWriteDone(true);
  }
  ASSERT_TRUE(sink.finished().has_value());
  EXPECT_EQ(sink.finished()->code(), absl::StatusCode::kUnavailable)
      << *sink.finished();
  EXPECT_EQ(sink.frames(), kFrames);
  subscriber->OnDone();
}

}  // namespace
}  // namespace mocast::server
