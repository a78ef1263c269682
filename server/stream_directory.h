// StreamDirectory: what a hub asks beyond itself when it opens and ends a
// local stream: the cluster's directory of stream names (server/cluster/).
// Outside a cluster a hub has none, and names are unique in the hub alone.
//
// Implementations are thread-safe; the hub calls them without its lock.
#ifndef MOCAST_SERVER_STREAM_DIRECTORY_H_
#define MOCAST_SERVER_STREAM_DIRECTORY_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "proto/convert.h"

namespace mocast::server {

class Stream;

class StreamDirectory {
 public:
  virtual ~StreamDirectory() = default;

  // Claims the stream's name for a publisher at this node; returns the
  // claim's id, which Opened() and Release() name. AlreadyExists when a
  // live publisher elsewhere has it; Unavailable when the directory cannot
  // be reached. Blocks for a bounded time (a round trip).
  virtual absl::StatusOr<std::string> Claim(
      const proto::StreamDescription& description) = 0;
  // The claimed stream is live in the hub.
  virtual void Opened(const std::shared_ptr<Stream>& stream,
                      const std::string& claim) = 0;
  // The claimed stream ended with `status`, or was never opened; the name
  // is free again. Must not block.
  virtual void Release(const std::string& name, const std::string& claim,
                       const absl::Status& status) = 0;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_STREAM_DIRECTORY_H_
