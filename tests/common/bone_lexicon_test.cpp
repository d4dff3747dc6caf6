#include <embody/recognize/bone_lexicon.hpp>

#include <gtest/gtest.h>

namespace embody {
namespace {

struct Case {
  const char* name;
  BonePart part;
  NameSide side;
  BoneRole role = BoneRole::body;
};

TEST(BoneLexicon, PartsAndSidesAcrossToolChains) {
  const Case cases[] = {
      {"mixamorig:LeftUpLeg", BonePart::thigh, NameSide::left},
      {"mixamorig12:RightForeArm", BonePart::lower_arm, NameSide::right},
      {"mixamorig:LeftLeg", BonePart::leg, NameSide::left},
      {"mixamorig:LeftToeBase", BonePart::toes, NameSide::left},
      {"mixamorig:HeadTop_End", BonePart::head, NameSide::none, BoneRole::end},
      {"mixamorig:LeftHandIndex1", BonePart::index, NameSide::left},
      {"LHipJoint", BonePart::hip_bone, NameSide::left},
      {"LThumb", BonePart::thumb, NameSide::left},
      {"LeftFingerBase", BonePart::finger, NameSide::left},
      {"LowerBack", BonePart::spine, NameSide::none},
      {"Neck1", BonePart::neck, NameSide::none},
      {"DEF-upper_arm.L", BonePart::upper_arm, NameSide::left},
      {"ORG-thigh.R", BonePart::thigh, NameSide::right},
      {"J_Bip_C_Hips", BonePart::hips, NameSide::none},
      {"J_Bip_L_UpperArm", BonePart::upper_arm, NameSide::left},
      {"CC_Base_R_Forearm", BonePart::lower_arm, NameSide::right},
      {"Bip01 L Thigh", BonePart::thigh, NameSide::left},
      {"Bip001 R Clavicle_031", BonePart::shoulder, NameSide::right},
      {"ValveBiped.Bip01_L_Finger0_08", BonePart::finger, NameSide::left},
      {"calf_l", BonePart::calf, NameSide::left},
      {"upperarm_twist_01_r", BonePart::upper_arm, NameSide::right, BoneRole::twist},
      {"Spine.002_Armature.001", BonePart::spine, NameSide::none},
      {"Upper_Arm.L_Armature.001", BonePart::upper_arm, NameSide::left},
      {"Sholder.R_Armature.001", BonePart::shoulder, NameSide::right},
      {"L_ankle_04", BonePart::foot, NameSide::left},
      {"R_knee_08", BonePart::calf, NameSide::right},
      {"L_point1_022", BonePart::index, NameSide::left},
      {"L_pinkey_01_037", BonePart::little, NameSide::left},
      {"L_sub_elbow_040", BonePart::lower_arm, NameSide::left, BoneRole::twist},
      {"R_elbow_hojo_02_064", BonePart::lower_arm, NameSide::right, BoneRole::twist},
      {"tail_01_073", BonePart::unknown, NameSide::none, BoneRole::accessory},
      {"L_bust_up_020", BonePart::unknown, NameSide::left, BoneRole::accessory},
      {"handslot.l", BonePart::hand, NameSide::left, BoneRole::socket},
      {"PoleTarget.L", BonePart::unknown, NameSide::left, BoneRole::control},
      {"L_leg_Pole", BonePart::leg, NameSide::left, BoneRole::control},
      {"Left knee", BonePart::calf, NameSide::left},
      {"Ball", BonePart::toes, NameSide::none},
      {"Lord_Infandum_LCollarbone_012", BonePart::shoulder, NameSide::left},
      {"Lord_Infandum_RCalf_05", BonePart::calf, NameSide::right},
      {"brazo_izquierdo", BonePart::upper_arm, NameSide::left},
      {"antebraco_direito", BonePart::lower_arm, NameSide::right},
      {"mano.derecha", BonePart::hand, NameSide::right},
      {"ombro_esquerdo", BonePart::shoulder, NameSide::left},
      {"Oberschenkel_links", BonePart::thigh, NameSide::left},
      {"Cabe\xc3\xa7" "a", BonePart::head, NameSide::none},              // Cabeça
      {"\xef\xbc\xac\xef\xbd\x85\xef\xbd\x86\xef\xbd\x94\xef\xbc\xac\xef\xbd\x85\xef\xbd\x87", BonePart::leg,
       NameSide::left},  // full-width "LeftLeg"
      {"\xe5\xb7\xa6\xe8\x85\x95", BonePart::upper_arm, NameSide::left},        // 左腕
      {"\xe5\x8f\xb3\xe3\x81\xb2\xe3\x81\x98", BonePart::lower_arm, NameSide::right},  // 右ひじ
      {"\xe5\xb7\xa6\xe8\xb6\xb3\xe9\xa6\x96", BonePart::foot, NameSide::left},        // 左足首
      {"\xe5\x8f\xb3\xe8\xb6\xb3", BonePart::leg, NameSide::right},                    // 右足
      {"\xe4\xb8\x8a\xe5\x8d\x8a\xe8\xba\xab", BonePart::spine, NameSide::none},       // 上半身
      {"\xe9\xa6\x96", BonePart::neck, NameSide::none},                                // 首
      {"\xe5\xb7\xa6\xe8\x85\x95\xe6\x8d\xa9", BonePart::upper_arm, NameSide::left, BoneRole::twist},  // 左腕捩
      {"\xe5\xb7\xa6\xe8\xb6\xb3\xef\xbc\xa9\xef\xbc\xab", BonePart::leg, NameSide::left, BoneRole::control},  // 左足ＩＫ
  };
  for (const auto& c : cases) {
    BoneName b = analyze_bone_name(c.name);
    EXPECT_EQ(b.part, c.part) << c.name << " read as " << bone_part_name(b.part);
    EXPECT_EQ(b.side, c.side) << c.name;
    EXPECT_EQ(b.role, c.role) << c.name;
  }
}

// Sides only on word boundaries: "calf_", "upper_", "Ball", "Collar" hold an l or r but no side.
TEST(BoneLexicon, NoSubstringSides) {
  for (const char* n : {"calf_", "upper_arm", "Ball", "Collar", "Pelvis", "Root", "Spine_lower", "Ring1", "LowerLeg"}) {
    BoneName b = analyze_bone_name(n);
    EXPECT_EQ(b.side, NameSide::none) << n;
  }
  EXPECT_EQ(analyze_bone_name("LowerLeg.L").part, BonePart::calf);
  EXPECT_EQ(analyze_bone_name("string").part, BonePart::unknown);
  EXPECT_EQ(analyze_bone_name("spring_bone").role, BoneRole::helper);
}

TEST(BoneLexicon, NamesThatSayNothing) {
  for (const char* n : {"", "Bone.012", "Bone", "joint_3_021", "Object003", "b2f1c0de9a7e4c11", "Armature.001"})
    EXPECT_TRUE(analyze_bone_name(n).says_nothing) << n;
  for (const char* n : {"Hips", "L_leg_02", "Bone.L"}) EXPECT_FALSE(analyze_bone_name(n).says_nothing) << n;
}

TEST(BoneLexicon, SplitsCamelDigitsSeparatorsAndNamespaces) {
  EXPECT_EQ(split_bone_name("mixamorig:LeftHandThumb1"), (std::vector<std::string>{"left", "hand", "thumb", "1"}));
  EXPECT_EQ(split_bone_name("Bip01_L_UpperArm"), (std::vector<std::string>{"bip", "01", "l", "upper", "arm"}));
  EXPECT_EQ(split_bone_name("lefthand"), (std::vector<std::string>{"left", "hand"}));
  EXPECT_EQ(split_bone_name("rThigh"), (std::vector<std::string>{"r", "thigh"}));
  EXPECT_EQ(analyze_bone_name("ValveBiped.Bip01_L_Finger0_08").number, 0);
  EXPECT_EQ(analyze_bone_name("mixamorig:Spine2").number, 2);
}

TEST(BoneLexicon, NeverThrowsOnBytes) {
  std::string junk;
  for (int i = 0; i < 256; ++i) junk += static_cast<char>(i);
  EXPECT_NO_THROW(analyze_bone_name(junk));
  EXPECT_NO_THROW(analyze_bone_name("\xe5\xb7"));  // cut UTF-8
}

}  // namespace
}  // namespace embody
