#include "ocelli/bodies/body_definition.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace ocelli {
namespace {

using ::testing::HasSubstr;

// All six distances differ by >= 6 mm: 120, 72.1, 84.3, 100.1, 65.8, 93.1 (truth by hand).
BodyDefinition Wand() {
  return {"wand", {{0, 0, 0}, {120, 0, 0}, {40, 60, 0}, {75, -25, 30}}, 0.5};
}

TEST(BodyDefinitionTest, AcceptsAnAsymmetricDesign) { EXPECT_EQ(CheckBodyDesign(Wand()), ""); }

TEST(BodyDefinitionTest, RefusesTooFewMarkers) {
  BodyDefinition b{"two", {{0, 0, 0}, {100, 0, 0}}, 0.5};
  EXPECT_THAT(CheckBodyDesign(b), HasSubstr("at least 3"));
}

TEST(BodyDefinitionTest, RefusesCollinearMarkers) {
  BodyDefinition b{"line", {{0, 0, 0}, {40, 0.5, 0}, {100, 0, 0.5}, {130, 0, 0}}, 0.5};
  EXPECT_THAT(CheckBodyDesign(b), HasSubstr("collinear"));
}

TEST(BodyDefinitionTest, RefusesMarkersTooClose) {
  BodyDefinition b{"close", {{0, 0, 0}, {5, 0, 0}, {0, 80, 0}, {60, 90, 10}}, 0.5};
  EXPECT_THAT(CheckBodyDesign(b), HasSubstr("apart"));
}

TEST(BodyDefinitionTest, RefusesASquare) {
  // A square maps onto itself by 8 permutations (rotations and mirror images).
  BodyDefinition b{"square", {{0, 0, 0}, {100, 0, 0}, {100, 100, 0}, {0, 100, 0}}, 0.5};
  EXPECT_THAT(CheckBodyDesign(b), HasSubstr("symmetric"));
}

TEST(BodyDefinitionTest, RefusesAnIsoscelesTriangleWithinTolerance) {
  // Legs 100 and 100.5 mm: within 3 * 2 * 0.5 = 3 mm, so the two base markers could swap.
  BodyDefinition b{"iso", {{-50, 0, 0}, {50, 0, 0}, {0.49, std::sqrt(7500.0), 0}}, 0.5};
  EXPECT_THAT(CheckBodyDesign(b), HasSubstr("symmetric"));
  // Sides 100, 94.9 and 114.0 mm: every two differ by more than 3 mm.
  b.markers_mm[2] = {20, 90, 0};
  EXPECT_EQ(CheckBodyDesign(b), "");
}

TEST(BodyDefinitionTest, RefusesAMirrorImageOfAnotherBody) {
  BodyDefinition mirror = Wand();
  mirror.name = "mirror";
  for (Eigen::Vector3d& p : mirror.markers_mm) p.z() = -p.z();
  EXPECT_EQ(CheckBodyDesign(mirror), "");
  EXPECT_THAT(CheckBodySet({Wand(), mirror}), HasSubstr("too similar"));
}

TEST(BodyDefinitionTest, RefusesASubsetOfAnotherBodyAndNearCopies) {
  BodyDefinition sub{"sub", {{0, 0, 0}, {120, 0, 0}, {40, 60, 0}}, 0.5};
  EXPECT_EQ(CheckBodyDesign(sub), "");
  EXPECT_THAT(CheckBodySet({Wand(), sub}), HasSubstr("too similar"));
  BodyDefinition near = Wand();
  near.name = "near";
  near.markers_mm[3] += Eigen::Vector3d(1, 0.5, 0);  // 1.1 mm off: within 3 mm
  EXPECT_THAT(CheckBodySet({Wand(), near}), HasSubstr("too similar"));
  BodyDefinition other{"other", {{0, 0, 0}, {150, 0, 0}, {30, 90, 0}, {100, 40, 50}}, 0.5};
  EXPECT_EQ(CheckBodySet({Wand(), other}), "");
  EXPECT_THAT(CheckBodySet({Wand(), Wand()}), HasSubstr("given twice"));
}

TEST(BodyDefinitionTest, YamlRoundTripAndErrorsNameTheLine) {
  const std::string dir = std::filesystem::temp_directory_path() / "ocelli_body_definition_test";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/bodies.yaml";
  BodyDefinition other{"other", {{0, 0, 0}, {150, 0, 0}, {30, 90, 0}, {100, 40, 50}}, 0.25};
  ASSERT_TRUE(WriteBodiesYaml(path, {Wand(), other}).ok());
  auto read = ReadBodiesYaml(path);
  ASSERT_TRUE(read.ok()) << read.status().message();
  ASSERT_EQ(read->size(), 2u);
  EXPECT_EQ((*read)[0], Wand());
  EXPECT_EQ((*read)[1], other);

  std::ofstream(path) << "bodies:\n"
                         "  - name: a\n"
                         "    markers_mm: [[0, 0, 0], [1, 2]]\n";
  auto bad = ReadBodiesYaml(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("bodies.yaml:3: bodies[0].markers_mm[1]"));

  std::ofstream(path) << "bodies:\n"
                         "  - name: sq\n"
                         "    markers_mm: [[0, 0, 0], [100, 0, 0], [100, 100, 0], [0, 100, 0]]\n";
  bad = ReadBodiesYaml(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("bodies.yaml:2"));
  EXPECT_THAT(bad.status().message(), HasSubstr("symmetric"));

  std::ofstream(path) << "bodies:\n  - name: a\n    marker_mm: []\n";
  bad = ReadBodiesYaml(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("unknown key"));
  std::filesystem::remove_all(dir);
}

// Found by fuzz/bodies_yaml_fuzzer: a list written as a key ("? [80, ...]", YAML's
// complex key) made the key check throw YAML::TypedBadConversion out of the reader,
// which promises never to throw (the command ended on std::terminate). Now an error with
// file and line.
TEST(BodyDefinitionTest, AListAsAKeyIsAnErrorNotAnException) {
  const std::string path =
      std::string(OCELLI_TEST_DATA_DIR) + "/fuzz-regressions/bodies_yaml/list-as-key.yaml";
  Result<std::vector<BodyDefinition>> r = ReadBodiesYaml(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(path + ":"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("a key must be a name, not a list"), std::string::npos)
      << r.status().message();
}

}  // namespace
}  // namespace ocelli
