#pragma once
// JSON text as the Python package writes it (json.dumps: ", " and ": " separators, non-ASCII
// characters escaped), so that the demo's run folders read like those of `pi2kcca run`: the
// records with every float to 17 significant digits, the policy files (trajectory.csv and
// trajectory.json) with Python's repr of each float, which makes them the same bytes as
// report.export_policy writes.

#include <nlohmann/json.hpp>

#include <string>

namespace pi2kcca::demo {

/// How floats are written. Either reads back to the same double.
enum class FloatStyle {
  kDigits17,  ///< "%.17g", with ".0" added to a whole number so that it reads back as a float
  kRepr,      ///< Python's repr(float): the shortest exact digits, e.g. 0.1, 1e-05, 100.0
};

/// `x` as Python's repr(float) writes it ("inf", "-inf" and "nan" included).
std::string python_repr(double x);
/// `x` in `style`; a non-finite `x` is "null" (JSON has no NaN, and the Python records write
/// None where a value is NaN or infinite).
std::string json_float(double x, FloatStyle style);
/// A JSON string literal as json.dumps writes it: \" \\ \n \r \t \b \f, and \uXXXX for every
/// other character outside ' ' .. '~' (UTF-8 decoded; UTF-16 surrogate pairs above U+FFFF).
std::string json_string(const std::string& text);
/// A whole JSON value, compact, in the key order of `value`.
std::string dump(const nlohmann::ordered_json& value, FloatStyle style);

}  // namespace pi2kcca::demo
