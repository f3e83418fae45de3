// The config files' shared reader (cpp/src/common/yaml_schema.hpp): sections and keys by schema,
// unknown names refused with the closest known one, bad values with the key and the reason.
#include <gtest/gtest.h>

#include <array>
#include <string>

#include "common/yaml_schema.hpp"

namespace ys = egohumanoid::yaml_schema;

namespace {

struct Config {
  double max_tilt_rad = 1.0;
  int count = 3;
  std::array<double, 3> box_m{0, 0, 0};
};

const ys::Schema<Config>& schema() {
  static const ys::Schema<Config> s = {
      {"guards", {{"max_tilt_rad", ys::scalar(&Config::max_tilt_rad)}, {"count", ys::scalar(&Config::count)}}},
      {"space", {{"box_m", ys::list(&Config::box_m, "a list of 3 numbers")}}},
  };
  return s;
}

// The error of applying `yaml` ("" when it applies).
std::string error_of(const std::string& yaml, Config* out = nullptr) {
  Config c;
  try {
    ys::apply(ys::load_text(yaml, "test.yaml"), schema(), c, "test.yaml", {{"guards.old_key", "is gone: use count"}});
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  if (out) *out = c;
  return "";
}

}  // namespace

TEST(YamlSchema, SetsTheKeysItIsGivenAndKeepsTheRest) {
  Config c;
  EXPECT_EQ(error_of("guards: {count: 5}\nspace: {box_m: [1, 2, 3]}\n", &c), "");
  EXPECT_EQ(c.count, 5);
  EXPECT_DOUBLE_EQ(c.max_tilt_rad, 1.0);
  EXPECT_EQ(c.box_m, (std::array<double, 3>{1, 2, 3}));
  EXPECT_EQ(error_of("", &c), "") << "an empty file keeps every default";
  EXPECT_EQ(error_of("guards:\n", &c), "") << "an empty section keeps its defaults";
}

TEST(YamlSchema, UnknownNamesGetTheClosestKnownOne) {
  EXPECT_EQ(error_of("gaurds: {}"), "test.yaml: unknown section 'gaurds' (did you mean 'guards'?)");
  EXPECT_EQ(error_of("guards: {max_tilt: 1}"),
            "test.yaml: unknown key 'guards.max_tilt' (did you mean 'guards.max_tilt_rad'?)");
  EXPECT_EQ(error_of("guards: {zzzzzzzzzz: 1}"),
            "test.yaml: unknown key 'guards.zzzzzzzzzz' (known: guards.count, guards.max_tilt_rad)");
  EXPECT_EQ(error_of("guards: {old_key: 1}"), "test.yaml: guards.old_key is gone: use count");
}

TEST(YamlSchema, BadValuesNameTheKeyAndTheReason) {
  EXPECT_NE(error_of("guards: {count: abc}").find("test.yaml: bad value for 'guards.count': bad conversion"),
            std::string::npos)
      << error_of("guards: {count: abc}");
  EXPECT_EQ(error_of("space: {box_m: [1, 2]}"), "test.yaml: bad value for 'space.box_m': expected a list of 3 numbers");
  EXPECT_EQ(error_of("space: 3"), "test.yaml: section 'space' must be a mapping");
  EXPECT_EQ(error_of("[1, 2]"), "test.yaml: the top level must be a mapping of sections");
  EXPECT_NE(error_of("guards: {count: [1").find("test.yaml: YAML syntax error"), std::string::npos);
  EXPECT_THROW(ys::load_file("/nonexistent/x.yaml", "test config"), std::runtime_error);
}

TEST(YamlSchema, EditDistance) {
  EXPECT_EQ(ys::edit_distance("", ""), 0u);
  EXPECT_EQ(ys::edit_distance("rate_hx", "rate_hz"), 1u);
  EXPECT_EQ(ys::edit_distance("kitten", "sitting"), 3u);
}
