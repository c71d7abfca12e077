// Files written whole or not at all (powderbed/output_file.hpp). A full disk is made with
// /dev/full, which refuses every write with ENOSPC: the temporary file is a link to it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "powderbed/output_file.hpp"
#include "test_util.hpp"

using namespace powderbed;
namespace fs = std::filesystem;

TEST(OutputFile, WritesTheWholeFileAndLeavesNoTemporary) {
  powderbed::testing::TempDir tmp{"outfile"};
  const fs::path p = tmp.path() / "metrics.json";
  OutputFile f(p);
  f << "{\"status\": \"ok\"}\n";
  EXPECT_FALSE(fs::exists(p));  // nothing before commit
  f.commit();
  EXPECT_EQ(powderbed::testing::readFile(p), "{\"status\": \"ok\"}\n");
  EXPECT_FALSE(fs::exists(p.string() + ".part"));
}

TEST(OutputFile, AFullDiskLeavesTheEarlierFileAndSaysWhy) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this system";
  powderbed::testing::TempDir tmp{"outfile"};
  const fs::path p = tmp.path() / "metrics.json";
  std::ofstream(p) << "the earlier metrics";
  fs::create_symlink("/dev/full", p.string() + ".part");
  try {
    writeFileAtomically(p, std::string(100000, 'x'));
    ADD_FAILURE() << "a write to a full disk succeeded";
  } catch (const std::runtime_error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find(p.string() + ": cannot be "), std::string::npos) << w;
    EXPECT_NE(w.find("No space left on device"), std::string::npos) << w;
  }
  EXPECT_EQ(powderbed::testing::readFile(p), "the earlier metrics");
  EXPECT_FALSE(fs::exists(fs::symlink_status(p.string() + ".part")));
}

TEST(OutputFile, AMissingFolderIsNamedNotAFullDisk) {
  powderbed::testing::TempDir tmp{"outfile"};
  const fs::path p = tmp.path() / "no_such_folder" / "view.png";
  try {
    writeFileAtomically(p, "png");
    ADD_FAILURE() << "wrote into a missing folder";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos)
        << e.what();
  }
}
