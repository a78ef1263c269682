#include "codec/group_encoder.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <memory>

#include "codec/integer_encoder.h"
#include "codec/range_encoder.h"
#include "motion/angle.h"

namespace mocast::codec {

namespace {

// Dead zone of the quantizer, as a fraction of the step: |u| < (0.5 + z) q
// quantizes to zero. Zeros are cheap and the noise feedback carries the
// rounding error into later frames.
constexpr double kDeadZone = 0.15;
// Block mode quantizes its coefficients by plain rounding: measured on the
// development clips, a dead zone there costs more quality than it saves.
constexpr double kBlockDeadZone = 0.0;
// Block mode: trailing coefficients of +-1 are dropped when the squared
// error they remove, in squared steps, is below kTrimLambda times their
// estimated bits. Measured with codec_rd --quick, block / min(P, D16) at
// 45 dB, 30 Hz / native: 1.124 / 0.985 without, 1.114 / 0.959 at 0.1,
// 1.077 / 0.908 at 0.2, 1.074 / 0.897 at 0.4, 1.096 / 0.908 at 0.7. Zeroing
// lone +-1 levels inside the block too measured no better (1.075 / 0.898).
constexpr double kTrimLambda = 0.4;
// Noise feedback: the part of the last reconstruction error added to the
// next quantizer input, shaping the error spectrum as 1 / (1 - rho z^-1)
// towards low frequencies, which VMSE weighs least (seed eq. 6-15). At 30 Hz
// rho = 0.8 keeps 93 % of the best weighted-noise gain any shaping filter
// can have (1.71 of 1.83); measured at a fixed quantizer over the
// development clips (`codec_rd --quick`, low-delay-cq / P at 45 dB, 30 Hz):
// 1.387 without feedback, 1.203 at 0.6, 1.173 at 0.8, 1.199 at 0.9.
constexpr double kFeedback = 0.8;

// Skipping a group's payload: a predicted frame whose levels sum to at most
// kSkipTrialLevels is coded, and then dropped (an empty payload: all levels
// zero) when the squared error it removes, in squared steps, is less than
// kSkipLambda times its bits (its bytes and a 4-bit length). The payload's
// own overhead (a range-coder tail of about 3 bits, a length, byte
// rounding) makes a lone level of 1 cost more than it is worth. Measured
// with codec_rd --quick (low-delay / P at 45 dB, 30 Hz / native): 1.395 /
// 1.442 without skipping, 1.364 / 1.397 with; trials of sums up to 4, 8, 16
// measured worse than 2, lambda 0.1 and 0.4 worse than 0.2.
constexpr int64_t kSkipTrialLevels = 2;
constexpr double kSkipLambda = 0.2;

// Byte trimming: a low-delay payload is paid in whole bytes (a range-coder
// stream ends on a byte boundary, and the packet adds a length nibble), so
// its last byte often carries a few bits. A predicted payload is coded;
// then levels are tried one step off, each try coding the payload again
// from that level on:
//  - towards zero, a nonzero level whose step costs less error than
//    kByteTrimLambda squared steps per bit of a byte (the levels the dead
//    zone just missed), if the models estimate that the saving can take
//    the payload under its last byte (the coder's bits before its flush
//    minus the level's saving at most kByteTrimSlackBits over the byte
//    before);
//  - away from zero, a level the dead zone rounded down (its input over
//    half a step past it), if the models estimate that the extra bits fit
//    (at most kByteFillSlackBits over the payload's bytes): it can fill the
//    bits the last byte pays for anyway, with less error.
// The try with the best gain (kByteTrimLambda times the bits its bytes
// save, minus the error it adds) is kept if that is positive; up to
// kByteTrimRounds times. Trading error for the coder's exact bits instead
// (no byte boundary) measured no better than not trimming (codec_rd
// --quick 1.188 / 1.169 against 1.186 / 1.163): the dead zone already does
// that. Measured with codec_rd --quick, low-delay / P at 45 dB, 30 Hz /
// native, towards zero only: 1.186 / 1.163 without; every level tried (no
// estimate), lambda 0.05, 0.1, 0.14, 0.2, one round: 1.175 / 1.152, 1.161 /
// 1.139, 1.166 / 1.144, 1.166 / 1.147; 0.1 with two rounds 1.158 / 1.134,
// 0.14 with three 1.159 / 1.137; 0.1, two rounds, the estimate's slack 0,
// 2, 4, 8 bits: 1.176 / 1.143, 1.169 / 1.136, 1.158 / 1.131, 1.157 / 1.130
// (4 kept for speed). With the rate control's course rule (stream_encoder
// .cc) 1.165 / 1.141; then away from zero too, its slack -4, -1, 2, 5, 8
// bits: 1.158 / 1.132, 1.155 / 1.126, 1.145 / 1.116, 1.142 / 1.110, 1.141
// / 1.109 (low-delay-cq 0.980 / 0.915 -> 0.950 / 0.878); three or four
// rounds no better. Then with the course rule at 0.9 of the budget: every
// candidate tried 1.128 / 1.095; only the kByteTries of the best estimated
// gains (a byte's worth for a step towards zero, the error removed for one
// away), 1, 2, 3: 1.150 / 1.123, 1.143 / 1.103, 1.127 / 1.092, encoding
// (codec_speed, low delay) 7.2, 6.5, 6.7 M channel-samples/s against 5.5
// for all (-O3; 8.8 to 9.8 without byte trimming).
constexpr double kByteTrimLambda = 0.1;
constexpr int kByteTrimRounds = 2;
constexpr double kByteTrimSlackBits = 4;
constexpr double kByteFillSlackBits = 8;
constexpr size_t kByteTries = 3;
// Only payloads of up to kByteTrimMaxBytes are trimmed: a try codes the
// payload again from its level on, so its cost grows with the payload,
// while what it can win stays one byte. At 16 kbit/s on a 30 Hz clip of 132
// channels (bandai-namco dance, codec_speed under callgrind, low-delay
// encode instructions per pass) 576 M with every payload, 493 M up to 12
// bytes, 302 M up to 8, 270 M up to 6; codec_rd --quick low-delay / P at
// 35 / 45 / 55 dB, 30 Hz: 1.069 / 1.127 / 1.125 with every payload, 1.069 /
// 1.128 / 1.126 up to 12 bytes, 1.065 / 1.131 / 1.131 up to 8, 1.068 /
// 1.139 / 1.140 up to 6 (native 1.092, 1.092, 1.095, 1.103 at 45 dB).
// Trying only the last 8 or 16 levels of every payload instead cost more
// rate: 1.149 and 1.141 at 45 dB.
constexpr size_t kByteTrimMaxBytes = 8;

// The level of a magnitude `a` in steps.
int64_t QuantizeMagnitude(double a, double dead_zone) {
  double level = std::floor(a + 0.5 - dead_zone);
  if (level < 0) level = 0;
  level = std::min(level, static_cast<double>(kMaxLevel));
  return static_cast<int64_t>(level);
}

int64_t Quantize(double u, double step, double dead_zone) {
  const int64_t k = QuantizeMagnitude(std::abs(u) / step, dead_zone);
  return u < 0 ? -k : k;
}

// A level with the integer coder; magnitudes of 2^30 and more escape to 40
// raw bits.
void EncodeLevel(RangeEncoder& enc, IntegerContext& ctx, int selector,
                 int64_t level) {
  const int32_t coded = static_cast<int32_t>(
      std::clamp<int64_t>(level, -kLevelEscape, kLevelEscape));
  EncodeInteger(enc, ctx, selector, coded);
  if (coded == kLevelEscape || coded == -kLevelEscape) {
    const uint64_t biased = static_cast<uint64_t>(level + kMaxLevel + 1);
    enc.EncodeBypass(static_cast<uint32_t>(biased >> 20), 20);
    enc.EncodeBypass(static_cast<uint32_t>(biased & 0xFFFFF), 20);
  }
}

void EncodeStep(RangeEncoder& enc, GroupModels& models, bool intra,
                int step_index, int* coded_step) {
  if (intra) {
    enc.EncodeBypass(static_cast<uint32_t>(step_index), 8);
  } else if (step_index == *coded_step) {
    enc.EncodeBit(models.step_changed, 0);
  } else {
    enc.EncodeBit(models.step_changed, 1);
    EncodeInteger(enc, models.step_delta, 0, step_index - *coded_step);
  }
  *coded_step = step_index;
}

}  // namespace

GroupEncoder::GroupEncoder(const StreamHeader& header, motion::JointGroup group,
                           std::shared_ptr<DstBasis> basis)
    : layout_(header.skeleton, group,
              TranslationUnitsPerDegree(header.skeleton),
              header.reference_pose),
      sample_rate_hz_(header.sample_rate_hz),
      mode_(header.mode),
      history_(layout_.size()),
      feedback_(layout_.size(), 0.0),
      last_original_(layout_.size(), 0.0),
      lossless_prev_(layout_.size(), FloatToOrdered(0.0f)),
      predictions_(layout_.size(), 0.0),
      targets_(layout_.size(), 0.0),
      unit_targets_(layout_.size(), 0.0),
      residuals_(layout_.size(), 0.0),
      levels_(layout_.size(), 0),
      joints_(layout_.joints.size()) {
  basis_ = basis ? std::move(basis) : std::make_shared<DstBasis>();
}

void GroupEncoder::EncodeFrame(const double* frame, bool intra, int step_index,
                               double* recon, std::string* payload) {
  CodeFrame(frame, intra, step_index, /*skip=*/false, recon, payload);
}

void GroupEncoder::SkipFrame(const double* frame, double* recon) {
  std::string empty;
  CodeFrame(frame, /*intra=*/false, coded_step_, /*skip=*/true, recon, &empty);
}

void GroupEncoder::EncodeTrialFrame(const double* frame, int step_index,
                                    double* recon, std::string* payload) {
  if (mode_ != CodecMode::kLowDelay) {  // no trials: TakeBack does nothing
    CodeFrame(frame, /*intra=*/false, step_index, /*skip=*/false, recon,
              payload);
    return;
  }
  before_trial_.owner = this;
  before_trial_.coded_step = coded_step_;
  before_trial_.history = history_;
  before_trial_.feedback = feedback_;
  before_trial_.joints = joints_;
  keep_journal_ = true;
  CodeFrame(frame, /*intra=*/false, step_index, /*skip=*/false, recon, payload);
  keep_journal_ = false;
}

void GroupEncoder::TakeBack() {
  if (before_trial_.owner != this) return;
  before_trial_.owner = nullptr;
  UndoModels(trial_journal_);
  coded_step_ = before_trial_.coded_step;
  history_.swap(before_trial_.history);
  feedback_.swap(before_trial_.feedback);
  joints_.swap(before_trial_.joints);
}

void GroupEncoder::CodeFrame(const double* frame, bool intra, int step_index,
                             bool skip, double* recon, std::string* payload) {
  if (!keep_journal_) before_trial_.owner = nullptr;  // a new frame
  trial_journal_.clear();
  payload->clear();
  if (layout_.size() == 0) return;
  if (mode_ == CodecMode::kLossless) {
    EncodeLossless(frame, intra, recon, payload);
    return;
  }
  skip = skip && !intra;
  step_index = std::clamp(step_index, 0, kMaxStepIndex);
  const int n = layout_.size();
  bool any = intra;
  for (int i = 0; i < n; ++i) {
    const int c = layout_.channels[i];
    const bool rot = layout_.rotation[i];
    const double step = layout_.Step(i, step_index);
    if (intra) {
      const double base = layout_.intra_base[i];
      const double x =
          rot ? motion::WrappedDifference(frame[c], base) : frame[c] - base;
      levels_[i] = Quantize(x, step, 0.0);
    } else {
      const double p = predictions_[i] = history_[i].Predict(rot);
      const double d =
          rot ? motion::WrappedDifference(frame[c], p) : frame[c] - p;
      targets_[i] = d + kFeedback * feedback_[i];
      if (layout_.joint_of[i] >= 0) continue;  // below, by joints
      levels_[i] = skip ? 0 : Quantize(targets_[i], step, kDeadZone);
      unit_targets_[i] = targets_[i] / step;
      any |= levels_[i] != 0;
    }
  }
  if (!intra) {
    const double step = StepForIndex(step_index);
    for (size_t j = 0; j < layout_.joints.size(); ++j) {
      const int i = layout_.joints[j];
      double z[3];
      ToComponents(joints_[j].Basis(), &targets_[i], z);
      for (int k = 0; k < 3; ++k) {
        levels_[i + k] = skip ? 0 : Quantize(z[k], step, kDeadZone);
        unit_targets_[i + k] = z[k] / step;
        any |= levels_[i + k] != 0;
      }
    }
  }
  if (intra) {
    models_.Reset();
    for (ChannelHistory& h : history_) h.Reset();
    for (JointBasis& b : joints_) b.Reset();
  }
  bytes_.clear();
  // The squared error, in squared steps, that level i at `m` adds to its
  // own (negative: removes).
  auto step_error = [&](int i, int64_t m) {
    const int64_t l = levels_[i];
    const double t = unit_targets_[i];
    return (t - m) * (t - m) - (t - l) * (t - l);
  };
  auto towards_zero = [&](int i) {
    return levels_[i] > 0 ? levels_[i] - 1 : levels_[i] + 1;
  };
  auto trim_error = [&](int i) { return step_error(i, towards_zero(i)); };
  // The level away from zero that the dead zone rounded level i down from,
  // if it did (else the level itself).
  auto fill_level = [&](int i) -> int64_t {
    const int64_t l = levels_[i];
    const double t = unit_targets_[i];
    if (std::abs(t) - static_cast<double>(LevelMagnitude(l)) <= 0.5) return l;
    return t > 0 ? l + 1 : l - 1;
  };
  // The bits level i at `m` would add, as the models estimate them now.
  auto extra_bits = [&](int i, int64_t m) {
    const int selector = ResidualSelector(
        history_[i].last_magnitude, i > 0 ? LevelMagnitude(levels_[i - 1]) : 0);
    const IntegerContext& ctx = ResidualContext(models_, layout_, i);
    return EstimateIntegerBits(ctx, selector, static_cast<int32_t>(m)) -
           EstimateIntegerBits(ctx, selector, static_cast<int32_t>(levels_[i]));
  };
  bool trim = false;
  int64_t level_sum = 0;
  if (any && !intra) {
    for (int i = 0; i < n; ++i) {
      level_sum += LevelMagnitude(levels_[i]);
      trim |= byte_trim_ &&
              ((levels_[i] != 0 && trim_error(i) < kByteTrimLambda * 8) ||
               fill_level(i) != levels_[i]);
    }
  }
  // A predicted frame of a level or two: is it worth its payload?
  bool trial = any && !intra && level_sum <= kSkipTrialLevels;
  // Trials undo what coding did to the models along journal_ (copying the
  // models a payload can change instead, for every skip trial, took a sixth
  // of low-delay encoding time at 16 kbit/s on the bundled clip).
  const int step_before = coded_step_;
  ModelJournal* journal = trial || trim || keep_journal_ ? &journal_ : nullptr;
  auto undo = [&] {
    UndoModels(journal_);
    coded_step_ = step_before;
  };
  if (any) CodeLevels(intra, step_index, &bytes_, journal, trim);
  trim = trim && bytes_.size() <= kByteTrimMaxBytes;
  for (int round = 0; trim && round < kByteTrimRounds; ++round) {
    // Bits as they are paid: whole bytes, and a length nibble if any.
    auto paid = [](size_t bytes) {
      return bytes == 0 ? 0.0 : 8.0 * static_cast<double>(bytes) + 4.0;
    };
    const size_t size_now = bytes_.size();
    const double limit =
        8.0 * (static_cast<double>(size_now) - 1) + kByteTrimSlackBits;
    // The levels worth a try, last first, with their estimated gains: a
    // level the dead zone rounded down, one step back up, if the models
    // estimate its bits fit the payload's bytes (the gain: the error it
    // removes); a step towards zero that costs little error, if the
    // models estimate that it takes the payload under its last byte (the
    // gain: a byte's worth less the error), or that drops the payload's
    // only level (exact: no try needed).
    candidates_.clear();
    const double bits_now = static_cast<double>(coded_bits_);
    for (int i = n - 1; i >= 0; --i) {
      if (const int64_t m = fill_level(i); m != levels_[i]) {
        if (bits_now + extra_bits(i, m) <=
            8.0 * static_cast<double>(size_now) + kByteFillSlackBits) {
          candidates_.push_back({i, m, -step_error(i, m)});
        }
        continue;
      }
      if (levels_[i] == 0 || trim_error(i) >= kByteTrimLambda * 8) continue;
      const int64_t m = towards_zero(i);
      if (m == 0 && level_sum == 1) {
        candidates_.push_back(
            {i, m, kByteTrimLambda * paid(size_now) - trim_error(i)});
      } else if (bits_now + extra_bits(i, m) <= limit) {
        candidates_.push_back({i, m, kByteTrimLambda * 8 - trim_error(i)});
      }
    }
    if (candidates_.empty()) break;
    // The kByteTries best by their estimated gains, tried last first.
    if (candidates_.size() > kByteTries) {
      std::nth_element(
          candidates_.begin(), candidates_.begin() + kByteTries,
          candidates_.end(),
          [](const ByteTry& a, const ByteTry& b) { return a.gain > b.gain; });
      candidates_.resize(kByteTries);
      std::sort(
          candidates_.begin(), candidates_.end(),
          [](const ByteTry& a, const ByteTry& b) { return a.index > b.index; });
    }
    // Each try codes the payload again from its level on, from the coder
    // and models as they were there (the models taken back along the
    // journal, the coded ones kept in coded_redo_ to go forward again).
    double best_gain = 0;
    int best = -1;
    uint64_t best_bits = coded_bits_;
    coded_redo_.clear();
    int64_t best_level = 0;
    for (const ByteTry& t : candidates_) {
      const int i = t.index;
      const int64_t m = t.level;
      const size_t mark = points_[i].journal;
      UndoModels(journal_, mark, &coded_redo_);
      const int64_t l = levels_[i];
      const bool vanishes = m == 0 && level_sum == 1;
      if (vanishes) {
        trial_bytes_.clear();
      } else {
        levels_[i] = m;
        CodeLevelsFrom(i, &trial_bytes_);
        levels_[i] = l;
        UndoModels(journal_, mark, &trial_redo_);
      }
      const double gain =
          kByteTrimLambda * (paid(size_now) - paid(trial_bytes_.size())) -
          step_error(i, m);
      if (gain > best_gain) {
        best_gain = gain;
        best = i;
        best_level = m;
        best_bytes_.swap(trial_bytes_);
        best_redo_.swap(trial_redo_);
        best_points_.swap(trial_points_);
        best_bits = coded_bits_;
      }
      trial_redo_.clear();
    }
    // The models stand where the first candidate's level was coded (the
    // last one tried). Forward to the coded payload or to the best try.
    const size_t low_mark = points_[candidates_.back().index].journal;
    if (best < 0) {
      RedoModels(coded_redo_, coded_redo_.size(), journal_);
      break;
    }
    level_sum += static_cast<int64_t>(LevelMagnitude(best_level)) -
                 static_cast<int64_t>(LevelMagnitude(levels_[best]));
    levels_[best] = best_level;
    any = level_sum > 0;
    if (!any) {
      undo();
      bytes_.clear();
      break;
    }
    RedoModels(coded_redo_, points_[best].journal - low_mark, journal_);
    RedoModels(best_redo_, best_redo_.size(), journal_);
    bytes_.swap(best_bytes_);
    coded_bits_ = best_bits;
    std::copy(best_points_.begin() + best, best_points_.begin() + n,
              points_.begin() + best);
  }
  trial = any && !intra && level_sum <= kSkipTrialLevels;
  if (trial) {
    // Distortion saved by coding, in squared steps, against the bits.
    LowDelayResiduals(layout_, joints_, levels_.data(), step_index, intra,
                      residuals_.data());
    double saved_d = 0;
    for (int i = 0; i < n; ++i) {
      if (residuals_[i] == 0) continue;
      const int c = layout_.channels[i];
      const bool rot = layout_.rotation[i];
      const double step = layout_.Step(i, step_index);
      const double d =
          (rot ? motion::WrappedDifference(frame[c], predictions_[i])
               : frame[c] - predictions_[i]) /
          step;
      const double e = residuals_[i] / step - d;
      saved_d += d * d - e * e;
    }
    const double bits = 8.0 * bytes_.size() + 4.0;
    if (saved_d < kSkipLambda * bits) {
      undo();
      std::fill(levels_.begin(), levels_.end(), 0);
      any = false;
      bytes_.clear();
    }
  }
  // Nothing of this frame's tries is kept (but for EncodeTrialFrame's
  // TakeBack): the entries point into models_, which a copy of this encoder
  // does not share.
  if (keep_journal_) trial_journal_.swap(journal_);
  journal_.clear();
  coded_redo_.clear();
  best_redo_.clear();
  payload->assign(bytes_.begin(), bytes_.end());
  LowDelayResiduals(layout_, joints_, levels_.data(), any ? coded_step_ : 0,
                    intra, residuals_.data());
  for (int i = 0; i < n; ++i) {
    const int c = layout_.channels[i];
    const bool rot = layout_.rotation[i];
    const double base = intra ? layout_.intra_base[i] : predictions_[i];
    double r = base + residuals_[i];
    if (rot) r = motion::WrapAngle(r);
    recon[c] = r;
    feedback_[i] = rot ? motion::WrappedDifference(r, frame[c]) : r - frame[c];
    history_[i].Commit(r, rot);
    history_[i].last_magnitude = LevelMagnitude(levels_[i]);
    history_[i].quiet = residuals_[i] == 0;
  }
  if (!intra) {
    for (size_t j = 0; j < layout_.joints.size(); ++j) {
      joints_[j].Add(&residuals_[layout_.joints[j]]);
    }
  }
}

void GroupEncoder::CodeLevels(bool intra, int step_index,
                              std::vector<uint8_t>* out, ModelJournal* journal,
                              bool points) {
  out->clear();
  RangeEncoder enc(out);
  enc.set_journal(journal);
  EncodeStep(enc, models_, intra, step_index, &coded_step_);
  if (points && points_.empty()) {
    // Sized on first use: block mode's trial copies of the encoder stay
    // light.
    points_.resize(layout_.size());
    trial_points_.resize(layout_.size());
    best_points_.resize(layout_.size());
  }
  CodeLevelsOn(enc, intra, 0, points ? &points_ : nullptr);
}

void GroupEncoder::CodeLevelsFrom(int first, std::vector<uint8_t>* out) {
  out->assign(bytes_.begin(), bytes_.begin() + points_[first].coder.written);
  RangeEncoder enc(out, points_[first].coder);
  enc.set_journal(&journal_);
  CodeLevelsOn(enc, /*intra=*/false, first, &trial_points_);
}

void GroupEncoder::CodeLevelsOn(RangeEncoder& enc, bool intra, int first,
                                std::vector<CodePoint>* points) {
  uint32_t previous = first > 0 ? LevelMagnitude(levels_[first - 1]) : 0;
  for (int i = first; i < layout_.size(); ++i) {
    if (points != nullptr) {
      (*points)[i] = {enc.snapshot(), journal_.size()};
    }
    IntegerContext& ctx = intra ? IntraContext(models_, layout_.rotation[i])
                                : ResidualContext(models_, layout_, i);
    const int selector =
        intra ? IntegerMagnitudeBucket(previous)
              : ResidualSelector(history_[i].last_magnitude, previous);
    EncodeLevel(enc, ctx, selector, levels_[i]);
    previous = LevelMagnitude(levels_[i]);
  }
  coded_bits_ = enc.BitsSoFar();
  enc.FinishAtLeastOneByte();
}

void GroupEncoder::EncodeLossless(const double* frame, bool intra,
                                  double* recon, std::string* payload) {
  const int n = layout_.size();
  if (intra) {
    models_.Reset();
    std::fill(lossless_prev_.begin(), lossless_prev_.end(),
              FloatToOrdered(0.0f));
    for (ChannelHistory& h : history_) h.Reset();
  }
  bytes_.clear();
  RangeEncoder enc(&bytes_);
  uint32_t previous = 0;
  bool any = intra;
  for (int i = 0; i < n; ++i) {
    const float v = static_cast<float>(frame[layout_.channels[i]]);
    const uint32_t o = FloatToOrdered(v);
    any |= o != lossless_prev_[i];
  }
  if (any) {
    for (int i = 0; i < n; ++i) {
      const int c = layout_.channels[i];
      const float v = static_cast<float>(frame[c]);
      const uint32_t o = FloatToOrdered(v);
      const int64_t delta =
          static_cast<int64_t>(o) - static_cast<int64_t>(lossless_prev_[i]);
      // Deltas of 2^30 or more escape to 33 raw bits.
      constexpr int64_t kEscape = int64_t{1} << 30;
      const int32_t coded =
          static_cast<int32_t>(std::clamp<int64_t>(delta, -kEscape, kEscape));
      EncodeWideInteger(enc, models_.lossless,
                        ResidualSelector(history_[i].last_magnitude, previous),
                        coded);
      if (coded == kEscape || coded == -kEscape) {
        enc.EncodeBypass(o, 32);
      }
      previous = IntegerMagnitude(coded);
      history_[i].last_magnitude = previous;
      lossless_prev_[i] = o;
      recon[c] = static_cast<double>(v);
    }
    // An intra frame of +0.0 values (the deltas' start) in a group of under
    // 8 channels codes under 8 zero bits: without the byte, no payload
    // (cmu_01_01's neck_head, whose lossless files failed to decode).
    enc.FinishAtLeastOneByte();
  } else {
    for (int i = 0; i < n; ++i) {
      recon[layout_.channels[i]] =
          static_cast<double>(OrderedToFloat(lossless_prev_[i]));
      history_[i].last_magnitude = 0;
    }
  }
  payload->assign(bytes_.begin(), bytes_.end());
}

void GroupEncoder::PrepareBlock(const motion::FrameMatrix& frames, bool intra) {
  const int n = layout_.size();
  const int f = static_cast<int>(frames.rows());
  const int span = BlockSpan(f, intra);
  const int m = BlockInteriorFrames(f, intra);
  // A new object: trial copies of this encoder share the previous one.
  auto prepared = std::make_shared<PreparedBlock>();
  prepared->intra = intra;
  prepared->m = m;
  prepared->origin.assign(n, 0.0);
  prepared->key_offset.assign(n, 0.0);
  prepared->interior.assign(size_t{1} * n * m, 0.0);
  prepared->ramp.assign(m, 0.0);
  prepared->ones.assign(m, 0.0);
  prepared->weight.resize(m);
  for (int k = 0; k < m; ++k) {
    prepared->weight[k] = 1.0 / CoefficientStepScale(k, m, sample_rate_hz_);
  }
  scratch_.resize(m);
  if (m > 0) {
    for (int t = 0; t < m; ++t) scratch_[t] = (t + 1.0) / span;
    ForwardDstI(scratch_.data(), prepared->ramp.data(), m, basis_.get());
    std::fill(scratch_.begin(), scratch_.end(), 1.0);
    ForwardDstI(scratch_.data(), prepared->ones.data(), m, basis_.get());
  }
  for (int i = 0; i < n; ++i) {
    const int c = layout_.channels[i];
    const bool rot = layout_.rotation[i];
    // The input unwrapped into a continuous curve starting near the origin
    // (the anchor of an inter block; the wrapped first value of an intra
    // block, which its quantized anchor is within half a step of).
    double origin, previous_x, previous_y;
    if (intra) {
      origin = rot ? motion::WrapAngle(frames(0, c)) : frames(0, c);
      previous_x = frames(0, c);
      previous_y = origin;
    } else {
      origin = history_[i].r1;
      previous_x = last_original_[i];
      previous_y = rot ? origin + motion::WrappedDifference(previous_x, origin)
                       : previous_x;
    }
    prepared->origin[i] = origin;
    // Interior frame t sits at block position t + 1 (intra) or t (inter).
    const int first = intra ? 1 : 0;
    for (int t = first; t < f; ++t) {
      const double y = previous_y + (rot ? motion::WrappedDifference(
                                               frames(t, c), previous_x)
                                         : frames(t, c) - previous_x);
      previous_x = frames(t, c);
      previous_y = y;
      if (t - first < m) scratch_[t - first] = y - origin;
    }
    prepared->key_offset[i] = previous_y - origin;
    if (m > 0) {
      ForwardDstI(scratch_.data(),
                  prepared->interior.data() + size_t{1} * i * m, m,
                  basis_.get());
    }
    last_original_[i] = frames(f - 1, c);
  }
  prepared_ = std::move(prepared);
  if (intra) {
    // The restart is the block's whatever its quantizer: done once here
    // rather than on every trial copy (8 % of block encoding at 16 kbit/s).
    models_.Reset();
    for (ChannelHistory& h : history_) h.Reset();
    intra_reset_ = true;
  }
}

void GroupEncoder::EncodeBlock(const motion::FrameMatrix& frames, bool intra,
                               int step_index, motion::FrameMatrix* recon,
                               std::string* payload) {
  payload->clear();
  coded_.pending = false;
  const int n = layout_.size();
  const int f = static_cast<int>(frames.rows());
  if (n == 0 || f == 0) return;
  step_index = std::clamp(step_index, 0, kMaxStepIndex);
  if (intra && !intra_reset_) {
    models_.Reset();
    for (ChannelHistory& h : history_) h.Reset();
  }
  const int m = BlockInteriorFrames(f, intra);
  using Coded = CodedChannel;
  std::vector<Coded>& coded = coded_.channels;
  coded.assign(n, Coded());
  if (!(prepared_ && prepared_->intra == intra && prepared_->m == m)) {
    PrepareBlock(frames, intra);
  }
  intra_reset_ = false;
  const PreparedBlock& prepared = *prepared_;
  bool any = intra;
  // Keys first (a joint's interior is coded in the basis its keys give),
  // then the interiors: u(k) = DST(interior - origin)(k) + shift DST(1)(k)
  // - (key - anchor) DST(ramp)(k), by linearity the DST of the residual
  // from the line anchor -> key.
  shift_.assign(n, 0.0);
  key_offset_.assign(n, 0.0);
  keys_.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    const double step = layout_.Step(i, step_index);
    Coded& out = coded[i];
    out.coefficients.assign(m, 0);
    if (intra) {
      // The anchor's offset from the origin the block was prepared against.
      // (A rotation's anchor is base + anchor * step up to a multiple of
      // 360, which the unwrapped interior and the wrapped output ignore.)
      const double base = layout_.intra_base[i];
      if (layout_.rotation[i]) {
        const double d = motion::WrappedDifference(prepared.origin[i], base);
        out.anchor = Quantize(d, step, 0.0);
        shift_[i] = d - out.anchor * step;
      } else {  // version 9's arithmetic: the same bytes without a reference
        out.anchor = Quantize(prepared.origin[i] - base, step, 0.0);
        shift_[i] = prepared.origin[i] - (base + out.anchor * step);
      }
      if (f == 1) continue;
    }
    out.key = Quantize(prepared.key_offset[i] + shift_[i], step * kKeyStepScale,
                       kBlockDeadZone);
    keys_[i] = out.key;
    key_offset_[i] = out.key * step * kKeyStepScale;
    any |= out.key != 0;
  }
  trim_.resize(m);
  interior_.resize(size_t{3} * m);
  // Quantizes one interior u[0..m) at the channel step `step` into `out`:
  // levels of |u| / (step CoefficientStepScale(k)), then trailing levels of
  // +-1 dropped while the weighted squared error they remove (2|u| - 1
  // squared steps) is worth less than the bits they and the zeros before
  // them cost (about 3 + 1 per zero).
  auto quantize_interior = [&](const double* u, double step, Coded& out) {
    const double inverse_step = 1.0 / step;
    for (int k = 0; k < m; ++k) {
      const double a = std::abs(u[k]) * (prepared.weight[k] * inverse_step);
      const int64_t level = QuantizeMagnitude(a, kDeadZone);
      out.coefficients[k] = u[k] < 0 ? -level : level;
      trim_[k] = a;
      if (level != 0) out.last = k + 1;
    }
    while (out.last > 0 && std::abs(out.coefficients[out.last - 1]) == 1) {
      int previous = out.last - 1;
      while (previous > 0 && out.coefficients[previous - 1] == 0) --previous;
      const double bits = 3.0 + (out.last - 1 - previous);
      if (2 * trim_[out.last - 1] - 1 >= kTrimLambda * bits) break;
      out.coefficients[out.last - 1] = 0;
      out.last = previous;
    }
    any |= out.last != 0;
  };
  auto channel_interior = [&](int i, double* u) {
    const double* interior = prepared.interior.data() + size_t{1} * i * m;
    for (int k = 0; k < m; ++k) {
      u[k] = interior[k] + shift_[i] * prepared.ones[k] -
             key_offset_[i] * prepared.ramp[k];
    }
  };
  if (m > 0) {
    for (int i = 0; i < n; ++i) {
      if (layout_.joint_of[i] >= 0) continue;
      channel_interior(i, interior_.data());
      quantize_interior(interior_.data(), layout_.Step(i, step_index),
                        coded[i]);
    }
    const double step = StepForIndex(step_index);
    for (size_t j = 0; j < layout_.joints.size(); ++j) {
      const int i = layout_.joints[j];
      for (int r = 0; r < 3; ++r) {
        channel_interior(i + r, interior_.data() + size_t{1} * r * m);
      }
      const std::array<double, 9> v =
          JointKeyBasis(layout_, static_cast<int>(j), keys_.data(), step_index);
      component_.resize(m);
      for (int c = 0; c < 3; ++c) {
        for (int k = 0; k < m; ++k) {
          component_[k] = v[c] * interior_[k] + v[3 + c] * interior_[m + k] +
                          v[6 + c] * interior_[2 * m + k];
        }
        quantize_interior(component_.data(), step, coded[i + c]);
      }
    }
  }
  prepared_.reset();

