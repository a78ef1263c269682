// Running gnuplot (a runtime tool, Debian's gnuplot-nox) on a generated script
// and data files: the plot back end of the `mocast` commands.
//
// Functions only; they touch the file system and start processes, and are
// safe to call from one thread at a time per output directory.
#ifndef MOCAST_CLIENT_PLOT_H_
#define MOCAST_CLIENT_PLOT_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace mocast::client {

// `text` in single quotes for /bin/sh ('\'' for a quote inside).
std::string ShellQuote(std::string_view text);

// `text` as a gnuplot single-quoted string literal ('' for a quote inside).
std::string GnuplotQuote(std::string_view text);

// Writes (replaces) a file. Internal naming the path on failure.
absl::Status WriteTextFile(const std::string& path, std::string_view text);

// Runs `program` (found on PATH unless it contains a '/') on the script file,
// with its messages captured in `log_path`. FailedPrecondition when the
// program cannot be found or run; Internal with the end of the log when it
// exits with a non-zero status.
absl::Status RunGnuplot(const std::string& script_path,
                        const std::string& log_path,
                        const std::string& program = "gnuplot");

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_PLOT_H_
