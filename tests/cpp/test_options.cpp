// The option tables: one declaration drives validation, the TOML keys and docs/options.md.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "ctrforce/io/options_reference.hpp"
#include "ctrforce/io/options_toml.hpp"

using namespace ctrforce;

TEST(Options, DocsReferenceIsUpToDate) {
  const std::string expected = options_reference_markdown();
  const std::string path = std::string(CTRFORCE_SOURCE_DIR) + "/docs/options.md";
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  if (ss.str() != expected) {
    std::ofstream("options.md") << expected;
    FAIL() << path << " differs from the option tables; regenerate it: cp build/test/options.md docs/options.md";
  }
}

TEST(Options, EveryTableFieldIsATomlKeyAndDefaultsAreValid) {
  ObserverOptions obs;
  PcsOptions pcs;
  obs.validate();
  pcs.validate();
  CosseratOptions{}.validate();
  // The printed configuration parses back to the same values.
  ObserverOptions obs2;
  PcsOptions pcs2;
  parse_observer_toml(default_observer_toml(), "defaults", obs2, pcs2);
  for (const auto& f : ObserverOptions::fields()) EXPECT_EQ(f.format(obs), f.format(obs2)) << f.name;
  for (const auto& f : PcsOptions::fields()) EXPECT_EQ(f.format(pcs), f.format(pcs2)) << f.name;
}

TEST(Options, RulesAndIntegerRangesComeFromTheTable) {
  ObserverOptions o;
  PcsOptions p;
  auto err = [&](const std::string& text) {
    try {
      ObserverOptions oo;
      PcsOptions pp;
      parse_observer_toml(text, "c.toml", oo, pp);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(err("dwell_samples = 4294967297\n"),
            "c.toml:1: key 'dwell_samples' = 4294967297 must be an integer in [1, 1e+09]");
  EXPECT_EQ(err("gamma = 1e308\n"), "c.toml: gamma = 1e+308 must be a number in (0, 1e+06]");
  EXPECT_EQ(err("pieces_per_section = 100000000\n"),
            "c.toml:1: key 'pieces_per_section' = 100000000 must be an integer in [1, 10000]");
  EXPECT_EQ(err("midpoint = 1\n"), "c.toml:1: key 'midpoint' must be true or false");
  EXPECT_EQ(err("force_regularization = 0\n"), "no error");
  o.force_scale = 0.0;
  EXPECT_THROW(o.validate(), InputError);
  p.output_spacing = -1;
  EXPECT_THROW(p.validate(), InputError);
}