  bytes_.clear();
  if (any) {
    RangeEncoder enc(&bytes_);
    EncodeStep(enc, models_, intra, step_index, &coded_step_);
    uint32_t previous_last = 0, previous_anchor = 0;
    for (int i = 0; i < n; ++i) {
      const Coded& out = coded[i];
      if (intra) {
        EncodeLevel(enc, IntraContext(models_, layout_.rotation[i]),
                    IntegerMagnitudeBucket(previous_anchor), out.anchor);
        previous_anchor = LevelMagnitude(out.anchor);
        if (f == 1) continue;
      }
      EncodeLevel(enc, KeyContext(models_, layout_.rotation[i]),
                  IntegerMagnitudeBucket(history_[i].last_magnitude), out.key);
      EncodeInteger(
          enc, LastContext(models_, layout_.rotation[i]),
          CoefficientSelector(previous_last, history_[i].previous_last),
          out.last);
      previous_last = static_cast<uint32_t>(out.last);
      uint32_t previous = LevelMagnitude(out.key);
      for (int k = 0; k < out.last; ++k) {
        EncodeLevel(
            enc, models_.coefficients[CoefficientContext(k)],
            CoefficientSelector(previous, history_[i].PreviousCoefficient(k)),
            out.coefficients[k]);
        previous = LevelMagnitude(out.coefficients[k]);
      }
    }
    enc.FinishAtLeastOneByte();
  }
  payload->assign(bytes_.begin(), bytes_.end());
  coded_.pending = true;
  coded_.intra = intra;
  coded_.any = any;
  coded_.frames = f;
  coded_.m = m;
  // A size-only trial: FinishBlock, if it wins.
  if (recon != nullptr) FinishBlock(recon);
}

