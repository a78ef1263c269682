/* Tests of the decoder's C API (codec/c_api.h) from C: decodes the golden
 * .mcs files of tests/data (the container parsed here, in C, as
 * codec/FORMAT.md lays it out), and checks that bad input gives error
 * codes. Usage: c_api_test DATA_DIR. Prints each failed check; exit status
 * 1 if any failed. */
#include <math.h>
#include <mocast/c_api.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond)                                                      \
  do {                                                                   \
    if (!(cond)) {                                                       \
      if (failures < 20)                                                 \
        fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, \
                #cond);                                                  \
      ++failures;                                                        \
    }                                                                    \
  } while (0)

#define CHECK_STATUS(expr, want)                                          \
  do {                                                                    \
    mocast_status got_ = (expr);                                          \
    if (got_ != (want)) {                                                 \
      fprintf(stderr, "%s:%d: %s gave %s, want %s\n", __FILE__, __LINE__, \
              #expr, mocast_status_name(got_), mocast_status_name(want)); \
      ++failures;                                                         \
    }                                                                     \
  } while (0)

/* A .mcs file split into its header blob and packets (pointers into
 * `bytes`). */
typedef struct {
  uint8_t* bytes;
  size_t size;
  const uint8_t* header;
  size_t header_size;
  const uint8_t** packets;
  size_t* packet_sizes;
  size_t num_packets;
} mcs;

static int read_varint(const uint8_t* p, size_t size, size_t* pos,
                       uint64_t* value) {
  int shift = 0;
  *value = 0;
  while (*pos < size && shift < 64) {
    uint8_t b = p[(*pos)++];
    *value |= (uint64_t)(b & 0x7F) << shift;
    if (!(b & 0x80)) return 1;
    shift += 7;
  }
  return 0;
}

/* 1 on success. The CRCs are not checked: the golden files are intact. */
static int read_mcs(const char* path, mcs* file) {
  FILE* f = fopen(path, "rb");
  size_t pos = 8, capacity = 64;
  uint64_t n = 0;
  memset(file, 0, sizeof *file);
  if (f == NULL) return 0;
  fseek(f, 0, SEEK_END);
  file->size = (size_t)ftell(f);
  fseek(f, 0, SEEK_SET);
  file->bytes = malloc(file->size);
  if (fread(file->bytes, 1, file->size, f) != file->size) {
    fclose(f);
    return 0;
  }
  fclose(f);
  if (file->size < 8 || memcmp(file->bytes, "MCS\x1a", 4) != 0) return 0;
  if (!read_varint(file->bytes, file->size, &pos, &n)) return 0;
  file->header = file->bytes + pos;
  file->header_size = (size_t)n;
  pos += (size_t)n + 4;
  file->packets = malloc(capacity * sizeof *file->packets);
  file->packet_sizes = malloc(capacity * sizeof *file->packet_sizes);
  for (;;) {
    if (!read_varint(file->bytes, file->size, &pos, &n)) return 0;
    if (n == 0) break; /* the end marker */
    if (pos + n + 4 > file->size) return 0;
    if (file->num_packets == capacity) {
      capacity *= 2;
      file->packets = realloc(file->packets, capacity * sizeof *file->packets);
      file->packet_sizes =
          realloc(file->packet_sizes, capacity * sizeof *file->packet_sizes);
    }
    file->packets[file->num_packets] = file->bytes + pos;
    file->packet_sizes[file->num_packets] = (size_t)n;
    ++file->num_packets;
    pos += (size_t)n + 4;
  }
  if (!read_varint(file->bytes, file->size, &pos, &n)) return 0;
  return n == file->num_packets;
}

static void free_mcs(mcs* file) {
  free(file->bytes);
  free(file->packets);
  free(file->packet_sizes);
}

/* Decodes every packet of the file as float and as double; checks they
 * agree, that the values are finite and the frame count. */
static void test_golden(const char* dir, const char* name, int want_mode,
                        long want_frames) {
  char path[4096];
  mcs file;
  mocast_decoder* d = NULL;
  char error[256];
  float* f_frames;
  double* d_frames;
  size_t capacity, i;
  long total = 0;
  int k;
  snprintf(path, sizeof path, "%s/%s", dir, name);
  if (!read_mcs(path, &file)) {
    fprintf(stderr, "cannot read %s\n", path);
    ++failures;
    free_mcs(&file);
    return;
  }
  CHECK_STATUS(
      mocast_decoder_create(file.header, file.header_size, MOCAST_ALL_GROUPS,
                            &d, error, sizeof error),
      MOCAST_OK);
  if (d == NULL) {
    fprintf(stderr, "%s: %s\n", name, error);
    free_mcs(&file);
    return;
  }
  CHECK(mocast_decoder_mode(d) == want_mode);
  CHECK(mocast_decoder_channels(d) > 0);
  CHECK(mocast_decoder_sample_rate(d) > 0);
  CHECK(mocast_decoder_max_frames(d) >= 1);
  CHECK(mocast_decoder_joints(d) > 0);
  CHECK(mocast_decoder_joint_parent(d, 0) == -1);
  CHECK(mocast_decoder_joint_name(d, 0) != NULL &&
        mocast_decoder_joint_name(d, 0)[0] != '\0');
  CHECK(mocast_decoder_joint_name(d, mocast_decoder_joints(d)) == NULL);
  CHECK(mocast_decoder_joint_first_channel(d, 0) == 0);
  for (k = 0; k < mocast_decoder_joint_channels(d, 0); ++k) {
    int c = mocast_decoder_joint_channel(d, 0, k);
    CHECK(c >= 1 && c <= 6);
  }
  CHECK(mocast_decoder_groups(d) == mocast_decoder_stream_groups(d));
  CHECK(mocast_decoder_synchronized(d) == 0);
  capacity =
      (size_t)mocast_decoder_max_frames(d) * (size_t)mocast_decoder_channels(d);
  f_frames = malloc(capacity * sizeof *f_frames);
  d_frames = malloc(capacity * sizeof *d_frames);
  {
    /* A second decoder for the double output, fed the same packets. */
    mocast_decoder* d2 = NULL;
    CHECK_STATUS(mocast_decoder_create(file.header, file.header_size,
                                       MOCAST_ALL_GROUPS, &d2, NULL, 0),
                 MOCAST_OK);
    for (i = 0; i < file.num_packets && d2 != NULL; ++i) {
      int nf = 0, nd = 0;
      size_t v;
      mocast_status s = mocast_decoder_decode(
          d, file.packets[i], file.packet_sizes[i], f_frames, capacity, &nf);
      CHECK_STATUS(s, MOCAST_OK);
      CHECK_STATUS(mocast_decoder_decode_double(d2, file.packets[i],
                                                file.packet_sizes[i], d_frames,
                                                capacity, &nd),
                   MOCAST_OK);
      if (s != MOCAST_OK) {
        fprintf(stderr, "%s packet %lu: %s\n", name, (unsigned long)i,
                mocast_last_error(d));
        break;
      }
      CHECK(nf == nd && nf >= 1 && nf <= mocast_decoder_max_frames(d));
      CHECK(strcmp(mocast_last_error(d), "") == 0);
      for (v = 0; v < (size_t)nf * (size_t)mocast_decoder_channels(d); ++v) {
        if (!(isfinite(d_frames[v]) && f_frames[v] == (float)d_frames[v])) {
          fprintf(stderr, "%s packet %lu value %lu: float %.9g double %.17g\n",
                  name, (unsigned long)i, (unsigned long)v, f_frames[v],
                  d_frames[v]);
          ++failures;
          break;
        }
      }
      total += nf;
    }
    mocast_decoder_destroy(d2);
  }
  CHECK(mocast_decoder_synchronized(d) == 1);
  {
    /* A short block of 2 frames: corrupt in a stream of 1-frame packets,
     * not a too-small buffer (found by fuzz_c_api). */
    const uint8_t short_block[] = {0x00, 0x02, 0x02};
    int m = 0;
    mocast_status s = mocast_decoder_decode(d, short_block, sizeof short_block,
                                            f_frames, capacity, &m);
    if (want_mode != 1) CHECK_STATUS(s, MOCAST_DATA_LOSS);
  }
  if (total != want_frames) {
    fprintf(stderr, "%s: %ld frames decoded, want %ld\n", name, total,
            want_frames);
    ++failures;
  }
  free(f_frames);
  free(d_frames);
  mocast_decoder_destroy(d);
  free_mcs(&file);
}

/* Bad input of every kind gives an error code and changes nothing else. */
static void test_bad_input(const char* dir) {
  char path[4096];
  char error[256];
  mcs file;
  mocast_decoder* d = (mocast_decoder*)&file; /* must be set to NULL */
  uint8_t* header;
  float* frames;
  size_t capacity;
  int n = -1, n2 = -1, i;
  uint32_t mask = 0;
  const uint8_t garbage[] = {0xde, 0xad, 0xbe, 0xef, 1, 2, 3, 4, 5};
  snprintf(path, sizeof path, "%s/%s", dir, "golden_block_4k.mcs");
  if (!read_mcs(path, &file)) {
    fprintf(stderr, "cannot read %s\n", path);
    ++failures;
    free_mcs(&file);
    return;
  }

  /* Headers: garbage, truncated, another major version, NULL. */
  error[0] = '\0';
  CHECK_STATUS(mocast_decoder_create(garbage, sizeof garbage, MOCAST_ALL_GROUPS,
                                     &d, error, sizeof error),
               MOCAST_INVALID_ARGUMENT);
  CHECK(d == NULL);
  CHECK(strlen(error) > 0);
  for (i = 0; i < (int)file.header_size; i += 7) {
    mocast_status s = mocast_decoder_create(file.header, (size_t)i,
                                            MOCAST_ALL_GROUPS, &d, error, 8);
    if (!(s == MOCAST_DATA_LOSS || s == MOCAST_INVALID_ARGUMENT))
      fprintf(stderr, "header cut at %d: %s %s\n", i, mocast_status_name(s),
              error);
    CHECK(s == MOCAST_DATA_LOSS || s == MOCAST_INVALID_ARGUMENT);
    CHECK(d == NULL);
    CHECK(strlen(error) < 8); /* the message is cut to the buffer */
  }
  header = malloc(file.header_size);
  memcpy(header, file.header, file.header_size);
  header[4] = 99; /* bitstream major version */
  CHECK_STATUS(
      mocast_decoder_create(header, file.header_size, MOCAST_ALL_GROUPS, &d,
                            error, sizeof error),
      MOCAST_INVALID_ARGUMENT);
  CHECK(strstr(error, "version") != NULL);
  free(header);
  CHECK_STATUS(mocast_decoder_create(NULL, 10, MOCAST_ALL_GROUPS, &d, error,
                                     sizeof error),
               MOCAST_INVALID_ARGUMENT);
  CHECK_STATUS(
      mocast_decoder_create(file.header, file.header_size, MOCAST_ALL_GROUPS,
                            NULL, error, sizeof error),
      MOCAST_INVALID_ARGUMENT);
  CHECK_STATUS(mocast_decoder_create(file.header, file.header_size, 0x100, &d,
                                     error, sizeof error),
               MOCAST_INVALID_ARGUMENT);

  /* Group names. */
  CHECK_STATUS(mocast_group_mask_from_names("left_arm,right_hand", &mask),
               MOCAST_OK);
  CHECK(mask == (MOCAST_GROUP_LEFT_ARM | MOCAST_GROUP_RIGHT_HAND));
  CHECK_STATUS(mocast_group_mask_from_names("all", &mask), MOCAST_OK);
  CHECK(mask == MOCAST_ALL_GROUPS);
  CHECK_STATUS(mocast_group_mask_from_names("left_elbow", &mask),
               MOCAST_INVALID_ARGUMENT);
  CHECK(mask == MOCAST_ALL_GROUPS);
  CHECK_STATUS(mocast_group_mask_from_names(NULL, &mask),
               MOCAST_INVALID_ARGUMENT);

  /* NULL decoder everywhere. */
  CHECK_STATUS(
      mocast_decoder_decode(NULL, garbage, sizeof garbage, NULL, 0, &n),
      MOCAST_INVALID_ARGUMENT);
  CHECK(strlen(mocast_last_error(NULL)) > 0);
  CHECK(mocast_decoder_channels(NULL) == 0);
  CHECK(mocast_decoder_joint_name(NULL, 0) == NULL);
  mocast_decoder_destroy(NULL);

  CHECK_STATUS(
      mocast_decoder_create(file.header, file.header_size, MOCAST_ALL_GROUPS,
                            &d, error, sizeof error),
      MOCAST_OK);
  if (d == NULL) {
    free_mcs(&file);
    return;
  }
  capacity =
      (size_t)mocast_decoder_max_frames(d) * (size_t)mocast_decoder_channels(d);
  frames = malloc(capacity * sizeof *frames);

  /* An inter packet first: wait for an intra one. */
  CHECK_STATUS(mocast_decoder_decode(d, file.packets[1], file.packet_sizes[1],
                                     frames, capacity, &n),
               MOCAST_NEED_INTRA);
  CHECK(strlen(mocast_last_error(d)) > 0);
  /* NULL pointers. */
  CHECK_STATUS(mocast_decoder_decode(d, NULL, 5, frames, capacity, &n),
               MOCAST_INVALID_ARGUMENT);
  CHECK_STATUS(mocast_decoder_decode(d, file.packets[0], file.packet_sizes[0],
                                     NULL, capacity, &n),
               MOCAST_INVALID_ARGUMENT);
  CHECK_STATUS(mocast_decoder_decode(d, file.packets[0], file.packet_sizes[0],
                                     frames, capacity, NULL),
               MOCAST_INVALID_ARGUMENT);
  /* Too small a buffer: the frames needed, and nothing changed. */
  CHECK_STATUS(mocast_decoder_decode(d, file.packets[0], file.packet_sizes[0],
                                     frames, capacity - 1, &n),
               MOCAST_BUFFER_TOO_SMALL);
  CHECK(n == mocast_decoder_max_frames(d));
  CHECK(mocast_decoder_synchronized(d) == 0);
  CHECK_STATUS(mocast_decoder_decode(d, file.packets[0], file.packet_sizes[0],
                                     frames, capacity, &n2),
               MOCAST_OK);
  CHECK(n2 == n);
  CHECK(mocast_decoder_synchronized(d) == 1);
  /* A garbage packet: an error, then the decoder waits for an intra
   * packet. */
  CHECK_STATUS(
      mocast_decoder_decode(d, garbage, sizeof garbage, frames, capacity, &n),
      MOCAST_DATA_LOSS);
  CHECK(mocast_decoder_synchronized(d) == 0);
  CHECK_STATUS(mocast_decoder_decode(d, file.packets[1], file.packet_sizes[1],
                                     frames, capacity, &n),
               MOCAST_NEED_INTRA);
  /* A frame count above the block length: corrupt, not a small buffer
   * (found by fuzz_c_api). */
  {
    const uint8_t long_block[] = {0x00, 0x03, 0xFF, 0x01};
    CHECK_STATUS(mocast_decoder_decode(d, long_block, sizeof long_block, frames,
                                       capacity, &n),
                 MOCAST_DATA_LOSS);
  }
  /* Every truncation of the intra packet: an error code or frames, never a
   * crash. */
  for (i = 0; i < (int)file.packet_sizes[0]; ++i) {
    mocast_status s = mocast_decoder_decode(d, file.packets[0], (size_t)i,
                                            frames, capacity, &n);
    if (!(s == MOCAST_OK || s == MOCAST_DATA_LOSS || s == MOCAST_NEED_INTRA))
      fprintf(stderr, "packet cut at %d: %s %s\n", i, mocast_status_name(s),
              mocast_last_error(d));
    CHECK(s == MOCAST_OK || s == MOCAST_DATA_LOSS || s == MOCAST_NEED_INTRA);
  }
  CHECK_STATUS(mocast_decoder_decode(d, file.packets[0], file.packet_sizes[0],
                                     frames, capacity, &n),
               MOCAST_OK);
  CHECK(strcmp(mocast_last_error(d), "") == 0);
  free(frames);
  mocast_decoder_destroy(d);
  free_mcs(&file);
}

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: c_api_test DATA_DIR\n");
    return 2;
  }
  printf("libmocast_decoder %s\n", mocast_decoder_version());
  CHECK(strcmp(mocast_status_name(MOCAST_DATA_LOSS), "DATA_LOSS") == 0);
  /* The golden files hold the bundled clip cmu-max_131_01, its first 240
   * frames. */
  test_golden(argv[1], "golden_low_delay_8k.mcs", 0, 240);
  test_golden(argv[1], "golden_block_4k.mcs", 1, 240);
  test_golden(argv[1], "golden_lossless.mcs", 2, 240);
  test_bad_input(argv[1]);
  if (failures > 0) {
    fprintf(stderr, "%d checks failed\n", failures);
    return 1;
  }
  printf("all checks passed\n");
  return 0;
}
