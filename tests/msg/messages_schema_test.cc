#include "perennial/msg/messages_schema.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "perennial/common/error.h"
#include "perennial/msg/messages_localization.h"
#include "perennial/msg/messages_map.h"
#include "perennial/msg/messages_service.h"
#include "perennial/msg/messages_sim.h"
#include "perennial/msg/messages_upload.h"
#include "perennial/msg/messages_vehicle.h"
#include "perennial/testing/data.h"

namespace perennial::msg {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(MessageSchema, ImageSchemaIsSelfContainedIdlInDependencyOrder) {
  const MessageSchema schema = SchemaFor<Image>();
  EXPECT_EQ(schema.name, "perennial::msg::Image");
  EXPECT_EQ(schema.encoding, "omgidl");
  EXPECT_THAT(schema.data, HasSubstr("struct Image {"));
  EXPECT_THAT(schema.data, Not(HasSubstr("#include")));
  EXPECT_THAT(schema.data, Not(HasSubstr("#ifndef")));
  EXPECT_LT(schema.data.find("struct Header {"), schema.data.find("struct Image {"));
  EXPECT_EQ(Count(schema.data, "struct Header {"), 1u);
  EXPECT_EQ(Count(schema.data, "{"), Count(schema.data, "}"));
}

TEST(MessageSchema, EachFileAppearsOnceEvenWhenIncludedTwice) {
  const std::string idl = SelfContainedIdl("perennial/msg/features.idl");
  EXPECT_EQ(Count(idl, "struct Pose {"), 1u);
  EXPECT_EQ(Count(idl, "struct FeatureFrame {"), 1u);
}

TEST(MessageSchema, EmbeddedTextIsTheIdlFileInTheSourceTree) {
  const std::filesystem::path source = perennial::testing::SourceDir();
  ASSERT_FALSE(IdlFiles().empty());
  for (const std::string& file : IdlFiles()) {
    std::ifstream in(std::filesystem::path(source) / "idl" / file);
    ASSERT_TRUE(in) << file;
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(IdlText(file), text.str()) << file << " changed: re-run CMake";
  }
}

TEST(MessageSchema, UnknownFilesAndTypesAreNotFound) {
  EXPECT_THROW(IdlText("perennial/msg/nope.idl"), NotFoundError);
  EXPECT_THROW(SchemaFor("perennial::msg::Image", "perennial/msg/map.idl"), NotFoundError);
}

// The schema text must parse as IDL on its own, without include paths: idlc (Cyclone DDS's IDL
// compiler, a build dependency) is the strictest parser at hand.
TEST(MessageSchema, EverySchemaCompilesWithIdlcOnItsOwn) {
  if (std::system("command -v idlc > /dev/null 2>&1") != 0) GTEST_SKIP() << "idlc not on PATH";
  const std::filesystem::path dir = perennial::testing::TempDir("schema_idlc");
  const MessageSchema schemas[] = {
      SchemaFor<PoseStamped>(),         SchemaFor<Image>(),
      SchemaFor<Imu>(),                 SchemaFor<WheelOdometry>(),
      SchemaFor<RigDescription>(),      SchemaFor<FeatureFrame>(),
      SchemaFor<MapVersion>(),          SchemaFor<FeatureAssociations>(),
      SchemaFor<LocalizationRequest>(), SchemaFor<LandmarkSelection>(),
      SchemaFor<PoseEstimate>(),        SchemaFor<SortieChunk>(),
      SchemaFor<UploadStatus>(),        SchemaFor<CommitRequest>(),
      SchemaFor<CommitResult>(),        SchemaFor<MapRequest>(),
      SchemaFor<MapChunk>(),            SchemaFor<SummarizeRequest>(),
      SchemaFor<SummarizeResult>(),     SchemaFor<ServiceStatus>(),
      SchemaFor<VehicleLink>()};
  for (const MessageSchema& schema : schemas) {
    const std::string stem = schema.name.substr(schema.name.rfind(':') + 1);
    const std::filesystem::path file = dir / (stem + ".idl");
    std::ofstream(file) << schema.data;
    const std::string command =
        "cd '" + dir.string() + "' && idlc '" + file.string() + "' > idlc_" + stem + ".log 2>&1";
    EXPECT_EQ(std::system(command.c_str()), 0) << schema.name << ": see " << dir;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace perennial::msg
