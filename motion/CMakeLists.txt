add_library(mocast_motion
  angle.cc
  bvh.cc
  clip.cc
  group_mapping.cc
  joint_group.cc
  kinematics.cc
  resample.cc
  skeleton.cc
  synthetic.cc
  thesis_skeleton.cc
)
target_include_directories(mocast_motion PUBLIC ${MOCAST_SOURCE_ROOT})
target_link_libraries(mocast_motion PUBLIC
  Eigen3::Eigen absl::status absl::statusor absl::strings absl::span)
# Linked into the shared libmocast_decoder (codec/CMakeLists.txt).
set_target_properties(mocast_motion PROPERTIES POSITION_INDEPENDENT_CODE ON)
