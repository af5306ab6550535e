// Tests of the demo's JSON text (cpp/apps/json_text.hpp), which must be what the Python package
// writes: every expected string below is what Python 3.11 printed for the same value (repr of
// the float, json.dumps of the string), an independent implementation.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "json_text.hpp"

using pi2kcca::demo::dump;
using pi2kcca::demo::FloatStyle;
using pi2kcca::demo::json_float;
using pi2kcca::demo::json_string;
using pi2kcca::demo::python_repr;

namespace {

TEST(JsonText, FloatsAsPythonsRepr) {
  const std::pair<double, const char*> cases[] = {
      {0.0, "0.0"},
      {-0.0, "-0.0"},
      {1.0, "1.0"},
      {100.0, "100.0"},
      {0.1, "0.1"},
      {1.0 / 3.0, "0.3333333333333333"},
      {-2.5, "-2.5"},
      {1e15, "1000000000000000.0"},    // the last positional power of ten
      {9999999999999998.0, "9999999999999998.0"},
      {1e16, "1e+16"},                 // exponent form from 1e16 up
      {1e22, "1e+22"},
      {123456789012345678.0, "1.2345678901234568e+17"},
      {1e-4, "0.0001"},                // the last positional one below 1
      {0.00012345, "0.00012345"},
      {1e-5, "1e-05"},                 // at least two exponent digits
      {5e-324, "5e-324"},
      {1.7976931348623157e308, "1.7976931348623157e+308"},
      {std::numeric_limits<double>::infinity(), "inf"},
      {-std::numeric_limits<double>::infinity(), "-inf"},
      {std::numeric_limits<double>::quiet_NaN(), "nan"},
  };
  for (const auto& [x, text] : cases) EXPECT_EQ(python_repr(x), text) << text;
}

TEST(JsonText, SeventeenDigitsReadBackAsFloats) {
  EXPECT_EQ(json_float(0.1, FloatStyle::kDigits17), "0.10000000000000001");
  EXPECT_EQ(json_float(100.0, FloatStyle::kDigits17), "100.0");  // not the integer 100
  EXPECT_EQ(json_float(-0.0, FloatStyle::kDigits17), "-0.0");
  EXPECT_EQ(json_float(1e300, FloatStyle::kDigits17), "1.0000000000000001e+300");
  EXPECT_EQ(json_float(0.1, FloatStyle::kRepr), "0.1");
  // JSON has no NaN or infinity: the Python records write None.
  EXPECT_EQ(json_float(std::nan(""), FloatStyle::kDigits17), "null");
  EXPECT_EQ(json_float(-std::numeric_limits<double>::infinity(), FloatStyle::kRepr), "null");
}

TEST(JsonText, StringsAsJsonDumps) {
  EXPECT_EQ(json_string("q1"), "\"q1\"");
  EXPECT_EQ(json_string("a\"b\\c"), "\"a\\\"b\\\\c\"");
  EXPECT_EQ(json_string("\n\r\t\b\f"), "\"\\n\\r\\t\\b\\f\"");
  EXPECT_EQ(json_string(std::string("\x01\x1f\x7f", 3)), "\"\\u0001\\u001f\\u007f\"");
  EXPECT_EQ(json_string("caf\xc3\xa9"), "\"caf\\u00e9\"");                  // 'café'
  EXPECT_EQ(json_string("\xe2\x82\xac"), "\"\\u20ac\"");                     // '€'
  EXPECT_EQ(json_string("\xf0\x9f\xa4\x96"), "\"\\ud83e\\udd16\"");         // U+1F916
}

TEST(JsonText, DumpIsCompactInKeyOrder) {
  const nlohmann::ordered_json value = {
      {"z", 1}, {"a", {1.5, nullptr, true}}, {"m", {{"x", -2}, {"y", "s"}}}, {"e", {}}};
  EXPECT_EQ(dump(value, FloatStyle::kRepr),
            "{\"z\": 1, \"a\": [1.5, null, true], \"m\": {\"x\": -2, \"y\": \"s\"}, "
            "\"e\": null}");
  const nlohmann::ordered_json empty = {{"list", nlohmann::ordered_json::array()},
                                        {"object", nlohmann::ordered_json::object()}};
  EXPECT_EQ(dump(empty, FloatStyle::kDigits17), "{\"list\": [], \"object\": {}}");
}

}  // namespace
