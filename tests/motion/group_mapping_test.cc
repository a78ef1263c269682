#include "motion/group_mapping.h"

#include <map>

#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/thesis_skeleton.h"

namespace mocast::motion {
namespace {

using ::testing::HasSubstr;

// A layout as "name<parent:G ..." with G one of T (root_torso), H
// (neck_head), LA, LH, RA, RH, LL, RL: the expected group of every joint,
// written by hand from the anatomy, not from the implementation.
struct Layout {
  const char* name;
  const char* joints;
};

const Layout kLayouts[] = {
    {"CMU MotionBuilder (cmu_*)",
     "Hips<:T LHipJoint<Hips:LL LeftUpLeg<LHipJoint:LL LeftLeg<LeftUpLeg:LL "
     "LeftFoot<LeftLeg:LL LeftToeBase<LeftFoot:LL RHipJoint<Hips:RL "
     "RightUpLeg<RHipJoint:RL RightLeg<RightUpLeg:RL RightFoot<RightLeg:RL "
     "RightToeBase<RightFoot:RL LowerBack<Hips:T Spine<LowerBack:T "
     "Spine1<Spine:T Neck<Spine1:H Neck1<Neck:H Head<Neck1:H "
     "LeftShoulder<Spine1:LA LeftArm<LeftShoulder:LA LeftForeArm<LeftArm:LA "
     "LeftHand<LeftForeArm:LA LeftFingerBase<LeftHand:LH "
     "LFingers<LeftFingerBase:LH LThumb<LeftHand:LH RightShoulder<Spine1:RA "
     "RightArm<RightShoulder:RA RightForeArm<RightArm:RA "
     "RightHand<RightForeArm:RA RightFingerBase<RightHand:RH "
     "RFingers<RightFingerBase:RH RThumb<RightHand:RH"},
    {"CMU 3dsMax (cmu-max_*)",
     "Hips<:T LHipJoint<Hips:LL LeftHip<LHipJoint:LL LeftKnee<LeftHip:LL "
     "LeftAnkle<LeftKnee:LL LeftToe<LeftAnkle:LL RHipJoint<Hips:RL "
     "RightHip<RHipJoint:RL RightKnee<RightHip:RL RightAnkle<RightKnee:RL "
     "RightToe<RightAnkle:RL lowerback<Hips:T Chest<lowerback:T "
     "Chest2<Chest:T lowerneck<Chest2:H Neck<lowerneck:H Head<Neck:H "
     "LeftCollar<Chest2:LA LeftShoulder<LeftCollar:LA "
     "LeftElbow<LeftShoulder:LA LeftWrist<LeftElbow:LA lhand<LeftWrist:LH "
     "LFingers<lhand:LH LThumb<LeftWrist:LH RightCollar<Chest2:RA "
     "RightShoulder<RightCollar:RA RightElbow<RightShoulder:RA "
     "RightWrist<RightElbow:RA rhand<RightWrist:RH RFingers<rhand:RH "
     "RThumb<RightWrist:RH"},
    {"CMU Daz (cmu-daz_*)",
     "hip<:T abdomen<hip:T chest<abdomen:T neck<chest:H head<neck:H "
     "leftEye<head:H rightEye<head:H rCollar<chest:RA rShldr<rCollar:RA "
     "rForeArm<rShldr:RA rHand<rForeArm:RA rThumb1<rHand:RH "
     "rThumb2<rThumb1:RH rIndex1<rHand:RH rIndex2<rIndex1:RH rMid1<rHand:RH "
     "rMid2<rMid1:RH rRing1<rHand:RH rRing2<rRing1:RH rPinky1<rHand:RH "
     "rPinky2<rPinky1:RH lCollar<chest:LA lShldr<lCollar:LA "
     "lForeArm<lShldr:LA lHand<lForeArm:LA lThumb1<lHand:LH "
     "lThumb2<lThumb1:LH lIndex1<lHand:LH lIndex2<lIndex1:LH lMid1<lHand:LH "
     "lMid2<lMid1:LH lRing1<lHand:LH lRing2<lRing1:LH lPinky1<lHand:LH "
     "lPinky2<lPinky1:LH rButtock<hip:RL rThigh<rButtock:RL "
     "rShin<rThigh:RL rFoot<rShin:RL lButtock<hip:LL lThigh<lButtock:LL "
     "lShin<lThigh:LL lFoot<lShin:LL"},
    {"Character Creator (CC_Base_*)",
     "CC_Base_Hip<:T CC_Base_Pelvis<CC_Base_Hip:T "
     "CC_Base_L_Thigh<CC_Base_Pelvis:LL CC_Base_L_Calf<CC_Base_L_Thigh:LL "
     "CC_Base_L_Foot<CC_Base_L_Calf:LL "
     "CC_Base_L_ToeBaseShareBone<CC_Base_L_Foot:LL "
     "CC_Base_L_ToeBase<CC_Base_L_Foot:LL "
     "CC_Base_L_PinkyToe1<CC_Base_L_ToeBase:LL "
     "CC_Base_L_RingToe1<CC_Base_L_ToeBase:LL "
     "CC_Base_L_MidToe1<CC_Base_L_ToeBase:LL "
     "CC_Base_L_IndexToe1<CC_Base_L_ToeBase:LL "
     "CC_Base_L_BigToe1<CC_Base_L_ToeBase:LL "
     "CC_Base_L_CalfTwist01<CC_Base_L_Calf:LL "
     "CC_Base_L_CalfTwist02<CC_Base_L_CalfTwist01:LL "
     "CC_Base_L_KneeShareBone<CC_Base_L_Calf:LL "
     "CC_Base_L_ThighTwist01<CC_Base_L_Thigh:LL "
     "CC_Base_L_ThighTwist02<CC_Base_L_ThighTwist01:LL "
     "CC_Base_R_Thigh<CC_Base_Pelvis:RL "
     "CC_Base_R_ThighTwist01<CC_Base_R_Thigh:RL "
     "CC_Base_R_ThighTwist02<CC_Base_R_ThighTwist01:RL "
     "CC_Base_R_Calf<CC_Base_R_Thigh:RL CC_Base_R_Foot<CC_Base_R_Calf:RL "
     "CC_Base_R_ToeBase<CC_Base_R_Foot:RL "
     "CC_Base_R_PinkyToe1<CC_Base_R_ToeBase:RL "
     "CC_Base_R_BigToe1<CC_Base_R_ToeBase:RL "
     "CC_Base_R_IndexToe1<CC_Base_R_ToeBase:RL "
     "CC_Base_R_MidToe1<CC_Base_R_ToeBase:RL "
     "CC_Base_R_RingToe1<CC_Base_R_ToeBase:RL "
     "CC_Base_R_ToeBaseShareBone<CC_Base_R_Foot:RL "
     "CC_Base_R_KneeShareBone<CC_Base_R_Calf:RL "
     "CC_Base_R_CalfTwist01<CC_Base_R_Calf:RL "
     "CC_Base_R_CalfTwist02<CC_Base_R_CalfTwist01:RL "
     "CC_Base_Waist<CC_Base_Hip:T CC_Base_Spine01<CC_Base_Waist:T "
     "CC_Base_Spine02<CC_Base_Spine01:T "
     "CC_Base_NeckTwist01<CC_Base_Spine02:H "
     "CC_Base_NeckTwist02<CC_Base_NeckTwist01:H "
     "CC_Base_Head<CC_Base_NeckTwist02:H "
     "CC_Base_FacialBone<CC_Base_Head:H "
     "CC_Base_JawRoot<CC_Base_FacialBone:H "
     "CC_Base_Tongue01<CC_Base_JawRoot:H "
     "CC_Base_Tongue02<CC_Base_Tongue01:H "
     "CC_Base_Tongue03<CC_Base_Tongue02:H "
     "CC_Base_Teeth02<CC_Base_JawRoot:H CC_Base_R_Eye<CC_Base_FacialBone:H "
     "CC_Base_L_Eye<CC_Base_FacialBone:H "
     "CC_Base_UpperJaw<CC_Base_FacialBone:H "
     "CC_Base_Teeth01<CC_Base_UpperJaw:H "
     "CC_Base_L_Clavicle<CC_Base_Spine02:LA "
     "CC_Base_L_Upperarm<CC_Base_L_Clavicle:LA "
     "CC_Base_L_Forearm<CC_Base_L_Upperarm:LA "
     "CC_Base_L_ForearmTwist01<CC_Base_L_Forearm:LA "
     "CC_Base_L_ForearmTwist02<CC_Base_L_ForearmTwist01:LA "
     "CC_Base_L_ElbowShareBone<CC_Base_L_Forearm:LA "
     "CC_Base_L_Hand<CC_Base_L_Forearm:LA CC_Base_L_Mid1<CC_Base_L_Hand:LH "
     "CC_Base_L_Mid2<CC_Base_L_Mid1:LH CC_Base_L_Mid3<CC_Base_L_Mid2:LH "
     "CC_Base_L_Index1<CC_Base_L_Hand:LH "
     "CC_Base_L_Index2<CC_Base_L_Index1:LH "
     "CC_Base_L_Index3<CC_Base_L_Index2:LH "
     "CC_Base_L_Ring1<CC_Base_L_Hand:LH CC_Base_L_Ring2<CC_Base_L_Ring1:LH "
     "CC_Base_L_Ring3<CC_Base_L_Ring2:LH "
     "CC_Base_L_Pinky1<CC_Base_L_Hand:LH "
     "CC_Base_L_Pinky2<CC_Base_L_Pinky1:LH "
     "CC_Base_L_Pinky3<CC_Base_L_Pinky2:LH "
     "CC_Base_L_Thumb1<CC_Base_L_Hand:LH "
     "CC_Base_L_Thumb2<CC_Base_L_Thumb1:LH "
     "CC_Base_L_Thumb3<CC_Base_L_Thumb2:LH "
     "CC_Base_L_UpperarmTwist01<CC_Base_L_Upperarm:LA "
     "CC_Base_L_UpperarmTwist02<CC_Base_L_UpperarmTwist01:LA "
     "CC_Base_R_Clavicle<CC_Base_Spine02:RA "
     "CC_Base_R_Upperarm<CC_Base_R_Clavicle:RA "
     "CC_Base_R_UpperarmTwist01<CC_Base_R_Upperarm:RA "
     "CC_Base_R_UpperarmTwist02<CC_Base_R_UpperarmTwist01:RA "
     "CC_Base_R_Forearm<CC_Base_R_Upperarm:RA "
     "CC_Base_R_ForearmTwist01<CC_Base_R_Forearm:RA "
     "CC_Base_R_ForearmTwist02<CC_Base_R_ForearmTwist01:RA "
     "CC_Base_R_ElbowShareBone<CC_Base_R_Forearm:RA "
     "CC_Base_R_Hand<CC_Base_R_Forearm:RA CC_Base_R_Mid1<CC_Base_R_Hand:RH "
     "CC_Base_R_Mid2<CC_Base_R_Mid1:RH CC_Base_R_Mid3<CC_Base_R_Mid2:RH "
     "CC_Base_R_Ring1<CC_Base_R_Hand:RH CC_Base_R_Ring2<CC_Base_R_Ring1:RH "
     "CC_Base_R_Ring3<CC_Base_R_Ring2:RH "
     "CC_Base_R_Thumb1<CC_Base_R_Hand:RH "
     "CC_Base_R_Thumb2<CC_Base_R_Thumb1:RH "
     "CC_Base_R_Thumb3<CC_Base_R_Thumb2:RH "
     "CC_Base_R_Index1<CC_Base_R_Hand:RH "
     "CC_Base_R_Index2<CC_Base_R_Index1:RH "
     "CC_Base_R_Index3<CC_Base_R_Index2:RH "
     "CC_Base_R_Pinky1<CC_Base_R_Hand:RH "
     "CC_Base_R_Pinky2<CC_Base_R_Pinky1:RH "
     "CC_Base_R_Pinky3<CC_Base_R_Pinky2:RH "
     "CC_Base_R_RibsTwist<CC_Base_Spine02:T "
     "CC_Base_R_Breast<CC_Base_R_RibsTwist:T "
     "CC_Base_L_RibsTwist<CC_Base_Spine02:T "
     "CC_Base_L_Breast<CC_Base_L_RibsTwist:T"},
    {"Bandai Namco (joint_*)",
     "joint_Root<:T Hips<joint_Root:T Spine<Hips:T Chest<Spine:T "
     "Neck<Chest:H Head<Neck:H Shoulder_L<Chest:LA "
     "UpperArm_L<Shoulder_L:LA LowerArm_L<UpperArm_L:LA "
     "Hand_L<LowerArm_L:LA Shoulder_R<Chest:RA UpperArm_R<Shoulder_R:RA "
     "LowerArm_R<UpperArm_R:RA Hand_R<LowerArm_R:RA UpperLeg_L<Hips:LL "
     "LowerLeg_L<UpperLeg_L:LL Foot_L<LowerLeg_L:LL Toes_L<Foot_L:LL "
     "UpperLeg_R<Hips:RL LowerLeg_R<UpperLeg_R:RL Foot_R<LowerLeg_R:RL "
     "Toes_R<Foot_R:RL"},
    {"Mixamo (mixamorig:*)",
     "mixamorig:Hips<:T mixamorig:Spine<mixamorig:Hips:T "
     "mixamorig:Spine1<mixamorig:Spine:T mixamorig:Spine2<mixamorig:Spine1:T "
     "mixamorig:Neck<mixamorig:Spine2:H mixamorig:Head<mixamorig:Neck:H "
     "mixamorig:HeadTop_End<mixamorig:Head:H "
     "mixamorig:LeftShoulder<mixamorig:Spine2:LA "
     "mixamorig:LeftArm<mixamorig:LeftShoulder:LA "
     "mixamorig:LeftForeArm<mixamorig:LeftArm:LA "
     "mixamorig:LeftHand<mixamorig:LeftForeArm:LA "
     "mixamorig:LeftHandThumb1<mixamorig:LeftHand:LH "
     "mixamorig:LeftHandThumb2<mixamorig:LeftHandThumb1:LH "
     "mixamorig:LeftHandIndex1<mixamorig:LeftHand:LH "
     "mixamorig:LeftHandIndex2<mixamorig:LeftHandIndex1:LH "
     "mixamorig:LeftHandMiddle1<mixamorig:LeftHand:LH "
     "mixamorig:LeftHandRing1<mixamorig:LeftHand:LH "
     "mixamorig:LeftHandPinky1<mixamorig:LeftHand:LH "
     "mixamorig:RightShoulder<mixamorig:Spine2:RA "
     "mixamorig:RightArm<mixamorig:RightShoulder:RA "
     "mixamorig:RightForeArm<mixamorig:RightArm:RA "
     "mixamorig:RightHand<mixamorig:RightForeArm:RA "
     "mixamorig:RightHandThumb1<mixamorig:RightHand:RH "
     "mixamorig:RightHandIndex1<mixamorig:RightHand:RH "
     "mixamorig:RightHandMiddle1<mixamorig:RightHand:RH "
     "mixamorig:RightHandRing1<mixamorig:RightHand:RH "
     "mixamorig:RightHandPinky1<mixamorig:RightHand:RH "
     "mixamorig:LeftUpLeg<mixamorig:Hips:LL "
     "mixamorig:LeftLeg<mixamorig:LeftUpLeg:LL "
     "mixamorig:LeftFoot<mixamorig:LeftLeg:LL "
     "mixamorig:LeftToeBase<mixamorig:LeftFoot:LL "
     "mixamorig:LeftToe_End<mixamorig:LeftToeBase:LL "
     "mixamorig:RightUpLeg<mixamorig:Hips:RL "
     "mixamorig:RightLeg<mixamorig:RightUpLeg:RL "
     "mixamorig:RightFoot<mixamorig:RightLeg:RL "
     "mixamorig:RightToeBase<mixamorig:RightFoot:RL "
     "mixamorig:RightToe_End<mixamorig:RightToeBase:RL"},
};

JointGroup FromCode(absl::string_view code) {
  static const std::map<std::string, JointGroup> kCodes = {
      {"T", JointGroup::kRootTorso}, {"H", JointGroup::kNeckHead},
      {"LA", JointGroup::kLeftArm},  {"LH", JointGroup::kLeftHand},
      {"RA", JointGroup::kRightArm}, {"RH", JointGroup::kRightHand},
      {"LL", JointGroup::kLeftLeg},  {"RL", JointGroup::kRightLeg}};
  return kCodes.at(std::string(code));
}

TEST(GroupMappingTest, PlacesEveryJointOfEveryLayout) {
  for (const Layout& layout : kLayouts) {
    std::vector<Joint> joints;
    std::vector<JointGroup> expected;
    for (absl::string_view entry :
         absl::StrSplit(layout.joints, ' ', absl::SkipEmpty())) {
      const size_t lt = entry.find('<');
      const size_t colon = entry.rfind(':');
      Joint j;
      j.name = std::string(entry.substr(0, lt));
      const std::string parent(entry.substr(lt + 1, colon - lt - 1));
      for (size_t p = 0; p < joints.size(); ++p) {
        if (joints[p].name == parent) j.parent = static_cast<int>(p);
      }
      ASSERT_TRUE(parent.empty() || j.parent >= 0) << j.name;
      joints.push_back(j);
      expected.push_back(FromCode(entry.substr(colon + 1)));
    }
    const std::vector<JointGroup> got = InferJointGroups(joints);
    ASSERT_EQ(got.size(), expected.size());
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(JointGroupName(got[i]), JointGroupName(expected[i]))
          << layout.name << ": " << joints[i].name;
    }
  }
}

TEST(GroupMappingTest, ThesisSkeletonMatchesTable51) {
  const Skeleton& s = ThesisSkeleton();
  std::map<std::string, JointGroup> expected = {
      {"Root", JointGroup::kRootTorso},
      {"Torso", JointGroup::kRootTorso},
      {"Neck", JointGroup::kNeckHead},
      {"Head", JointGroup::kNeckHead},
      {"LeftShoulder", JointGroup::kLeftArm},
      {"LeftElbow", JointGroup::kLeftArm},
      {"LeftWrist", JointGroup::kLeftArm},
      {"RightWrist", JointGroup::kRightArm},
      {"LeftThumb1", JointGroup::kLeftHand},
      {"LeftLittle3", JointGroup::kLeftHand},
      {"RightMiddle2", JointGroup::kRightHand},
      {"LeftHip", JointGroup::kLeftLeg},
      {"LeftAnkle", JointGroup::kLeftLeg},
      {"RightKnee", JointGroup::kRightLeg}};
  for (const auto& [name, group] : expected) {
    std::optional<int> j = s.FindJoint(name);
    ASSERT_TRUE(j.has_value()) << name;
    EXPECT_EQ(s.joint_group(*j), group) << name;
  }
  // Table 5-1 joint counts: 2, 2, 3, 14, 3, 14, 3, 3.
  const int joints_per_group[kNumJointGroups] = {2, 2, 3, 14, 3, 14, 3, 3};
  for (JointGroup g : kAllJointGroups) {
    int count = 0;
    for (int j = 0; j < s.num_joints(); ++j) count += s.joint_group(j) == g;
    EXPECT_EQ(count, joints_per_group[static_cast<int>(g)])
        << JointGroupName(g);
  }
  EXPECT_EQ(s.group_channels(JointGroup::kLeftHand).size(), 14u);
  EXPECT_EQ(s.group_channels(JointGroup::kNeckHead).size(), 5u);
}

TEST(GroupMappingTest, UnmatchedJointTakesParentGroup) {
  std::vector<Joint> joints(3);
  joints[0].name = "Root";
  joints[1].name = "LeftUpperArm";
  joints[1].parent = 0;
  joints[2].name = "Gizmo7";
  joints[2].parent = 1;
  const std::vector<JointGroup> g = InferJointGroups(joints);
  EXPECT_EQ(g[2], JointGroup::kLeftArm);
}

TEST(GroupMappingTest, ExplicitMapOverrides) {
  absl::StatusOr<GroupMap> map = ParseGroupMap(
      "# comment\nLeftHip right_leg\n\n  Spine   neck_head  # trailing\r\n",
      "map.txt");
  ASSERT_TRUE(map.ok()) << map.status();
  ASSERT_EQ(map->size(), 2u);
  std::vector<Joint> joints(4);
  joints[0].name = "Hips";
  joints[1].name = "LeftHip";
  joints[1].parent = 0;
  joints[2].name = "LeftKnee";
  joints[2].parent = 1;
  joints[3].name = "Spine";
  joints[3].parent = 0;
  for (Joint& j : joints) j.channels = {ChannelType::kXRotation};
  absl::StatusOr<Skeleton> s = Skeleton::Create(joints);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->joint_group(1), JointGroup::kLeftLeg);
  absl::StatusOr<Skeleton> mapped = ApplyGroupMap(*s, *map);
  ASSERT_TRUE(mapped.ok()) << mapped.status();
  EXPECT_EQ(mapped->joint_group(1), JointGroup::kRightLeg);
  EXPECT_EQ(mapped->joint_group(2), JointGroup::kLeftLeg);  // by its own name
  EXPECT_EQ(mapped->joint_group(3), JointGroup::kNeckHead);
  EXPECT_EQ(mapped->group_channels(JointGroup::kRightLeg).size(), 1u);
}

