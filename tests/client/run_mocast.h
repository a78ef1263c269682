// Test helpers that run the built `mocast` binary: a fresh temporary
// directory per test, and the binary's exit code, stdout and stderr.
#ifndef MOCAST_TESTS_CLIENT_RUN_MOCAST_H_
#define MOCAST_TESTS_CLIENT_RUN_MOCAST_H_

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gtest/gtest.h"

namespace mocast::client {

// An empty directory under the system's temporary directory, named after
// `name`, the running test and the process.
inline std::filesystem::path TempDir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::temp_directory_path() /
                              ("mocast_" + name + "_" + info->name() + "_" +
                               std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// Runs `mocast ARGS` (a shell command line: quote paths) with its output in
// files of `dir`.
inline RunResult RunMocast(const std::string& args,
                           const std::filesystem::path& dir) {
  const std::string binary = std::string(MOCAST_BINARY_DIR) + "/client/mocast";
  EXPECT_TRUE(std::filesystem::exists(binary))
      << binary << " is missing: build the mocast target first";
  const std::string command = binary + " " + args + " > '" +
                              (dir / "stdout").string() + "' 2> '" +
                              (dir / "stderr").string() + "'";
  RunResult result;
  const int status = std::system(command.c_str());
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadFile(dir / "stdout");
  result.err = ReadFile(dir / "stderr");
  return result;
}

}  // namespace mocast::client

#endif  // MOCAST_TESTS_CLIENT_RUN_MOCAST_H_
