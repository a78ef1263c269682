// The web viewer in a real browser: Debian's headless Chromium, driven by
// tests/web/viewer_check.mjs (puppeteer-core from npm, installed into the
// build directory on first use), against a live mocastd (the built binary,
// --web-listen) with the bundled clip publishing (`mocast ingest --loop`).
// The script checks that the skeleton is drawn and moves, that tier and
// groups change while playing and that no console error is logged; this
// test checks that the numbers the charts show are GetStreamStats' within
// the update interval. Skips, saying so, without Chromium, Node.js or npm
// packages.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/server/server_test_util.h"

extern char** environ;

namespace mocast::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kBuild = MOCAST_BINARY_DIR;
const fs::path kSourceWeb = fs::path(MOCAST_TEST_DATA_DIR) / ".." / "web";

bool OnPath(const std::string& program) {
  return std::system(("command -v " + program + " > /dev/null 2>&1").c_str()) ==
         0;
}

std::string ReadText(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// A child process with stdout and stderr in `log`; killed (SIGTERM, then
// SIGKILL) when destroyed.
class Child {
 public:
  Child(std::vector<std::string> args, const fs::path& log) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawnp(&pid_, argv[0], &actions, nullptr, argv.data(), environ) !=
        0) {
      pid_ = -1;
    }
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Child() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 100; ++i) {
      if (waitpid(pid_, nullptr, WNOHANG) == pid_) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

// The first match of `pattern` in the file, waiting for it at most 30 s.
std::string WaitForMatch(const fs::path& log, const std::regex& pattern) {
  for (int i = 0; i < 300; ++i) {
    const std::string text = ReadText(log);
    std::smatch match;
    if (std::regex_search(text, match, pattern)) return match[1];
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return "";
}

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A quality in dB as the page has it: a number, "inf", or null (NaN).
double Db(const json& value) {
  if (value.is_number()) return value.get<double>();
  if (value == "inf") return std::numeric_limits<double>::infinity();
  return std::nan("");
}

struct Snapshot {
  int64_t t_ms;
  v1::StreamStats stats;
};

// npm packages of tests/web in the build directory; an error message when
// they cannot be installed.
std::string InstallPuppeteer(const fs::path& dir) {
  fs::create_directories(dir);
  for (const char* name :
       {"package.json", "package-lock.json", "viewer_check.mjs"}) {
    fs::copy_file(kSourceWeb / name, dir / name,
                  fs::copy_options::overwrite_existing);
  }
  const fs::path installed = dir / "node_modules" / ".package-lock.json";
  if (fs::exists(dir / "node_modules" / "puppeteer-core" / "package.json") &&
      fs::exists(installed)) {
    return "";
  }
  const std::string command = "cd '" + dir.string() +
                              "' && timeout 600 npm ci --no-audit --no-fund "
                              "--ignore-scripts > npm.log 2>&1";
  if (std::system(command.c_str()) != 0) {
    return "npm ci failed (is the npm registry reachable?): " +
           ReadText(dir / "npm.log").substr(0, 400);
  }
  return "";
}

TEST(WebBrowserTest, ViewerDrawsTheClipAndShowsTheServersNumbers) {
  const std::string chromium = std::getenv("MOCAST_CHROMIUM")
                                   ? std::getenv("MOCAST_CHROMIUM")
                                   : "/usr/bin/chromium";
  if (!fs::exists(chromium))
    GTEST_SKIP() << chromium << " is absent: no browser test";
  if (!OnPath("node") || !OnPath("npm"))
    GTEST_SKIP() << "Node.js or npm is absent: no browser test";
  const fs::path web = kBuild / "tests" / "web";
  if (const std::string error = InstallPuppeteer(web); !error.empty()) {
    GTEST_SKIP() << error;
  }
  const fs::path mocast = kBuild / "client" / "mocast";
  ASSERT_TRUE(fs::exists(mocast))
      << mocast << " is missing: build the mocast target";
  const fs::path out = web / "out";
  fs::remove_all(out);
  fs::create_directories(out);

  Child daemon(
      {(kBuild / "server" / "mocastd").string(), "--listen", "127.0.0.1:0",
       "--metrics-listen", "", "--web-listen", "127.0.0.1:0"},
      out / "mocastd.log");
  ASSERT_TRUE(daemon.running());
  const std::string address =
      WaitForMatch(out / "mocastd.log", std::regex("listening on ([^ \n]+)"));
  const std::string url = WaitForMatch(
      out / "mocastd.log", std::regex("web viewer on (http://[^ \n]+)"));
  ASSERT_FALSE(address.empty()) << ReadText(out / "mocastd.log");
  ASSERT_FALSE(url.empty()) << ReadText(out / "mocastd.log");
  Child ingest({mocast.string(), "ingest", "--server", address, "--stream",
                "viewer", "--loop", "--tiers", "4000,16000",
                testing::TestDataPath("cmu-max_131_01.bvh")},
               out / "ingest.log");
  auto stub = testing::NewStub(address);
  ASSERT_TRUE(testing::WaitForStats(
      stub.get(), "viewer",
      [](const v1::StreamStats& s) { return s.frames_ingested() > 0; }));

  // GetStreamStats every 50 ms while the browser looks.
  std::atomic<bool> stop{false};
  absl::Mutex mu;
  std::vector<Snapshot> snapshots;
  std::thread poller([&] {
    for (int i = 0; i < 20000 && !stop.load(); ++i) {
      Snapshot snapshot;
      snapshot.t_ms = NowMs();
      if (testing::GetStats(stub.get(), "viewer", &snapshot.stats).ok()) {
        absl::MutexLock lock(&mu);
        snapshots.push_back(std::move(snapshot));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  const std::string command = "cd '" + web.string() + "' && MOCAST_CHROMIUM='" +
                              chromium +
                              "' timeout 600 node viewer_check.mjs '" + url +
                              "' viewer '" + out.string() + "' 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::vector<json> shown;
  std::string output;
  char line[65536];
  while (fgets(line, sizeof(line), pipe) != nullptr) {
    const std::string text = line;
    if (text.rfind("SHOWN ", 0) == 0) {
      shown.push_back(json::parse(text.substr(6)));
    } else {
      output += text;
    }
  }
  const int status = pclose(pipe);
  stop = true;
  poller.join();
  EXPECT_EQ(status, 0) << output;
  EXPECT_EQ(output.find("FAIL"), std::string::npos) << output;
  std::cout << output;

  // Each set of numbers shown is GetStreamStats' at the moment the server
  // sent it (its server_time_us; the page shows it within the update
  // interval, 0.5 s): every quality, and the measured rate, lies within
  // what the snapshots of that moment +- 0.3 s span (the meter's window
  // moves with every frame, so no snapshot need hit it exactly), give or
  // take 0.05 dB and 2 %.
  ASSERT_GE(shown.size(), 3u) << output;
  absl::MutexLock lock(&mu);
  int matched = 0;
  for (const json& s : shown) {
    SCOPED_TRACE(s.dump());
    const int64_t t = s["server_time_us"].get<int64_t>() / 1000;
    EXPECT_LE(t, s["t_ms"].get<int64_t>() + 100);  // sent before shown
    const double tier_bps = s["tier_bps"].get<double>();
    EXPECT_EQ(tier_bps, 4000);
    EXPECT_EQ(s["target_bps"].get<double>(), tier_bps);
    // (kind, group) -> [min, max] over the snapshots.
    std::map<std::pair<std::string, std::string>, std::pair<double, double>>
        span;
    auto add = [&span](const std::string& kind, const std::string& group,
                       double value) {
      auto [it, fresh] = span.try_emplace({kind, group}, value, value);
      it->second.first = std::min(it->second.first, value);
      it->second.second = std::max(it->second.second, value);
    };
    for (const Snapshot& snapshot : snapshots) {
      if (snapshot.t_ms < t - 300 || snapshot.t_ms > t + 300) continue;
      for (const v1::TierStats& tier : snapshot.stats.tiers()) {
        if (tier.bitrate_bps() != tier_bps) continue;
        add("rate", "measured", tier.measured_bitrate_bps());
        add("psnr", "all", tier.all().psnr_db());
        add("vpsnr", "all", tier.all().vpsnr_db());
        for (const v1::GroupQuality& group : tier.groups()) {
          add("psnr", group.group(), group.psnr_db());
          add("vpsnr", group.group(), group.vpsnr_db());
        }
      }
    }
    ASSERT_FALSE(span.empty()) << "no GetStreamStats within the interval";
    bool all_within = true;
    for (const auto& [key, range] : span) {
      const auto& [kind, group] = key;
      const double value =
          kind == "rate" ? s["measured_bps"].get<double>() : Db(s[kind][group]);
      const double slack = kind == "rate" ? 0.02 * range.second : 0.05;
      const bool within =
          value >= range.first - slack && value <= range.second + slack;
      EXPECT_TRUE(within) << kind << " " << group << " shown " << value
                          << ", GetStreamStats " << range.first << " to "
                          << range.second;
      all_within = all_within && within;
    }
    EXPECT_EQ(span.size(), 2u * 9u + 1u);  // 8 groups and all, twice; rate
    matched += all_within ? 1 : 0;
  }
  EXPECT_EQ(matched, static_cast<int>(shown.size()));
}

}  // namespace
}  // namespace mocast::server
