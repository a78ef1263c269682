// Limits: the bounds mocastd puts on what clients may ask of it, each a
// flag (server/server_config.cc). Past a bound the call gets
// RESOURCE_EXHAUSTED with a message naming the limit and its flag (a
// malformed value gets INVALID_ARGUMENT), nothing else changes, and the
// rejection is counted (server/rejections.h). Zero turns off the limits
// that say so. Plain values.
#ifndef MOCAST_SERVER_LIMITS_H_
#define MOCAST_SERVER_LIMITS_H_

namespace mocast::server {

struct Limits {
  // --max-subscribers-per-stream: subscribers of one stream, all tiers.
  int max_subscribers_per_stream = 256;
  // --max-subscribers: subscribers of the server, waiting ones included.
  int max_subscribers = 4096;
  // --max-channels: channels (DOFs) of a stream's skeleton (at most
  // motion::kMaxChannels).
  int max_channels = 1024;
  // --max-joints: joints of a stream's skeleton (at most motion::kMaxJoints).
  int max_joints = 256;
  // --max-frames-per-batch: frames of one FrameBatch.
  int max_frames_per_batch = 1000;
  // --max-message-bytes: largest message the server receives (gRPC's own
  // default is 4 MiB); a larger one gets RESOURCE_EXHAUSTED
  // (server/message_size.h).
  int max_message_bytes = 1 << 20;
  // --max-rate-factor: a publisher sends at most this many times its
  // declared sample rate (stream time against wall time), after
  // --rate-burst seconds of stream time sent at once; 0: no limit.
  double max_rate_factor = 2.0;
  double rate_burst_s = 10.0;
  // --publisher-idle-timeout: a stream whose publisher sends no frame for
  // this long ends (RESOURCE_EXHAUSTED for its publisher and subscribers);
  // 0: never.
  double publisher_idle_timeout_s = 30.0;
  // --keepalive-time / --keepalive-timeout: the server pings an idle
  // connection every keepalive_time_s and closes it when a ping is not
  // answered within keepalive_timeout_s.
  double keepalive_time_s = 60.0;
  double keepalive_timeout_s = 20.0;
  // --min-ping-interval: a client's pings closer than this without data
  // count as strikes; after two the connection is closed (GOAWAY).
  double min_ping_interval_s = 10.0;
  // --max-connection-idle: a connection without calls for this long is
  // closed (GOAWAY; clients reconnect when they need to).
  double max_connection_idle_s = 300.0;
  // --max-calls-per-connection: concurrent calls (HTTP/2 streams) of one
  // connection; the client queues the ones beyond.
  int max_calls_per_connection = 100;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_LIMITS_H_
