#include <gtest/gtest.h>

#include <set>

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

// A value the user must give (`x: required`) is named once, where the file defines it:
// the uses of x that fail for want of it are left out, other unknown variables are not.
TEST(ConfigTree, ARequiredVariableIsNamedOnceNotAtEachUse) {
  const SourceMark at{"p.yaml", 3, 4};
  std::vector<Diagnostic> d;
  d.push_back({at, "", "angle",
               std::string(kRequiredVariableMessage) + ": give it with --set angle=VALUE"});
  d.push_back({at, "aor", "target", "unknown variable 'angle' in 'angle + 1'"});
  d.push_back({at, "aor", "tolerance", "unknown variable 'angles'"});
  d.push_back({at, "aor", "lift", "unknown variable 'speed'"});
  const ConfigError e(d);
  ASSERT_EQ(e.diagnostics().size(), 3u) << e.what();
  EXPECT_EQ(e.diagnostics()[0].key, "angle");
  EXPECT_EQ(e.diagnostics()[1].message, "unknown variable 'angles'");
  EXPECT_EQ(e.diagnostics()[2].message, "unknown variable 'speed'");
  EXPECT_EQ(std::string(e.what()).find("'angle + 1'"), std::string::npos) << e.what();
  // Without a required variable in the list, nothing is left out.
  d.erase(d.begin());
  EXPECT_EQ(ConfigError(d).diagnostics().size(), 3u);
}

TEST(ConfigTree, MissingFileIsNamed) {
  try {
    loadConfigFile("/nonexistent/pipeline.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/pipeline.yaml: no such file"),
              std::string::npos)
        << e.what();
  }
}

namespace {
std::string loadError(const std::string& path) {
  try {
    loadConfigFile(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}
std::string parseError(const std::string& text) {
  try {
    parseConfigText(text, "bad.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

// Issue 19: /dev/zero was read for 4 GB, a folder was "cannot open the file".
TEST(ConfigTree, WhatIsNotAPipelineFileIsNamedForWhatItIs) {
  EXPECT_EQ(loadError("/dev/zero"),
            "/dev/zero: is not a regular file (a device or a pipe?); give a pipeline file");
  powderbed::testing::TempDir tmp{"cfg"};
  EXPECT_EQ(loadError(tmp.path().string()),
            tmp.path().string() + ": is a folder, not a pipeline file");
}

// Issue 19: 10,000 nested brackets ended in "malformed YAML: bad file" (or a stack
// overflow in the parser).
TEST(ConfigTree, DeeplyNestedBracketsAreRefusedWhereTheyGoTooDeep) {
  const std::string deep = "a: 1\nb: " + std::string(10000, '[') + std::string(10000, ']') + "\n";
  EXPECT_EQ(parseError(deep),
            "bad.yaml:2:68: lists and maps nested more than 64 deep in brackets; a pipeline "
            "file needs a handful");
  // Brackets in quotes and comments do not count, and ordinary nesting is fine.
  EXPECT_EQ(parseError("a: {b: [1, [2, {c: \"" + std::string(100, '[') + "\"}]]}  # " +
                       std::string(100, '{') + "\n"),
            "no error");
}

// Issue 19: nine levels of aliases of nine (a "billion laughs" file) took 22 s and 5.9 GB
// before bad_alloc.
TEST(ConfigTree, AliasesThatExpandToBillionsAreRefused) {
  std::string text = "a: &a [x, x, x, x, x, x, x, x, x]\n";
  std::string prev = "a";
  for (const char* k : {"b", "c", "d", "e", "f", "g", "h", "i"}) {
    text += std::string(k) + ": &" + k + " [";
    for (int r = 0; r < 9; ++r)
      text += (r ? ", *" : "*") + prev;
    text += "]\n";
    prev = k;
  }
  const std::string w = parseError(text);
  EXPECT_NE(w.find("expands to more than 2 million values"), std::string::npos) << w;
  // A few aliases are fine.
  EXPECT_EQ(parseError("a: &m {x: 1}\nb: *m\nc: [*m, *m]\n"), "no error");
}

// Issue 19: the duplicate-key check was linear per key, so 210,000 variables took minutes.
TEST(ConfigTree, AMapOf210000KeysParsesAndStillFindsDuplicates) {
  std::string text = "variables:\n";
  for (int i = 0; i < 210000; ++i)
    text += "  v" + std::to_string(i) + ": " + std::to_string(i) + " um\n";
  const ConfigNode n = parseConfigText(text, "many.yaml");
  EXPECT_EQ(n.find("variables")->entries().size(), 210000u);
  text += "  v17: 1 um\n";
  EXPECT_NE(parseError(text).find("key 'v17': duplicate key (first given at bad.yaml:19:3)"),
            std::string::npos)
      << parseError(text).substr(0, 300);
}

TEST(ConfigTree, EmitsYamlThatParsesBack) {
  const ConfigNode n = parseConfigText("a: 1 um\nb: {c: [1, 2], d: text}\n", "x");
  const ConfigNode back = parseConfigText(emitYaml(n), "y");
  EXPECT_EQ(back.find("a")->text(), "1 um");
  EXPECT_EQ(back.find("b")->find("c")->items()[1].text(), "2");
  EXPECT_EQ(back.find("b")->find("d")->text(), "text");
}

// Issue 19: a 1 MB value was echoed whole in the message about it.
TEST(ConfigTree, AMessageQuotingAMegabyteIsCut) {
  Diagnostic d;
  d.mark.file = "f.yaml";
  d.mark.line = 3;
  d.mark.column = 7;
  d.node = "src";
  d.key = "size_distribution";
  d.message = "must be one of table, lognormal, fixed, not '" + std::string(1000000, 'x') + "'";
  EXPECT_EQ(d.str(),
            "f.yaml:3:7: node 'src', key 'size_distribution': must be one of table, "
            "lognormal, fixed, not '" +
                std::string(59, 'x') + "...(1000002 characters)");
  // Paths and ordinary words are left alone.
  const std::string path = "/scratch/" + std::string(150, 'p') + "/sizes.csv";
  d.node.clear();
  d.key.clear();
  d.message = "no file " + path;
  EXPECT_EQ(d.str(), "f.yaml:3:7: no file " + path);
}

// A file the config fuzzer made (fuzz/run.sh config, 2026-12-16): a sweep of about 50
// malformed values over a broken pipeline. Every problem is reported once, however many
// cases repeat it (they were compared pairwise: 10 s under ASan).
TEST(ConfigTree, ASweepOfBadValuesReportsEachProblemOnce) {
  for (const char* name : {"sweep_of_bad_values.yaml", "two_axis_sweep_of_bad_values.yaml"}) {
    const std::string f = std::string(POWDERBED_SOURCE_DIR) + "/tests/data/fuzz/config/" + name;
    std::vector<Diagnostic> all;
    try {
      const PipelineSpec spec = parsePipeline(loadConfigFile(f), f);
      (void)expandSweep(spec);
    } catch (const ConfigError& e) {
      all = e.diagnostics();
    }
    ASSERT_FALSE(all.empty()) << name;
    std::set<std::string> unique;
    for (const auto& d : all)
      EXPECT_TRUE(unique.insert(d.str()).second) << name << ": twice: " << d.str();
  }
}
