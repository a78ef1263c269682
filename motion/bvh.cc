#include "motion/bvh.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "motion/status_macros.h"

namespace mocast::motion {

namespace {

struct Line {
  int number = 0;  // 1-based
  std::vector<absl::string_view> tokens;
};

// Splits `text` into lines (LF, CRLF or a lone CR all end a line) of
// whitespace-separated tokens, dropping empty lines.
std::vector<Line> Tokenize(absl::string_view text) {
  std::vector<Line> lines;
  int number = 1;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find_first_of("\r\n", start);
    if (end == absl::string_view::npos) end = text.size();
    std::vector<absl::string_view> tokens =
        absl::StrSplit(text.substr(start, end - start),
                       absl::ByAnyChar(" \t\f\v"), absl::SkipEmpty());
    if (!tokens.empty()) lines.push_back({number, std::move(tokens)});
    if (end >= text.size()) break;
    // CRLF is one line end; a lone CR or LF is one too.
    start = end + 1;
    if (text[end] == '\r' && start < text.size() && text[start] == '\n') {
      ++start;
    }
    ++number;
  }
  return lines;
}

// Parses a finite double; std::from_chars does not take a leading '+'.
bool ParseDouble(absl::string_view token, double* value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end && std::isfinite(*value);
}

// The sample rate a frame time stands for. BVH files print 1 / rate with a
// few decimals ("0.0083333" for 120 Hz, "0.016667" for 60 Hz), and 1 / that
// is a little off the rate (120.0005 Hz): enough to move a frame across a
// second's boundary (frame 120 at 0.9999996 s) for whoever counts frames per
// second. So when an integer rate, printed with the token's decimals, gives
// the token back (|1 / rate - t| <= half a unit in its last decimal), that
// rate is the one meant, provided the decimals tell it from its neighbours
// (not "0.03", which 33 and 34 Hz both print); otherwise (29.97 Hz, or a
// frame time in exponent notation) 1 / t.
double SampleRateForFrameTime(absl::string_view token, double frame_time) {
  const double rate = 1.0 / frame_time;
  const size_t point = token.find('.');
  if (point == absl::string_view::npos ||
      token.find_first_not_of("+0123456789.") != absl::string_view::npos) {
    return rate;
  }
  const int decimals = static_cast<int>(token.size() - point - 1);
  const double rounded = std::round(rate);
  if (decimals == 0 || rounded < 1) return rate;
  const double half_unit = 0.5 * std::pow(10.0, -decimals);
  const bool distinct = 4 * half_unit < 1.0 / rounded - 1.0 / (rounded + 1);
  return distinct &&
                 std::abs(1.0 / rounded - frame_time) <= half_unit * (1 + 1e-9)
             ? rounded
             : rate;
}

class Parser {
 public:
  Parser(absl::string_view filename, std::vector<Line> lines)
      : filename_(filename), lines_(std::move(lines)) {}

