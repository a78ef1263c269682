/* The C API of the mocast decoder (libmocast_decoder): for programs in other
 * languages (C, C# through P/Invoke, Rust, Unreal, Godot) that subscribe
 * with ENCODED delivery and decode the packets themselves.
 *
 * Use: create a decoder from the `codec_header` bytes of the
 * SubscriptionStart message and the subscribed groups, then give it the
 * `data` of every Packet in order; each call writes the packet's frames
 * (frames x channels values, row-major, channels in skeleton order,
 * positions in skeleton units, rotations in degrees) into the caller's
 * buffer. Channels of groups not decoded are 0. A decoder starts at an
 * intra packet (Packet.intra) and, after a corrupt packet, waits for the
 * next one.
 *
 * Contract: no function throws or aborts on any input; errors are a
 * mocast_status with a message (mocast_last_error). Decoding allocates no
 * memory once the decoder has decoded its first intra and inter packets,
 * except on errors and for a block shorter than the stream's block length
 * (a stream's last one). A decoder is not thread-safe: use one per
 * thread, or lock. Different decoders are independent. Strings returned
 * live as long as the decoder (mocast_last_error: until its next call).
 */
#ifndef MOCAST_CODEC_C_API_H_
#define MOCAST_CODEC_C_API_H_

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#if defined(MOCAST_DECODER_BUILD)
#define MOCAST_DECODER_API __declspec(dllexport)
#else
#define MOCAST_DECODER_API __declspec(dllimport)
#endif
#else
#define MOCAST_DECODER_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* The library's version, "MAJOR.MINOR.PATCH"; the soname carries MAJOR. */
MOCAST_DECODER_API const char* mocast_decoder_version(void);

typedef enum mocast_status {
  MOCAST_OK = 0,
  /* A null pointer, a bad group list, or a stream header the library
   * rejects (invalid skeleton, unknown bitstream major version). */
  MOCAST_INVALID_ARGUMENT = 1,
  /* Truncated or malformed bytes (header or packet); after a bad packet the
   * decoder waits for the next intra packet. */
  MOCAST_DATA_LOSS = 2,
  /* An inter packet while the decoder is not synchronized: skip packets
   * until one with Packet.intra set. Nothing changed. */
  MOCAST_NEED_INTRA = 3,
  /* The caller's buffer holds fewer values than the packet's frames x
   * channels; *num_frames says how many frames it needs. Nothing changed:
   * call again with a larger buffer. */
  MOCAST_BUFFER_TOO_SMALL = 4,
  MOCAST_OUT_OF_MEMORY = 5,
  /* A bug in the library (an unexpected exception); the message says what. */
  MOCAST_INTERNAL = 6
} mocast_status;

/* "OK", "INVALID_ARGUMENT", ...; "UNKNOWN" for other values. */
MOCAST_DECODER_API const char* mocast_status_name(mocast_status status);

/* Joint groups: bit g of a group mask is group g. */
enum {
  MOCAST_GROUP_ROOT_TORSO = 1 << 0,
  MOCAST_GROUP_NECK_HEAD = 1 << 1,
  MOCAST_GROUP_LEFT_ARM = 1 << 2,
  MOCAST_GROUP_LEFT_HAND = 1 << 3,
  MOCAST_GROUP_RIGHT_ARM = 1 << 4,
  MOCAST_GROUP_RIGHT_HAND = 1 << 5,
  MOCAST_GROUP_LEFT_LEG = 1 << 6,
  MOCAST_GROUP_RIGHT_LEG = 1 << 7,
  MOCAST_ALL_GROUPS = 0xFF
};

/* The mask of a comma-separated list of group names as in
 * SubscriptionStart.groups ("left_arm,right_hand", or "all"). Joining the
 * repeated field with commas gives the list. MOCAST_INVALID_ARGUMENT for a
 * null pointer or an unknown name (*mask unchanged). */
MOCAST_DECODER_API mocast_status mocast_group_mask_from_names(const char* list,
                                                              uint32_t* mask);

typedef struct mocast_decoder mocast_decoder;

/* Creates a decoder for the stream header `header` (header_size bytes,
 * SubscriptionStart.codec_header) that decodes the groups in `groups` that
 * the stream has (MOCAST_ALL_GROUPS, or mocast_group_mask_from_names of
 * SubscriptionStart.groups). On success *decoder is the new decoder, owned
 * by the caller (mocast_decoder_destroy). On failure *decoder is NULL and,
 * if `error` is not NULL, the message is copied into it (at most
 * error_size bytes with the terminating 0). The header bytes are not
 * borrowed. */
