#include <gtest/gtest.h>

#include "powderbed/config_tree.hpp"
#include "test_util.hpp"

using namespace powderbed;

TEST(ConfigTree, KeepsLineAndColumnOfEveryNode) {
  const ConfigNode n = parseConfigText("a: 1\nb:\n  c: [x, y]\n  d: \"quoted\"\n", "f.yaml");
  ASSERT_TRUE(n.isMap());
  const auto* b = n.findEntry("b");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->key_mark.str(), "f.yaml:2:1");
  const ConfigNode* c = b->value.find("c");
  ASSERT_TRUE(c && c->isSequence());
  EXPECT_EQ(c->items()[1].text(), "y");
  EXPECT_EQ(c->items()[1].mark().str(), "f.yaml:3:10");
  EXPECT_TRUE(b->value.find("d")->quoted());
  EXPECT_FALSE(n.find("a")->quoted());
}

TEST(ConfigTree, MalformedYamlNamesFileLineAndColumn) {
  try {
    parseConfigText("a: 1\nb: [1, 2\nc: 3\n", "broken.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    const std::string s = e.diagnostics()[0].str();
    EXPECT_EQ(s.rfind("broken.yaml:", 0), 0u) << s;
    EXPECT_NE(s.find("malformed YAML"), std::string::npos) << s;
    EXPECT_GT(e.diagnostics()[0].mark.line, 1);
  }
}

// A tab in the indentation is named as one, where it is (issue 19); a tab inside a value
// is fine.
TEST(ConfigTree, TabsInTheIndentationAreNamed) {
  try {
    parseConfigText("pipeline:\n  name: x\nnodes:\n\tsrc: 1\n", "tabs.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].str(),
              "tabs.yaml:4:1: malformed YAML: a tab in the indentation (YAML indents with "
              "spaces only)");
  }
  EXPECT_NO_THROW(parseConfigText("a: \"x\ty\"\nb: 2\n", "tab_in_value.yaml"));
}

TEST(ConfigTree, DuplicateKeysAreErrors) {
  try {
    parseConfigText("a: 1\na: 2\n", "dup.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("dup.yaml:2:1: key 'a': duplicate key"), std::string::npos)
        << e.what();
  }
}

TEST(ConfigTree, MissingFileIsNamed) {
  try {
    loadConfigFile("/nonexistent/pipeline.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/pipeline.yaml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

TEST(ConfigTree, EmitsYamlThatParsesBack) {
  const ConfigNode n = parseConfigText("a: 1 um\nb: {c: [1, 2], d: text}\n", "x");
  const ConfigNode back = parseConfigText(emitYaml(n), "y");
  EXPECT_EQ(back.find("a")->text(), "1 um");
  EXPECT_EQ(back.find("b")->find("c")->items()[1].text(), "2");
  EXPECT_EQ(back.find("b")->find("d")->text(), "text");
}
