// codec_probe: one clip, one mode, a few targets: rate, PSNR, VPSNR. A quick
// tool for tuning; bench/codec_rd is the benchmark.
//   codec_probe CLIP.bvh MODE [--resample HZ] TARGET...
// A TARGET qN is the fixed quantizer index N instead of a rate.
// Environment: MGROUPS=a,b (groups to code), GROUPRATES=a=BPS,b=BPS
// (per-group targets, as mocast encode --group-rates; each group's rate
// after the first second is then printed as its controller counts it),
// INTRA=S (intra interval), BLOCK=S (block duration), OUTBVH=FILE (write the
// decoded clip and, as FILE.orig.bvh, the input), SECONDS=1 (print the bits
// of every calendar second), FRAMING=1 (print the share of packet bytes
// outside the group payloads), LENGTH=1 (tell the encoder the clip's length,
// as mocast encode does: EncoderConfig::total_frames). Each line also gives
// the worst whole second after the first two against the target and how
// many are outside +-25 %. PHASE=1 prints the mean bits of a packet by its
// place after the last intra packet (0: the intra packet itself).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench/mocast_codec_runner.h"
#include "motion/bvh.h"
#include "motion/resample.h"

int main(int argc, char** argv) {
  using namespace mocast;
  if (argc < 4) {
    std::fprintf(stderr,
                 "usage: codec_probe CLIP MODE [--resample HZ] TARGET...\n");
    return 2;
  }
  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(argv[1]);
  if (!clip.ok()) {
    std::fprintf(stderr, "%s\n", std::string(clip.status().message()).c_str());
    return 1;
  }
  std::optional<codec::CodecMode> mode = codec::ParseCodecMode(argv[2]);
  if (!mode) return 2;
  int i = 3;
  if (std::string(argv[i]) == "--resample") {
    clip = motion::Resample(*clip, std::atof(argv[i + 1]));
    i += 2;
  }
  for (; i < argc; ++i) {
    codec::EncoderConfig config;
    config.mode = *mode;
    if (argv[i][0] == 'q') {
      config.fixed_step_index = std::atoi(argv[i] + 1);
      config.target_bps = 1;
    } else {
      config.target_bps = std::atof(argv[i]);
    }
    if (getenv("MGROUPS")) {
      std::string error;
      config.groups = *codec::ParseGroupList(getenv("MGROUPS"), &error);
    }
    if (getenv("GROUPRATES")) {
      std::string error;
      if (!codec::ParseGroupRates(getenv("GROUPRATES"),
                                  &config.group_target_bps, &error)) {
        std::fprintf(stderr, "GROUPRATES: %s\n", error.c_str());
        return 2;
      }
    }
    if (getenv("BLOCK")) config.block_duration_s = std::atof(getenv("BLOCK"));
    if (getenv("INTRA")) config.intra_interval_s = std::atof(getenv("INTRA"));
    if (getenv("LENGTH") && std::string(getenv("LENGTH")) == "1") {
      config.total_frames = clip->num_frames();
    }
    absl::StatusOr<bench::CodecRun> run = bench::RunMocastCodec(*clip, config);
    if (!run.ok()) {
      std::fprintf(stderr, "%s\n", std::string(run.status().message()).c_str());
      return 1;
    }
    // The worst whole second after the first two against the target.
    double worst = 0;
    int outside = 0, counted = 0;
    const size_t whole = static_cast<size_t>(clip->duration_s());
    for (size_t s = 2; s < whole && s < run->bits_per_second.size(); ++s) {
      const double d = run->bits_per_second[s] / config.target_bps - 1.0;
      if (std::abs(d) > std::abs(worst)) worst = d;
      outside += std::abs(d) > 0.25;
      ++counted;
    }
    std::printf(
        "target %8.0f  rate %9.1f  (after 1 s %9.1f)  psnr %6.2f  vpsnr %6.2f  "
        "tvpsnr %6.2f  worst-second %+6.1f%%  outside %d/%d %s\n",
        config.target_bps, run->bps, run->bps_after_1s, run->psnr_db,
        run->vpsnr_db, run->translation_vpsnr_db, 100 * worst, outside, counted,
        run->rate_warning.c_str());
    if (getenv("SECONDS")) {
      for (double b : run->bits_per_second) std::printf(" %.0f", b);
      std::printf("\n");
    }
    if (getenv("PACKETS")) {
      for (const bench::CodecRun::PacketRecord& p : run->packets) {
        std::printf(" %lld%s", static_cast<long long>(p.bytes),
                    p.intra ? "i" : "");
      }
      std::printf("\n");
    }
    if (getenv("PHASE")) {
      std::vector<double> sum, count;
      size_t since = 0;
      for (const bench::CodecRun::PacketRecord& p : run->packets) {
        since = p.intra ? 0 : since + 1;
        if (sum.size() <= since) sum.resize(since + 1), count.resize(since + 1);
        sum[since] += 8.0 * p.bytes;
        count[since] += 1;
      }
      std::printf("  bits by packet after intra:");
      for (size_t k = 0; k < sum.size(); ++k) {
        std::printf(" %.0f", sum[k] / std::max(count[k], 1.0));
      }
      std::printf("\n");
    }
    if (getenv("FRAMING")) {
      std::printf(
          "  packets' framing %.1f %% of the bytes, %.2f payloads and "
          "%.2f payload bytes per frame\n",
          100.0 * run->framing_bytes / std::max<int64_t>(run->bytes, 1),
          static_cast<double>(run->payloads) / clip->num_frames(),
          static_cast<double>(run->bytes - run->framing_bytes) /
              clip->num_frames());
    }
    if (getenv("GROUPRATES")) {
      for (motion::JointGroup g : motion::kAllJointGroups) {
        const double t = config.group_target_bps[static_cast<int>(g)];
        if (t <= 0) continue;
        const double r = run->group_bps_after_1s[static_cast<int>(g)];
        std::printf("  %-10s target %6.0f  after 1 s %8.1f (%+.1f %%)\n",
                    std::string(motion::JointGroupName(g)).c_str(), t, r,
                    100 * (r / t - 1));
      }
    }
    if (getenv("OUTBVH")) {
      (void)motion::WriteBvhFile(run->decoded, getenv("OUTBVH"));
      (void)motion::WriteBvhFile(*clip,
                                 std::string(getenv("OUTBVH")) + ".orig.bvh");
    }
  }
  return 0;
}
