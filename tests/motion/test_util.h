// Helpers shared by the motion tests.
#ifndef MOCAST_TESTS_MOTION_TEST_UTIL_H_
#define MOCAST_TESTS_MOTION_TEST_UTIL_H_

#include <filesystem>
#include <string>
#include <vector>

namespace mocast::motion::testing {

inline std::string TestDataPath(const std::string& name) {
  return std::string(MOCAST_TEST_DATA_DIR) + "/" + name;
}

// Every .bvh file of the development set, sorted; empty if the set is absent.
inline std::vector<std::string> DevelopmentClips() {
  std::vector<std::string> paths;
  std::error_code ec;
  if (!std::filesystem::is_directory(MOCAST_DEV_BVH_DIR, ec)) return paths;
  for (const auto& entry :
       std::filesystem::directory_iterator(MOCAST_DEV_BVH_DIR, ec)) {
    if (entry.path().extension() == ".bvh") paths.push_back(entry.path());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

}  // namespace mocast::motion::testing

#endif  // MOCAST_TESTS_MOTION_TEST_UTIL_H_