void GroupEncoder::AssignForBlockTrial(const GroupEncoder& from) {
  assert(layout_.channels == from.layout_.channels);
  GroupModels& m = models_;
  const GroupModels& f = from.models_;
  m.intra = f.intra;
  m.step_delta = f.step_delta;
  m.last = f.last;
  m.key = f.key;
  m.position_intra = f.position_intra;
  m.position_key = f.position_key;
  m.position_last = f.position_last;
  m.coefficients = f.coefficients;
  m.step_changed = f.step_changed;
  coded_step_ = from.coded_step_;
  history_ = from.history_;
  last_original_ = from.last_original_;
  prepared_ = from.prepared_;
  intra_reset_ = from.intra_reset_;
  coded_.pending = false;
}

void GroupEncoder::FinishBlock(motion::FrameMatrix* recon) {
  if (!coded_.pending) return;
  coded_.pending = false;
  const int n = layout_.size();
  const bool intra = coded_.intra, any = coded_.any;
  const int f = coded_.frames, m = coded_.m;
  const std::vector<CodedChannel>& coded = coded_.channels;
  // The dequantized interior of every channel (a joint's back from its
  // components).
  dequantized_.assign(size_t{1} * n * m, 0.0);
  for (int i = 0; i < n; ++i) {
    const double step = layout_.Step(i, any ? coded_step_ : 0);
    for (int k = 0; k < coded[i].last; ++k) {
      dequantized_[size_t{1} * i * m + k] =
          coded[i].coefficients[k] * step *
          CoefficientStepScale(k, m, sample_rate_hz_);
    }
  }
  JointInteriorsToChannels(layout_, keys_.data(), any ? coded_step_ : 0, m,
                           dequantized_.data());
  for (int i = 0; i < n; ++i) {
    const int c = layout_.channels[i];
    const bool rot = layout_.rotation[i];
    const double step = layout_.Step(i, any ? coded_step_ : 0);
    const CodedChannel& out = coded[i];
    const double anchor =
        intra ? layout_.intra_base[i] + out.anchor * step : history_[i].r1;
    const double key = anchor + out.key * step * kKeyStepScale;
    const double* coefficients = dequantized_.data() + size_t{1} * i * m;
    ReconstructBlockChannel(anchor, key, intra, f, coefficients, m, rot,
                            basis_.get(), &scratch_, recon->data() + c,
                            static_cast<int>(recon->cols()));
    history_[i].r1 = (*recon)(f - 1, c);
    history_[i].frames = 1;
    history_[i].last_magnitude = LevelMagnitude(out.key);
    history_[i].previous_last = static_cast<uint32_t>(out.last);
    history_[i].previous_block.assign(m, 0);
    for (int k = 0; k < out.last; ++k) {
      history_[i].previous_block[k] = LevelMagnitude(out.coefficients[k]);
    }
  }
  // Copies of this encoder (the next block's trials) need not carry them.
  coded_.channels.clear();
}

}  // namespace mocast::codec