MOCAST_DECODER_API mocast_status mocast_decoder_create(
    const uint8_t* header, size_t header_size, uint32_t groups,
    mocast_decoder** decoder, char* error, size_t error_size);

/* Frees the decoder; NULL is fine. */
MOCAST_DECODER_API void mocast_decoder_destroy(mocast_decoder* decoder);

/* The message of the decoder's last failed call, "" after a successful one
 * (and for a NULL decoder: a fixed message). */
MOCAST_DECODER_API const char* mocast_last_error(const mocast_decoder* decoder);

/* Decodes one packet (packet_size bytes; 0 bytes is a valid packet: nothing
 * changed; `packet` may be NULL then) into frames[0 .. *num_frames *
 * channels), capacity being the number of values `frames` holds. A
 * buffer of mocast_decoder_max_frames x mocast_decoder_channels values
 * always suffices. On success *num_frames is the packet's frame count
 * (1 in low-delay and lossless mode, up to the block length in block
 * mode). Errors: MOCAST_INVALID_ARGUMENT (null pointer), MOCAST_NEED_INTRA,
 * MOCAST_DATA_LOSS, MOCAST_BUFFER_TOO_SMALL (*num_frames set to the frames
 * needed). On every error but MOCAST_BUFFER_TOO_SMALL the buffer's
 * contents are unspecified. */
MOCAST_DECODER_API mocast_status mocast_decoder_decode(
    mocast_decoder* decoder, const uint8_t* packet, size_t packet_size,
    float* frames, size_t capacity, int* num_frames);

/* The same into doubles: the decoder's own precision (in lossless mode both
 * give the publisher's float32 values exactly). */
MOCAST_DECODER_API mocast_status mocast_decoder_decode_double(
    mocast_decoder* decoder, const uint8_t* packet, size_t packet_size,
    double* frames, size_t capacity, int* num_frames);

/* 1 once an intra packet has been decoded and no error since, else 0. */
MOCAST_DECODER_API int mocast_decoder_synchronized(
    const mocast_decoder* decoder);

/* The stream: channels per frame, frames per second, the most frames a
 * packet holds (1, or the block length), the groups the stream has, the
 * groups this decoder decodes, and the codec mode (0 low-delay, 1 block,
 * 2 lossless). 0 for a NULL decoder. */
MOCAST_DECODER_API int mocast_decoder_channels(const mocast_decoder* decoder);
MOCAST_DECODER_API double mocast_decoder_sample_rate(
    const mocast_decoder* decoder);
MOCAST_DECODER_API int mocast_decoder_max_frames(const mocast_decoder* decoder);
MOCAST_DECODER_API uint32_t
mocast_decoder_stream_groups(const mocast_decoder* decoder);
MOCAST_DECODER_API uint32_t
mocast_decoder_groups(const mocast_decoder* decoder);
MOCAST_DECODER_API int mocast_decoder_mode(const mocast_decoder* decoder);

/* The skeleton, so that values can be applied to an engine's bones: joints
 * in order (parents first), each with its name, parent index (-1 for the
 * root), offset from the parent (3 values, skeleton units), and channels in
 * frame order, each a value of the mocast.v1 Channel enum (1..3: X/Y/Z
 * position, 4..6: X/Y/Z rotation). Out-of-range indices give NULL, -2, 0
 * or MOCAST_INVALID_ARGUMENT; the first channel of joint j is at column
 * mocast_decoder_joint_first_channel(d, j) of a frame. */
MOCAST_DECODER_API int mocast_decoder_joints(const mocast_decoder* decoder);
MOCAST_DECODER_API const char* mocast_decoder_joint_name(
    const mocast_decoder* decoder, int joint);
MOCAST_DECODER_API int mocast_decoder_joint_parent(
    const mocast_decoder* decoder, int joint);
MOCAST_DECODER_API mocast_status mocast_decoder_joint_offset(
    const mocast_decoder* decoder, int joint, double offset[3]);
MOCAST_DECODER_API int mocast_decoder_joint_channels(
    const mocast_decoder* decoder, int joint);
MOCAST_DECODER_API int mocast_decoder_joint_first_channel(
    const mocast_decoder* decoder, int joint);
MOCAST_DECODER_API int mocast_decoder_joint_channel(
    const mocast_decoder* decoder, int joint, int index);

#ifdef __cplusplus
}  // extern "C"
#endif

#endif /* MOCAST_CODEC_C_API_H_ */