  absl::StatusOr<Clip> Parse() {
    if (lines_.empty() ||
        !absl::EqualsIgnoreCase(lines_[0].tokens[0], "HIERARCHY")) {
      return Error(lines_.empty() ? 1 : lines_[0].number,
                   "missing HIERARCHY at the start of the file");
    }
    pos_ = 1;
    if (pos_ >= lines_.size() || lines_[pos_].tokens[0] != "ROOT") {
      return Error(LineNumber(), "expected ROOT after HIERARCHY");
    }
    RETURN_IF_ERROR(ParseJoint(-1));
    if (pos_ < lines_.size() && lines_[pos_].tokens[0] == "ROOT") {
      return Error(LineNumber(), "a second ROOT is not supported");
    }
    if (pos_ >= lines_.size() ||
        !absl::EqualsIgnoreCase(lines_[pos_].tokens[0], "MOTION")) {
      return Error(LineNumber(), "missing MOTION after the hierarchy");
    }
    const int motion_line = lines_[pos_].number;
    ++pos_;

    absl::StatusOr<Skeleton> skeleton = Skeleton::Create(std::move(joints_));
    if (!skeleton.ok()) {
      return Error(motion_line, absl::StrCat("invalid skeleton: ",
                                             skeleton.status().message()));
    }
    Clip clip;
    clip.skeleton = *std::move(skeleton);

    // "Frames: N"
    if (pos_ >= lines_.size() || lines_[pos_].tokens[0] != "Frames:" ||
        lines_[pos_].tokens.size() != 2) {
      return Error(LineNumber(), "expected 'Frames: N' after MOTION");
    }
    double frames_value = 0;
    if (!ParseDouble(lines_[pos_].tokens[1], &frames_value) ||
        frames_value < 0 || frames_value != std::floor(frames_value) ||
        frames_value > 1e8) {
      return Error(LineNumber(), absl::StrCat("bad frame count '",
                                              lines_[pos_].tokens[1], "'"));
    }
    const int64_t frames = static_cast<int64_t>(frames_value);
    ++pos_;

    // "Frame Time: t"
    if (pos_ >= lines_.size() || lines_[pos_].tokens.size() != 3 ||
        lines_[pos_].tokens[0] != "Frame" ||
        lines_[pos_].tokens[1] != "Time:") {
      return Error(LineNumber(), "expected 'Frame Time: SECONDS' after Frames");
    }
    double frame_time = 0;
    if (!ParseDouble(lines_[pos_].tokens[2], &frame_time) || frame_time <= 0) {
      return Error(LineNumber(),
                   absl::StrCat("frame time '", lines_[pos_].tokens[2],
                                "' is not a positive number"));
    }
    clip.sample_rate_hz =
        SampleRateForFrameTime(lines_[pos_].tokens[2], frame_time);
    ++pos_;

    const int64_t present = static_cast<int64_t>(lines_.size() - pos_);
    if (present != frames) {
      return Error(present > frames ? lines_[pos_ + frames].number
                                    : lines_.back().number,
                   absl::StrCat("'Frames: ", frames, "' but the file has ",
                                present, " motion lines"));
    }
    const int channels = clip.skeleton.num_channels();
    clip.frames.resize(frames, channels);
    for (int64_t f = 0; f < frames; ++f, ++pos_) {
      const Line& line = lines_[pos_];
      if (static_cast<int>(line.tokens.size()) != channels) {
        return Error(
            line.number,
            absl::StrCat("frame ", f, " has ", line.tokens.size(),
                         " values; the hierarchy has ", channels, " channels"));
      }
      for (int c = 0; c < channels; ++c) {
        double v = 0;
        if (!ParseDouble(line.tokens[c], &v)) {
          return Error(
              line.number,
              absl::StrCat("frame ", f, " value ", c + 1, " (",
                           clip.skeleton.ChannelLabel(c), ") '", line.tokens[c],
                           "' is not a finite number"));
        }
        clip.frames(f, c) = v;
      }
    }
    return clip;
  }

 private:
  absl::Status Error(int line, absl::string_view what) const {
    return absl::InvalidArgumentError(
        absl::StrCat(filename_, ":", line, ": ", what));
  }
  int LineNumber() const {
    if (pos_ < lines_.size()) return lines_[pos_].number;
    return lines_.empty() ? 1 : lines_.back().number;
  }
  bool At(absl::string_view keyword) const {
    return pos_ < lines_.size() && lines_[pos_].tokens[0] == keyword;
  }

  absl::Status ExpectBrace() {
    if (!At("{")) return Error(LineNumber(), "expected '{'");
    if (lines_[pos_].tokens.size() != 1) {
      return Error(LineNumber(), "unexpected text after '{'");
    }
    ++pos_;
    return absl::OkStatus();
  }

  absl::StatusOr<Eigen::Vector3d> ParseOffset() {
    if (!At("OFFSET")) return Error(LineNumber(), "expected OFFSET");
    const Line& line = lines_[pos_];
    if (line.tokens.size() != 4) {
      return Error(line.number, "OFFSET needs 3 values");
    }
    Eigen::Vector3d offset;
    for (int i = 0; i < 3; ++i) {
      if (!ParseDouble(line.tokens[i + 1], &offset[i])) {
        return Error(line.number,
                     absl::StrCat("OFFSET value '", line.tokens[i + 1],
                                  "' is not a finite number"));
      }
    }
    ++pos_;
    return offset;
  }

