#include "pi2kcca/dmp/dmp_io.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <utility>

#include "pi2kcca/common/files.hpp"

namespace pi2kcca {

namespace {

using nlohmann::json;

// A DMP document nests three levels (the object, weights, a row). Deeper documents are refused
// before parsing: nlohmann::json's dump() recurses once per level, and the 100,000 levels of a
// 200 kB document overflowed the stack when a message wrote the value out.
constexpr int kMaxJsonDepth = 64;

// Values written into messages are cut at this many characters (then "...").
constexpr size_t kMaxShownChars = 80;

void require_shallow(const std::string& text) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        fail("DMP JSON nests arrays and objects more than ", kMaxJsonDepth,
             " levels deep (at byte ", i, "); the pi2kcca.dmp format needs 3");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

// At most `limit` characters of `value` as JSON, built level by level so that the recursion is
// no deeper than the characters written.
void render(const json& value, std::string& out, size_t limit) {
  if (out.size() > limit) return;
  if (value.is_array()) {
    out += '[';
    bool first = true;
    for (const json& item : value) {
      if (out.size() > limit) return;
      if (!first) out += ", ";
      first = false;
      render(item, out, limit);
    }
    out += ']';
  } else if (value.is_object()) {
    out += '{';
    bool first = true;
    for (const auto& item : value.items()) {
      if (out.size() > limit) return;
      if (!first) out += ", ";
      first = false;
      out += json(item.key()).dump() + ": ";
      render(item.value(), out, limit);
    }
    out += '}';
  } else {
    out += value.dump();
  }
}

/// `value` as JSON for a message: at most kMaxShownChars characters, then "...".
std::string brief(const json& value) {
  std::string out;
  render(value, out, kMaxShownChars);
  if (out.size() > kMaxShownChars) out = out.substr(0, kMaxShownChars) + "...";
  return out;
}

json to_array(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

const json& field(const json& doc, const char* key) {
  const auto it = doc.find(key);
  require(it != doc.end(), "DMP JSON: missing field '", key, "'");
  return *it;
}

double number(const json& doc, const char* key) {
  const json& value = field(doc, key);
  require(value.is_number(), "DMP JSON: field '", key, "' must be a number, got ", brief(value));
  return value.get<double>();
}

Eigen::VectorXd vector(const json& value, const std::string& key) {
  require(value.is_array(), "DMP JSON: field '", key, "' must be an array of numbers");
  Eigen::VectorXd out(value.size());
  for (size_t i = 0; i < value.size(); ++i) {
    require(value[i].is_number(), "DMP JSON: ", key, "[", i, "] must be a number, got ",
            brief(value[i]));
    out[static_cast<Eigen::Index>(i)] = value[i].get<double>();
  }
  return out;
}

}  // namespace

std::string dmp_to_json(const Dmp& dmp, const std::vector<std::string>& joint_names) {
  require(joint_names.empty() || joint_names.size() == static_cast<size_t>(dmp.n_dofs()),
          "joint_names must name all ", dmp.n_dofs(), " joints, got ", joint_names.size());
  json weights = json::array();
  for (int d = 0; d < dmp.n_dofs(); ++d)
    weights.push_back(to_array(dmp.weights().row(d).transpose()));
  json doc = {{"format", "pi2kcca.dmp"},     {"format_version", kDmpFormatVersion},
              {"n_dofs", dmp.n_dofs()},      {"n_basis", dmp.n_basis()},
              {"tau", dmp.tau()},            {"alpha_y", dmp.alpha_y()},
              {"beta_y", dmp.beta_y()},      {"alpha_x", dmp.alpha_x()},
              {"y0", to_array(dmp.y0())},    {"goal", to_array(dmp.goal())},
              {"centres", to_array(dmp.centres())}, {"widths", to_array(dmp.widths())},
              {"weights", weights}};
  if (!joint_names.empty()) doc["joint_names"] = joint_names;
  return doc.dump(2) + "\n";
}

Dmp dmp_from_json(const std::string& text, std::vector<std::string>* joint_names) {
  require_shallow(text);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& error) {  // syntax, or a number beyond a double's range
    fail("DMP JSON is not valid JSON: ", error.what());
  }
  require(doc.is_object(), "DMP JSON must be an object");
  const json& format = field(doc, "format");
  require(format == "pi2kcca.dmp", "DMP JSON: format must be \"pi2kcca.dmp\", got ",
          brief(format));
  const json& version = field(doc, "format_version");
  require(version.is_number_integer() && version.get<int>() == kDmpFormatVersion,
          "DMP JSON: format_version ", brief(version), " is not supported (this build reads ",
          kDmpFormatVersion, ")");
  const Eigen::VectorXd y0 = vector(field(doc, "y0"), "y0");
  const json& rows = field(doc, "weights");
  require(rows.is_array() && rows.size() == static_cast<size_t>(y0.size()),
          "DMP JSON: weights must be an array of ", y0.size(), " rows (one per joint)");
  const Eigen::VectorXd centres = vector(field(doc, "centres"), "centres");
  Eigen::MatrixXd weights(y0.size(), centres.size());
  for (Eigen::Index d = 0; d < y0.size(); ++d) {
    const Eigen::VectorXd row = vector(rows[d], "weights[" + std::to_string(d) + "]");
    require(row.size() == centres.size(), "DMP JSON: weights[", d, "] must have ",
            centres.size(), " entries (one per basis function), got ", row.size());
    weights.row(d) = row.transpose();
  }
  // n_dofs and n_basis repeat the arrays' sizes for a reader; a file where they disagree was
  // edited by hand or written by something else, and which of the two is meant is unknown.
  for (const auto& [key, size] : {std::pair<const char*, Eigen::Index>{"n_dofs", y0.size()},
                                  std::pair<const char*, Eigen::Index>{"n_basis", centres.size()}}) {
    const auto it = doc.find(key);
    if (it == doc.end()) continue;
    require(it->is_number_integer() && it->get<long long>() == static_cast<long long>(size),
            "DMP JSON: ", key, " is ", brief(*it), ", but the arrays hold ", size,
            key == std::string("n_dofs") ? " joints (y0)" : " basis functions (centres)");
  }
  if (joint_names) {
    joint_names->clear();
    if (doc.contains("joint_names")) {
      const json& names = doc["joint_names"];
      require(names.is_array() && names.size() == static_cast<size_t>(y0.size()),
              "DMP JSON: joint_names must be an array of ", y0.size(), " strings");
      for (const json& name : names) {
        require(name.is_string(), "DMP JSON: joint_names must be strings, got ", brief(name));
        joint_names->push_back(name.get<std::string>());
      }
    }
  }
  return Dmp(y0, vector(field(doc, "goal"), "goal"), number(doc, "tau"), number(doc, "alpha_y"),
             number(doc, "beta_y"), number(doc, "alpha_x"), centres,
             vector(field(doc, "widths"), "widths"), weights);
}

void save_dmp(const Dmp& dmp, const std::string& path,
              const std::vector<std::string>& joint_names) {
  write_file_atomically(path, dmp_to_json(dmp, joint_names));
}

Dmp load_dmp(const std::string& path, std::vector<std::string>* joint_names) {
  // A directory opens and reads as empty, which would be reported as invalid JSON.
  std::error_code error;
  require(!std::filesystem::is_directory(path, error), "cannot read the DMP file '", path,
          "': it is a directory");
  try {
    return dmp_from_json(read_file(path), joint_names);
  } catch (const std::invalid_argument& error) {
    fail(path, ": ", error.what());
  }
}

}  // namespace pi2kcca
