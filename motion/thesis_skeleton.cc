#include "motion/thesis_skeleton.h"

#include <string>

namespace mocast::motion {

namespace {

using C = ChannelType;

// One DOF of Tables 5-2 / 5-3: min, max, mean, std dev for the
// conversational and the dance sequence (fingers: the gesture sequence, used
// for both). Where the OCR garbled a digit ("-31,4", "1.0-") the reading that
// agrees with the row's range is used.
struct DofRow {
  ChannelType type;
  DofStatistics conversational;
  DofStatistics dance;
};

struct JointRow {
  std::string name;
  std::string parent;  // empty for the root
  Eigen::Vector3d offset;
  std::vector<DofRow> dofs;
  std::optional<Eigen::Vector3d> end_site;
};

constexpr DofStatistics kZero = {0, 0, 0, 0};

DofRow Same(ChannelType type, DofStatistics s) { return {type, s, s}; }

std::vector<JointRow> Fingers(const char* side, double sign,
                              const std::vector<DofStatistics>& stats) {
  // Finger flexion is a rotation about the axis across the palm (Z here).
  const char* names[14] = {"Thumb1",  "Thumb2",  "Index1",  "Index2", "Index3",
                           "Middle1", "Middle2", "Middle3", "Ring1",  "Ring2",
                           "Ring3",   "Little1", "Little2", "Little3"};
  const Eigen::Vector3d base[5] = {{0.02, 0.0, 0.03},
                                   {0.09, 0.0, 0.025},
                                   {0.09, 0.0, 0.005},
                                   {0.085, 0.0, -0.015},
                                   {0.075, 0.0, -0.035}};
  std::vector<JointRow> rows;
  for (int i = 0; i < 14; ++i) {
    const int finger = i < 2 ? 0 : 1 + (i - 2) / 3;
    const bool first = i == 0 || (i >= 2 && (i - 2) % 3 == 0);
    const bool last = i == 1 || (i >= 2 && (i - 2) % 3 == 2);
    Eigen::Vector3d offset =
        first ? base[finger]
              : Eigen::Vector3d(finger == 0 ? 0.03 : 0.035, 0.0, 0.0);
    offset.x() *= sign;
    // The first joint of a finger hangs off the wrist, the others off the
    // previous joint of the same finger.
    const std::string parent =
        std::string(side) + (first ? "Wrist" : names[i - 1]);
    rows.push_back({std::string(side) + names[i],
                    parent,
                    offset,
                    {Same(C::kZRotation, stats[i])},
                    last ? std::optional<Eigen::Vector3d>(
                               Eigen::Vector3d(sign * 0.02, 0, 0))
                         : std::nullopt});
  }
  return rows;
}

struct Table {
  std::vector<Joint> joints;
  std::vector<DofStatistics> conversational;
  std::vector<DofStatistics> dance;
};

const Table& GetTable() {
  static const Table* table = [] {
    // Table 5-3, left and right hand, in finger joint order.
    const std::vector<DofStatistics> left_fingers = {
        {-0.0, 30.0, 11.7, 4.73},  {-0.1, 80.1, 31.1, 12.62},
        {-0.1, 74.9, 27.4, 16.74}, {-0.1, 74.9, 27.4, 16.74},
        {-0.1, 60.0, 21.9, 13.39}, {-0.0, 75.0, 27.6, 17.29},
        {-0.0, 75.0, 27.6, 17.29}, {-0.0, 60.0, 22.1, 13.83},
        {-0.1, 75.1, 24.5, 16.08}, {-0.1, 75.1, 24.5, 16.08},
        {-0.0, 60.1, 19.6, 12.86}, {-0.1, 75.1, 20.6, 15.87},
        {-0.1, 75.1, 20.6, 15.87}, {-0.1, 60.1, 16.5, 12.70}};
    const std::vector<DofStatistics> right_fingers = {
        {-0.0, 30.1, 11.7, 6.44},  {-0.0, 80.2, 31.3, 17.18},
        {-0.0, 75.1, 21.7, 20.26}, {-0.0, 75.1, 21.7, 20.26},
        {-0.0, 60.1, 17.4, 16.21}, {-0.1, 75.0, 26.3, 21.49},
        {-0.1, 75.0, 26.3, 21.49}, {-0.1, 60.0, 21.0, 17.19},
        {-0.1, 75.1, 29.6, 20.58}, {-0.1, 75.1, 29.6, 20.58},
        {-0.1, 60.0, 23.7, 16.46}, {-0.1, 75.2, 26.9, 22.49},
        {-0.1, 75.2, 26.9, 22.49}, {-0.1, 60.2, 21.5, 17.99}};

    std::vector<JointRow> rows = {
        {"Root",
         "",
         {0, 0, 0},
         {{C::kYRotation,
           {-71.4, 59.7, -0.1, 18.16},
           {-63.6, 51.5, -1.8, 14.75}},
          Same(C::kXRotation, kZero),
          Same(C::kZRotation, kZero),
          {C::kXPosition,
           {-0.100, 0.165, 0.016, 0.046},
           {-0.163, 0.247, 0.034, 0.088}},
          {C::kYPosition,
           {0.860, 1.068, 0.997, 0.010},
           {0.804, 1.037, 0.965, 0.026}},
          {C::kZPosition,
           {-0.118, 0.085, -0.011, 0.028},
           {-0.280, 0.060, -0.060, 0.049}}},
         std::nullopt},
        {"Torso",
         "Root",
         {0, 0.1, 0},
         {Same(C::kYRotation, kZero),
          {C::kXRotation, {-16.3, 31.9, 6.5, 6.05}, {-8.2, 30.0, 10.7, 5.26}},
          {C::kZRotation, {-29.6, 20.4, -1.7, 5.35}, {-26.8, 28.9, 1.1, 6.61}}},
         std::nullopt},
        {"Neck",
         "Torso",
         {0, 0.45, 0},
         {{C::kXRotation, {-24.1, 22.2, 0.5, 7.99}, {-29.1, 22.8, -6.1, 7.63}},
          {C::kZRotation, {-15.0, 15.0, 0.7, 4.97}, {-15.6, 15.4, 2.4, 6.58}}},
         std::nullopt},
        {"Head",
         "Neck",
         {0, 0.1, 0},
         {{C::kYRotation,
           {-76.3, 82.9, 9.5, 25.92},
           {-88.5, 89.2, -9.9, 30.56}},
          {C::kXRotation, {-24.1, 22.2, 0.5, 7.99}, {-31.4, 22.8, -6.1, 7.65}},
          {C::kZRotation, {-15.0, 15.0, 0.7, 4.97}, {-15.6, 15.4, 2.4, 6.58}}},
         Eigen::Vector3d(0, 0.15, 0)},
        {"LeftShoulder",
         "Torso",
         {0.18, 0.4, 0},
         {{C::kZRotation,
           {-82.8, 131.8, 29.5, 35.66},
           {-100.0, 100.9, -7.5, 30.10}},
          {C::kXRotation,
           {-110.3, -6.5, -27.0, 11.65},
           {-91.1, -3.9, -32.4, 11.77}},
          {C::kYRotation,
           {-167.9, 169.7, 29.0, 55.34},
           {-95.4, 85.0, 8.8, 30.63}}},
         std::nullopt},
        {"LeftElbow",
         "LeftShoulder",
         {0.28, 0, 0},
         {{C::kYRotation,
           {-153.0, -4.0, -66.7, 45.69},
           {-148.8, -4.3, -86.0, 22.42}},
          {C::kXRotation,
           {-91.0, 110.7, 0.5, 45.68},
           {-38.7, 90.4, 45.8, 22.83}}},
         std::nullopt},
        {"LeftWrist",
         "LeftElbow",
         {0.25, 0, 0},
         {Same(C::kZRotation, kZero), Same(C::kYRotation, kZero)},
         std::nullopt},
    };
    auto add_fingers = [&rows](const char* side, double sign,
                               const std::vector<DofStatistics>& stats) {
      std::vector<JointRow> fingers = Fingers(side, sign, stats);
      rows.insert(rows.end(), fingers.begin(), fingers.end());
    };
    add_fingers("Left", 1.0, left_fingers);
    std::vector<JointRow> right_arm = {
        {"RightShoulder",
         "Torso",
         {-0.18, 0.4, 0},
         {{C::kZRotation,
           {-113.6, 104.8, -8.1, 38.75},
           {-103.5, 104.5, 1.8, 29.79}},
          {C::kXRotation, {6.0, 137.0, 23.6, 18.83}, {3.3, 129.4, 32.9, 15.28}},
          {C::kYRotation,
           {-112.2, 132.9, -7.5, 39.55},
           {-90.3, 167.7, -4.7, 28.92}}},
         std::nullopt},
        {"RightElbow",
         "RightShoulder",
         {-0.28, 0, 0},
         {{C::kYRotation,
           {-156.2, -4.0, -77.1, 46.30},
           {-161.4, -4.3, -74.4, 29.41}},
          {C::kXRotation,
           {-90.3, 90.0, -15.3, 31.93},
           {-90.4, 89.8, -24.4, 33.60}}},
         std::nullopt},
        {"RightWrist",
         "RightElbow",
         {-0.25, 0, 0},
         {Same(C::kZRotation, kZero), Same(C::kYRotation, kZero)},
         std::nullopt},
    };
    rows.insert(rows.end(), right_arm.begin(), right_arm.end());
    add_fingers("Right", -1.0, right_fingers);
    std::vector<JointRow> legs = {
        {"LeftHip",
         "Root",
         {0.09, -0.05, 0},
         {{C::kXRotation, {-32.6, 7.2, -5.4, 3.57}, {-42.6, 2.7, -17.4, 7.90}},
          Same(C::kYRotation, kZero),
          {C::kZRotation, {-10.7, 7.6, -0.9, 3.18}, {-18.8, 12.0, -2.2, 5.95}}},
         std::nullopt},
        {"LeftKnee",
         "LeftHip",
         {0, -0.42, 0},
         {{C::kXRotation, {0.1, 68.0, 8.4, 5.69}, {-0.8, 80.4, 25.1, 13.92}}},
         std::nullopt},
        {"LeftAnkle",
         "LeftKnee",
         {0, -0.42, 0},
         {{C::kXRotation, {-30.0, 14.5, -2.9, 4.15}, {-30.0, 19.9, -7.7, 8.27}},
          {C::kZRotation, {-15.0, 15.0, 0.5, 10.40}, {-15.1, 15.8, 1.3, 9.80}}},
         Eigen::Vector3d(0, -0.05, 0.12)},
        {"RightHip",
         "Root",
         {-0.09, -0.05, 0},
         {{C::kXRotation, {-32.4, 4.8, -5.5, 3.41}, {-41.9, 4.0, -17.2, 7.82}},
          Same(C::kYRotation, kZero),
          {C::kZRotation, {-11.1, 6.6, -1.3, 3.22}, {-15.0, 12.1, -2.5, 5.88}}},
         std::nullopt},
        {"RightKnee",
         "RightHip",
         {0, -0.42, 0},
         {{C::kXRotation, {0.1, 68.0, 8.5, 5.71}, {-0.8, 80.5, 25.4, 13.91}}},
         std::nullopt},
        {"RightAnkle",
         "RightKnee",
         {0, -0.42, 0},
         {{C::kXRotation, {-30.0, 10.2, -3.0, 3.84}, {-30.0, 21.5, -8.1, 8.06}},
          {C::kZRotation, {-15.0, 15.0, 0.5, 10.40}, {-15.1, 15.8, 1.3, 9.80}}},
         Eigen::Vector3d(0, -0.05, 0.12)},
    };
    rows.insert(rows.end(), legs.begin(), legs.end());

    auto* t = new Table;
    for (size_t i = 0; i < rows.size(); ++i) {
      JointRow& row = rows[i];
      Joint joint;
      joint.name = row.name;
      joint.offset = row.offset;
      joint.end_site = row.end_site;
      for (size_t p = 0; p < t->joints.size(); ++p) {
        if (t->joints[p].name == row.parent) joint.parent = static_cast<int>(p);
      }
      for (const DofRow& dof : row.dofs) {
        joint.channels.push_back(dof.type);
        t->conversational.push_back(dof.conversational);
        t->dance.push_back(dof.dance);
      }
      t->joints.push_back(std::move(joint));
    }
    return t;
  }();
  return *table;
}

}  // namespace

const Skeleton& ThesisSkeleton() {
  static const Skeleton* skeleton =
      new Skeleton(Skeleton::Create(GetTable().joints).value());
  return *skeleton;
}

std::vector<DofStatistics> ThesisStatistics(MotionType type) {
  return type == MotionType::kConversational ? GetTable().conversational
                                             : GetTable().dance;
}

double ThesisAlpha(MotionType type) {
  return type == MotionType::kConversational ? 2.5e-4 : 0.015;
}

}  // namespace mocast::motion
