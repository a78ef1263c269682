#include "client/plot.h"

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace mocast::client {

std::string ShellQuote(std::string_view text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  out += "'";
  return out;
}

std::string GnuplotQuote(std::string_view text) {
  std::string out = "'";
  for (char c : text) {
    out += c;
    if (c == '\'') out += '\'';
  }
  out += "'";
  return out;
}

absl::Status WriteTextFile(const std::string& path, std::string_view text) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) return absl::InternalError(absl::StrCat("cannot write ", path));
  file.write(text.data(), static_cast<std::streamsize>(text.size()));
  file.close();
  if (!file) return absl::InternalError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

absl::Status RunGnuplot(const std::string& script_path,
                        const std::string& log_path,
                        const std::string& program) {
  const std::string probe =
      absl::StrCat("command -v ", ShellQuote(program), " >/dev/null 2>&1");
  if (std::system(probe.c_str()) != 0) {
    return absl::FailedPreconditionError(
        absl::StrCat(program,
                     " not found: install gnuplot (Debian: apt-get install "
                     "gnuplot-nox) or leave out --plots"));
  }
  const std::string command =
      absl::StrCat(ShellQuote(program), " ", ShellQuote(script_path), " >",
                   ShellQuote(log_path), " 2>&1");
  const int status = std::system(command.c_str());
  if (status == -1) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot start ", program));
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return absl::OkStatus();
  std::ifstream log(log_path);
  std::stringstream text;
  text << log.rdbuf();
  std::string tail = text.str();
  if (tail.size() > 600) tail = "..." + tail.substr(tail.size() - 600);
  const std::string how =
      WIFEXITED(status)
          ? absl::StrCat("exited with status ", WEXITSTATUS(status))
          : "was killed by a signal";
  return absl::InternalError(
      absl::StrCat(program, " on ", script_path, " ", how, ": ", tail));
}

}  // namespace mocast::client
