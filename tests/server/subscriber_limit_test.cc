// --max-subscribers under a race: subscriptions that arrive together for the
// last places of the server never take more than the limit.
#include <memory>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/synchronization/barrier.h"
#include "absl/synchronization/mutex.h"
#include "gtest/gtest.h"
#include "server/stream_hub.h"
#include "server/subscriber.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

// A sink whose writes never complete (the subscribers stay put).
class StillSink : public SubscriberSink {
 public:
  size_t WriteMessage(const OutboundMessage& /*message*/) override { return 1; }
  void FinishCall(const absl::Status& /*status*/) override {}
};

proto::StreamDescription Description(const motion::Clip& clip,
                                     const std::string& name) {
  proto::StreamDescription description;
  description.name = name;
  description.skeleton = clip.skeleton;
  description.sample_rate_hz = clip.sample_rate_hz;
  description.tier_bitrates_bps = {4000};
  return description;
}

// kThreads subscriptions at once, on two live streams and one that a
// publisher creates meanwhile (its waiting subscriptions join it then), for
// the last kFree places, 300 times (the race without the fix showed in
// about one round in 40): at most kFree join, and once the race is over the
// places left are exactly those that no one took.
TEST(SubscriberLimitTest, RacingSubscribersNeverPassTheLimit) {
  const motion::Clip clip = testing::LoadTestClip();
  constexpr int kLimit = 8;
  constexpr int kTaken = 5;  // before the race
  constexpr int kFree = kLimit - kTaken;
  constexpr int kThreads = 24;
  constexpr int kRounds = 300;
  for (int round = 0; round < kRounds; ++round) {
    SCOPED_TRACE(round);
    HubOptions options;
    options.limits.max_subscribers = kLimit;
    options.limits.max_subscribers_per_stream = 0;
    StreamHub hub(options);
    ASSERT_TRUE(hub.CreateStream(Description(clip, "a")).ok());
    ASSERT_TRUE(hub.CreateStream(Description(clip, "b")).ok());

    std::vector<StillSink> sinks(kTaken + kThreads + kLimit);
    std::vector<std::shared_ptr<Subscriber>> subscribers;
    auto make = [&](const std::string& stream, bool wait) {
      SubscribeOptions subscribe;
      subscribe.stream = stream;
      subscribe.wait_for_stream = wait;
      subscribers.push_back(
          std::make_shared<Subscriber>(subscribe, &sinks[subscribers.size()]));
      return subscribers.back();
    };
    for (int i = 0; i < kTaken; ++i) {
      ASSERT_TRUE(hub.Subscribe(make(i % 2 ? "a" : "b", false)).ok());
    }

    std::vector<std::shared_ptr<Subscriber>> racers;
    for (int i = 0; i < kThreads; ++i) {
      racers.push_back(make(i % 3 == 0 ? "a" : i % 3 == 1 ? "b" : "c", true));
    }
    absl::Barrier start(kThreads + 1);
    absl::Mutex mu;
    int joined = 0;
    std::vector<std::thread> threads;
    for (int i = 0; i < kThreads; ++i) {
      threads.emplace_back([&, i] {
        start.Block();
        if (hub.Subscribe(racers[i]).ok()) {
          absl::MutexLock lock(&mu);
          ++joined;
        }
      });
    }
    start.Block();
    ASSERT_TRUE(hub.CreateStream(Description(clip, "c")).ok());
    for (std::thread& thread : threads) thread.join();
    EXPECT_GE(joined, 1);
    EXPECT_LE(joined, kFree);
    int live = 0;
    for (const char* name : {"a", "b", "c"}) {
      live += hub.Find(name)->num_subscribers();
    }
    EXPECT_EQ(live, kTaken + joined);

    // The places nobody took are still free, and no more.
    int later = 0;
    for (int i = 0; i < kLimit; ++i) {
      if (hub.Subscribe(make("a", false)).ok()) ++later;
    }
    EXPECT_EQ(later, kLimit - kTaken - joined);

    hub.Shutdown();
    for (const auto& subscriber : subscribers) subscriber->OnDone();
  }
}

}  // namespace
}  // namespace mocast::server