  // At "ROOT name" or "JOINT name": parses the joint and its subtree.
  absl::Status ParseJoint(int parent) {
    const Line& head = lines_[pos_];
    std::vector<absl::string_view> name_tokens(head.tokens.begin() + 1,
                                               head.tokens.end());
    bool brace_on_line = false;
    if (!name_tokens.empty() && name_tokens.back() == "{") {
      name_tokens.pop_back();
      brace_on_line = true;
    }
    if (name_tokens.empty()) {
      return Error(head.number, absl::StrCat(head.tokens[0], " has no name"));
    }
    if (++depth_ > kMaxJoints) {
      return Error(head.number, "hierarchy nested too deeply");
    }
    Joint joint;
    joint.name = absl::StrJoin(name_tokens, " ");
    joint.parent = parent;
    ++pos_;
    if (!brace_on_line) RETURN_IF_ERROR(ExpectBrace());
    ASSIGN_OR_RETURN(joint.offset, ParseOffset());
    if (At("CHANNELS")) {
      const Line& line = lines_[pos_];
      double count = 0;
      if (line.tokens.size() < 2 || !ParseDouble(line.tokens[1], &count) ||
          count != static_cast<double>(line.tokens.size() - 2)) {
        return Error(line.number,
                     "CHANNELS count does not match the channel names");
      }
      for (size_t i = 2; i < line.tokens.size(); ++i) {
        std::optional<ChannelType> type = ParseChannelType(line.tokens[i]);
        if (!type) {
          return Error(line.number,
                       absl::StrCat("unknown channel '", line.tokens[i], "'"));
        }
        joint.channels.push_back(*type);
      }
      ++pos_;
    }
    const int index = static_cast<int>(joints_.size());
    if (index >= kMaxJoints) {
      return Error(head.number,
                   absl::StrCat("more than ", kMaxJoints, " joints"));
    }
    joints_.push_back(std::move(joint));
    while (true) {
      if (pos_ >= lines_.size()) {
        return Error(LineNumber(), "unexpected end of file in the hierarchy");
      }
      const absl::string_view keyword = lines_[pos_].tokens[0];
      if (keyword == "}") {
        ++pos_;
        break;
      }
      if (keyword == "JOINT") {
        RETURN_IF_ERROR(ParseJoint(index));
      } else if (keyword == "End") {
        if (lines_[pos_].tokens.size() < 2 ||
            lines_[pos_].tokens[1] != "Site") {
          return Error(LineNumber(), "expected 'End Site'");
        }
        const bool brace = lines_[pos_].tokens.back() == "{";
        ++pos_;
        if (!brace) RETURN_IF_ERROR(ExpectBrace());
        ASSIGN_OR_RETURN(Eigen::Vector3d site, ParseOffset());
        joints_[index].end_site = site;
        if (!At("}")) return Error(LineNumber(), "expected '}' after End Site");
        ++pos_;
      } else {
        return Error(LineNumber(),
                     absl::StrCat("unexpected '", keyword, "' in joint '",
                                  joints_[index].name, "'"));
      }
    }
    --depth_;
    return absl::OkStatus();
  }

  absl::string_view filename_;
  std::vector<Line> lines_;
  size_t pos_ = 0;
  int depth_ = 0;
  std::vector<Joint> joints_;
};

void AppendDouble(double v, std::string* out) {
  char buffer[32];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), v);
  out->append(buffer, ptr);
}

void AppendJoint(const Skeleton& skeleton, int index, int depth,
                 std::string* out) {
  const Joint& joint = skeleton.joint(index);
  const std::string indent(2 * depth, ' ');
  absl::StrAppend(out, indent, joint.parent < 0 ? "ROOT " : "JOINT ",
                  joint.name, "\n", indent, "{\n", indent, "  OFFSET");
  for (int i = 0; i < 3; ++i) {
    out->push_back(' ');
    AppendDouble(joint.offset[i], out);
  }
  out->push_back('\n');
  if (!joint.channels.empty() || joint.parent < 0) {
    absl::StrAppend(out, indent, "  CHANNELS ", joint.channels.size());
    for (ChannelType type : joint.channels) {
      absl::StrAppend(out, " ", ChannelTypeName(type));
    }
    out->push_back('\n');
  }
  for (int child = index + 1; child < skeleton.num_joints(); ++child) {
    if (skeleton.joint(child).parent == index) {
      AppendJoint(skeleton, child, depth + 1, out);
    }
  }
  if (joint.end_site) {
    absl::StrAppend(out, indent, "  End Site\n", indent, "  {\n", indent,
                    "    OFFSET");
    for (int i = 0; i < 3; ++i) {
      out->push_back(' ');
      AppendDouble((*joint.end_site)[i], out);
    }
    absl::StrAppend(out, "\n", indent, "  }\n");
  }
  absl::StrAppend(out, indent, "}\n");
}

}  // namespace

absl::StatusOr<Clip> ParseBvh(absl::string_view text,
                              absl::string_view filename) {
  return Parser(filename, Tokenize(text)).Parse();
}

absl::StatusOr<Clip> ReadBvhFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat(path, ": read error"));
  return ParseBvh(buffer.str(), path);
}

std::string FormatBvh(const Clip& clip) {
  std::string out = "HIERARCHY\n";
  if (clip.skeleton.num_joints() > 0) AppendJoint(clip.skeleton, 0, 0, &out);
  absl::StrAppend(&out, "MOTION\nFrames: ", clip.num_frames(),
                  "\nFrame Time: ");
  AppendDouble(1.0 / clip.sample_rate_hz, &out);
  out.push_back('\n');
  out.reserve(out.size() + clip.frames.size() * 10);
  for (Eigen::Index f = 0; f < clip.frames.rows(); ++f) {
    for (Eigen::Index c = 0; c < clip.frames.cols(); ++c) {
      if (c > 0) out.push_back(' ');
      AppendDouble(clip.frames(f, c), &out);
    }
    out.push_back('\n');
  }
  return out;
}

absl::Status WriteBvhFile(const Clip& clip, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return absl::PermissionDeniedError(
        absl::StrCat(path, ": cannot open for writing"));
  }
  const std::string text = FormatBvh(clip);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) return absl::DataLossError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace mocast::motion