TEST(GroupMappingTest, BadMapLinesAreErrors) {
  absl::StatusOr<GroupMap> map = ParseGroupMap("Hips\n", "m.txt");
  EXPECT_EQ(map.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(map.status().message(), HasSubstr("m.txt:1"));
  map = ParseGroupMap("Hips torso_root\n", "m.txt");
  EXPECT_THAT(map.status().message(), HasSubstr("unknown group 'torso_root'"));
  Joint hips;
  hips.name = "Hips";
  absl::StatusOr<Skeleton> s = Skeleton::Create({hips});
  ASSERT_TRUE(s.ok());
  EXPECT_THAT(
      ApplyGroupMap(*s, {{"Nope", JointGroup::kLeftArm}}).status().message(),
      HasSubstr("'Nope'"));
  EXPECT_EQ(ReadGroupMapFile("/nonexistent/map.txt").status().code(),
            absl::StatusCode::kNotFound);
}

TEST(JointGroupTest, NamesRoundTrip) {
  for (JointGroup g : kAllJointGroups) {
    EXPECT_EQ(ParseJointGroup(JointGroupName(g)), g);
  }
  EXPECT_EQ(JointGroupName(JointGroup::kRightHand), "right_hand");
  EXPECT_EQ(ParseJointGroup("hands"), std::nullopt);
}

}  // namespace
}  // namespace mocast::motion
