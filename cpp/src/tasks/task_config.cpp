// Task files: TOML through toml++, checked key by key. Every error starts with
// "<source>:<line>:" where toml++ knows the line, and names the key as "[section] key".

#include "pi2kcca/tasks/task_config.hpp"

#include <toml++/toml.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <utility>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/time_grid.hpp"
#include "pi2kcca/pi2/optimizer.hpp"
#include "pi2kcca/robots/robot_model.hpp"

namespace pi2kcca {

namespace {

// Levenshtein distance, for "did you mean" on unknown keys.
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    default:
      return "a date or time";
  }
}

// A TOML number as a double. toml++'s value<double>() is empty for an integer that a double
// cannot hold exactly (9223372036854775807): the nearest double is what a number in a task
// file means, and .value() on the empty optional threw std::bad_optional_access.
double as_double(const toml::node& node) {
  if (const auto* integer = node.as_integer()) return static_cast<double>(integer->get());
  return node.as_floating_point()->get();
}

// One TOML table of the file: the keys it may hold, typed accessors that name the key in their
// errors, and the source location of each value.
class Section {
 public:
  // `label` is how the table is named in messages: "" for the top level, "[movement]",
  // "[[via]] 2". Unknown keys are refused here, before any value is read, so that a misspelt
  // key is reported as misspelt rather than as the required key it was meant to be.
  Section(const toml::table& table, std::string label, const std::string& source,
          std::vector<std::string> allowed)
      : table_(table), label_(std::move(label)), source_(source), allowed_(std::move(allowed)) {
    for (auto&& [key, value] : table_) {
      const std::string name(key.str());
      if (std::find(allowed_.begin(), allowed_.end(), name) != allowed_.end()) continue;
      std::string nearest;
      size_t best = 3;  // suggest only keys within two edits
      for (const auto& candidate : allowed_) {
        const size_t distance = edit_distance(name, candidate);
        if (distance < best) best = distance, nearest = candidate;
      }
      std::ostringstream allowed_list;
      for (size_t i = 0; i < allowed_.size(); ++i) allowed_list << (i ? ", " : "") << allowed_[i];
      fail_at(&value, "unknown key '", name, "' ", where(),
              nearest.empty() ? "" : "; did you mean '" + nearest + "'?",
              " (allowed: ", allowed_list.str(), ")");
    }
  }

  const toml::table& table() const { return table_; }
  const std::string& label() const { return label_; }
  // "[movement] dt", or "format_version" at the top level.
  std::string key_name(const std::string& key) const {
    return label_.empty() ? key : label_ + " " + key;
  }
  bool has(const char* key) const { return table_.get(key) != nullptr; }
  const toml::node* node(const char* key) const { return table_.get(key); }

  template <typename... Parts>
  [[noreturn]] void fail_at(const toml::node* node, const Parts&... parts) const {
    const toml::source_region& region = node ? node->source() : table_.source();
    if (region.begin.line > 0) fail(source_, ":", region.begin.line, ": ", parts...);
    fail(source_, ": ", parts...);
  }

  [[noreturn]] void missing(const char* key, const char* meaning) const {
    fail_at(nullptr, label_.empty() ? std::string("the file") : label_, " is missing the key '",
            key, "' (", meaning, ")");
  }

  double number(const char* key, const char* meaning) const {
    if (!has(key)) missing(key, meaning);
    return *optional_number(key);
  }

  std::optional<double> optional_number(const char* key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    if (!n->is_number()) fail_at(n, key_name(key), " must be a number, got ", type_name(*n));
    const double value = as_double(*n);
    if (!std::isfinite(value)) fail_at(n, key_name(key), " must be finite, got ", value);
    return value;
  }

  std::optional<std::int64_t> optional_integer(const char* key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    if (!n->is_integer())
      fail_at(n, key_name(key), " must be a whole number (an integer), got ", type_name(*n));
    return n->as_integer()->get();
  }

  std::string string(const char* key, const char* meaning) const {
    if (!has(key)) missing(key, meaning);
    return *optional_string(key);
  }

  std::optional<std::string> optional_string(const char* key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    if (!n->is_string()) fail_at(n, key_name(key), " must be a string, got ", type_name(*n));
    return n->as_string()->get();
  }

  std::optional<Eigen::VectorXd> optional_numbers(const char* key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    const toml::array* array = n->as_array();
    if (!array) fail_at(n, key_name(key), " must be an array of numbers, got ", type_name(*n));
    Eigen::VectorXd values(static_cast<Eigen::Index>(array->size()));
    for (size_t i = 0; i < array->size(); ++i) {
      const toml::node& item = (*array)[i];
      if (!item.is_number())
        fail_at(n, key_name(key), " must be an array of numbers, but entry ", i + 1, " is ",
                type_name(item));
      values[static_cast<Eigen::Index>(i)] = as_double(item);
      if (!std::isfinite(values[static_cast<Eigen::Index>(i)]))
        fail_at(n, key_name(key), " entry ", i + 1, " must be finite");
    }
    if (values.size() == 0) fail_at(n, key_name(key), " must not be empty");
    return values;
  }

  const toml::table* optional_table(const char* key) const {
    const toml::node* n = node(key);
    if (!n) return nullptr;
    if (!n->is_table())
      fail_at(n, key_name(key), " must be a table (a [", key, "] section), got ", type_name(*n));
    return n->as_table();
  }

  const toml::table& required_table(const char* key, const char* meaning) const {
    const toml::table* t = optional_table(key);
    if (!t) fail_at(nullptr, "the file has no [", key, "] section (", meaning, ")");
    return *t;
  }

 private:
  std::string where() const { return label_.empty() ? "at the top level" : "in " + label_; }

  const toml::table& table_;
  std::string label_;
  const std::string& source_;
  std::vector<std::string> allowed_;
};

std::string resolve(const std::string& path, const std::string& base_dir) {
  const std::filesystem::path p(path);
  if (p.is_absolute() || base_dir.empty()) return p.lexically_normal().string();
  return (std::filesystem::path(base_dir) / p).lexically_normal().string();
}

// [start], [end] or a [[via]] table: exactly one of q, position, position_cm, position_mm, and
// an IK reference only for a Cartesian point.
TaskPoint read_point(const Section& s) {
  static const std::pair<const char*, double> kPositions[] = {
      {"position", 1.0}, {"position_cm", 0.01}, {"position_mm", 0.001}};
  TaskPoint point;
  std::vector<std::string> given;
  point.q = s.optional_numbers("q");
  if (point.q) given.push_back("q");
  for (const auto& [key, scale] : kPositions) {
    const std::optional<Eigen::VectorXd> p = s.optional_numbers(key);
    if (!p) continue;
    given.push_back(key);
    if (p->size() != 3)
      s.fail_at(s.node(key), s.key_name(key), " must have 3 entries (x, y, z), got ", p->size());
    point.position = *p * scale;
  }
  if (given.size() != 1) {
    const std::string found =
        given.empty() ? "none of them" : "both " + given[0] + " and " + given[1];
    s.fail_at(given.empty() ? nullptr : s.node(given[1].c_str()), s.label(),
              " must give exactly one of q (joint space, rad or m), position (m), position_cm "
              "or position_mm (Cartesian); it gives ",
              found);
  }
  point.reference = s.optional_numbers("reference");
  if (point.reference && point.q)
    s.fail_at(s.node("reference"), s.key_name("reference"),
              " is the inverse-kinematics reference of a Cartesian point, but ", s.label(),
              " is given in joint space (q)");
  return point;
}

const std::vector<std::string> kPointKeys = {"q", "position", "position_cm", "position_mm",
                                             "reference"};

constexpr double kRadiansPerDegree = 3.14159265358979323846 / 180.0;

// A spread: one sd for the three axes, or three (x, y, z). `scale` converts to SI units.
std::optional<Eigen::Vector3d> read_spread(const Section& s, const char* key, double scale) {
  const toml::node* n = s.node(key);
  if (!n) return std::nullopt;
  Eigen::Vector3d sd;
  if (n->is_number()) {
    sd.setConstant(*s.optional_number(key));
  } else {
    if (!n->is_array())
      s.fail_at(n, s.key_name(key), " must be a number (the sd of every axis) or an array of 3 "
                "(x, y, z), got ", type_name(*n));
    const Eigen::VectorXd values = *s.optional_numbers(key);
    if (values.size() != 3)
      s.fail_at(n, s.key_name(key), " must have 3 entries (x, y, z) or be one number, got ",
                values.size());
    sd = values;
  }
  for (int a = 0; a < 3; ++a)
    if (sd[a] < 0.0) s.fail_at(n, s.key_name(key), " must be >= 0 (a standard deviation), got ",
                               sd[a]);
  return sd * scale;
}

// An array of 3 numbers (x, y, z), converted by `scale`.
std::optional<Eigen::Vector3d> read_vector3(const Section& s, const char* key, double scale) {
  const std::optional<Eigen::VectorXd> values = s.optional_numbers(key);
  if (!values) return std::nullopt;
  if (values->size() != 3)
    s.fail_at(s.node(key), s.key_name(key), " must have 3 entries, got ", values->size());
  return Eigen::Vector3d(*values * scale);
}

// [robot.actual]: the robot that executes the roll-outs, as calibration errors of the model.
// Each kind either given or drawn; sizes are checked when the task is built (Task), which knows
// the chain.
CalibrationSpec read_actual_robot(const Section& s) {
  const std::pair<const char*, const char*> kinds[] = {{"joint_offsets_deg", "joint_offset_sd_deg"},
                                                       {"link_offsets_mm", "link_offset_sd_mm"},
                                                       {"base_offset_mm", "base_offset_sd_mm"},
                                                       {"base_rpy_deg", "base_rotation_sd_deg"}};
  for (const auto& [given, drawn] : kinds)
    if (s.has(given) && s.has(drawn))
      s.fail_at(s.node(drawn), "[robot.actual] gives both ", given, " (given values) and ", drawn,
                " (values drawn from N(0, sd^2)); give one of them");
  CalibrationSpec spec;
  spec.joint_offsets = s.optional_numbers("joint_offsets_deg");
  if (spec.joint_offsets) *spec.joint_offsets *= kRadiansPerDegree;
  if (const auto sd = s.optional_number("joint_offset_sd_deg")) {
    if (*sd < 0.0)
      s.fail_at(s.node("joint_offset_sd_deg"), "[robot.actual] joint_offset_sd_deg must be >= 0 "
                "(a standard deviation), got ", *sd);
    spec.joint_offset_sd = *sd * kRadiansPerDegree;
  }
  if (const toml::node* n = s.node("link_offsets_mm")) {
    const toml::array* rows = n->as_array();
    const char* what = "[robot.actual] link_offsets_mm must be a list of [x, y, z] offsets in mm, "
                       "one per link after the base; ";
    if (!rows) s.fail_at(n, what, "got ", type_name(*n));
    if (rows->empty()) s.fail_at(n, what, "it is empty");
    std::vector<Eigen::Vector3d> offsets;
    for (size_t i = 0; i < rows->size(); ++i) {
      const toml::array* row = (*rows)[i].as_array();
      if (!row || row->size() != 3) s.fail_at(n, what, "entry ", i + 1, " is not [x, y, z]");
      Eigen::Vector3d offset;
      for (size_t a = 0; a < 3; ++a) {
        const toml::node& item = (*row)[a];
        if (!item.is_number() || !std::isfinite(as_double(item)))
          s.fail_at(n, what, "entry ", i + 1, " has a value that is not a finite number");
        offset[static_cast<Eigen::Index>(a)] = as_double(item) * 1e-3;
      }
      offsets.push_back(offset);
    }
    spec.segment_offsets = std::move(offsets);
  }
  if (const auto sd = read_spread(s, "link_offset_sd_mm", 1e-3)) spec.segment_offset_sd = *sd;
  spec.base_translation = read_vector3(s, "base_offset_mm", 1e-3);
  if (const auto sd = read_spread(s, "base_offset_sd_mm", 1e-3)) spec.base_translation_sd = *sd;
  spec.base_rpy = read_vector3(s, "base_rpy_deg", kRadiansPerDegree);
  if (const auto sd = read_spread(s, "base_rotation_sd_deg", kRadiansPerDegree))
    spec.base_rpy_sd = *sd;
  if (const auto seed = s.optional_integer("seed")) {
    if (*seed < 0)
      s.fail_at(s.node("seed"), "[robot.actual] seed must be >= 0, got ", *seed);
    spec.seed = static_cast<std::uint64_t>(*seed);
  }
  return spec;
}

}  // namespace

bool is_valid_task_name(const std::string& name) {
  if (name.empty() || name.size() > static_cast<size_t>(kMaxTaskNameLength) || name[0] == '.')
    return false;
  // ASCII only, not std::isalnum: that depends on the locale, and a name must mean the same
  // folder on every machine.
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '-' || c == '_' || c == '.';
  });
}

std::string cost_space_name(CostSpace space) {
  return space == CostSpace::kTask ? "task" : "joint";
}

std::string warm_start_name(WarmStart start) {
  switch (start) {
    case WarmStart::kModel:
      return "model";
    case WarmStart::kKinematic:
      return "kinematic";
    default:
      return "demonstration";
  }
}

TaskConfig parse_task_toml(const std::string& text, const std::string& base_dir,
                           const std::string& source) {
  toml::table document;
  try {
    document = toml::parse(text, source);
  } catch (const toml::parse_error& error) {
    fail(source, ":", error.source().begin.line, ":", error.source().begin.column,
         ": TOML syntax error: ", error.description());
  }

  TaskConfig config;
  config.source = source;
  config.base_dir = base_dir;

  // The format and its version come first: a file of another kind or version should be named
  // as such, not reported as a list of unknown keys.
  {
    const toml::node* format = document.get("format");
    const std::string hint = std::string("format = \"") + kTaskFormat + "\"";
    if (!format) fail(source, ": the file is missing the key 'format' (", hint, ")");
    if (!format->is_string() || format->as_string()->get() != kTaskFormat)
      fail(source, ":", format->source().begin.line, ": format must be \"", kTaskFormat,
           "\" for a pi2kcca task file, got ",
           format->is_string() ? "\"" + format->as_string()->get() + "\"" : type_name(*format));
    const toml::node* version = document.get("format_version");
    if (!version)
      fail(source,
           ": the file is missing the key 'format_version' (format_version = ", kTaskFormatVersion,
           ")");
    if (!version->is_integer())
      fail(source, ":", version->source().begin.line, ": format_version must be an integer ",
           "(format_version = ", kTaskFormatVersion, "), got ", type_name(*version));
    if (version->as_integer()->get() != kTaskFormatVersion)
      fail(source, ":", version->source().begin.line, ": format_version ",
           version->as_integer()->get(), " is not supported: this pi2kcca reads task files of ",
           "format_version = ", kTaskFormatVersion);
  }

  const Section top(document, "", source,
                    {"format", "format_version", "name", "description", "robot", "movement",
                     "start", "end", "via", "cost", "success", "demonstration", "dmp",
                     "learning"});
  config.name = top.optional_string("name").value_or("");
  // The name names the folders results go to: "../x" or "a/b" would write outside or below
  // them (issue 27), so it is checked here, once, for both languages.
  if (top.has("name") && !is_valid_task_name(config.name))
    top.fail_at(top.node("name"), "name \"", config.name, "\" is not a valid task name: ",
                "expected ", kTaskNameRule);
  config.description = top.optional_string("description").value_or("");
  if (config.description.find('\n') != std::string::npos)
    top.fail_at(top.node("description"), "description must be one line");

  {  // [robot]
    const Section s(top.required_table("robot", "the robot and its chain"), "[robot]", source,
                    {"builtin", "urdf", "base_link", "tip_link", "fixed_joints", "actual"});
    const std::optional<std::string> builtin = s.optional_string("builtin");
    const std::optional<std::string> urdf = s.optional_string("urdf");
    if (builtin.has_value() == urdf.has_value())
      s.fail_at(builtin ? s.node("urdf") : nullptr,
                "[robot] must give exactly one of builtin (a built-in robot: ",
                join_names(builtin_robot_names()), ") and urdf (a URDF file); it gives ",
                builtin ? "both" : "neither");
    if (builtin) {
      const std::vector<std::string> names = builtin_robot_names();
      if (std::find(names.begin(), names.end(), *builtin) == names.end())
        s.fail_at(s.node("builtin"), "[robot] builtin: unknown built-in robot '", *builtin,
                  "'; the built-in robots are: ", join_names(names),
                  " (or give urdf = \"path/to/robot.urdf\")");
      config.builtin_robot = *builtin;
    } else {
      config.urdf_path = resolve(*urdf, base_dir);
    }
    config.base_link = s.string("base_link", "the link the chain starts at, e.g. \"base\"");
    config.tip_link = s.string("tip_link", "the end-effector link, e.g. \"right_hand\"");
    if (const toml::table* fixed = s.optional_table("fixed_joints")) {
      for (auto&& [key, value] : *fixed) {
        if (!value.is_number())
          s.fail_at(&value, "[robot] fixed_joints.", key.str(),
                    " must be a number (the value the joint is locked at, rad or m), got ",
                    type_name(value));
        config.fixed_joints[std::string(key.str())] = as_double(value);
      }
    }
    if (const toml::table* actual = s.optional_table("actual"))
      config.actual_robot = read_actual_robot(
          Section(*actual, "[robot.actual]", source,
                  {"joint_offsets_deg", "joint_offset_sd_deg", "link_offsets_mm",
                   "link_offset_sd_mm", "base_offset_mm", "base_offset_sd_mm", "base_rpy_deg",
                   "base_rotation_sd_deg", "seed"}));
  }

  std::optional<TimeGrid> grid;
  {  // [movement]
    const Section s(top.required_table("movement", "duration and dt"), "[movement]", source,
                    {"duration", "dt"});
    config.duration = s.number("duration", "the movement's duration, s");
    config.dt = s.number("dt", "the time step, s");
    try {
      grid.emplace(config.duration, config.dt);
    } catch (const std::invalid_argument& error) {
      s.fail_at(nullptr, "[movement]: ", error.what());
    }
    if (grid->n_steps() - 1 > kMaxTaskSteps)
      s.fail_at(s.node("duration"), "[movement] duration / dt = ", grid->n_steps() - 1,
                " steps is more than the ", kMaxTaskSteps, " a task supports (duration ",
                config.duration, " s, dt ", config.dt, " s)");
  }

  config.start = read_point(Section(top.required_table("start", "where the movement starts"),
                                    "[start]", source, kPointKeys));
  config.end = read_point(
      Section(top.required_table("end", "where the movement ends"), "[end]", source, kPointKeys));

  if (const toml::table* cost = top.optional_table("cost")) {
    const Section s(*cost, "[cost]", source,
                    {"space", "acceleration", "forcing", "via", "end", "orientation",
                     "end_velocity", "joint_limits", "velocity_limits"});
    if (const std::optional<std::string> space = s.optional_string("space")) {
      if (*space == "joint") {
        config.cost_space = CostSpace::kJoint;
      } else if (*space == "task") {
        config.cost_space = CostSpace::kTask;
      } else {
        s.fail_at(s.node("space"), "[cost] space must be \"joint\" (Eq. (17) on joint-space "
                  "via points) or \"task\" (via and end points for the tool), got \"", *space,
                  "\"");
      }
    }
    const bool task = config.cost_space == CostSpace::kTask;
    TaskSpaceWeights& t = config.task_weights;
    const std::pair<const char*, double*> weights[] = {
        {"acceleration", task ? &t.acceleration : &config.weights.acceleration},
        {"forcing", task ? &t.forcing : &config.weights.forcing},
        {"via", task ? &t.via : &config.weights.via},
        {"end", task ? &t.end : &config.weights.end},
        {"orientation", task ? &t.orientation : nullptr},
        {"end_velocity", task ? &t.end_velocity : nullptr},
        {"joint_limits", task ? &t.joint_limits : nullptr},
        {"velocity_limits", task ? &t.velocity_limits : nullptr}};
    for (const auto& [key, target] : weights) {
      const std::optional<double> value = s.optional_number(key);
      if (!value) continue;
      if (!target)
        s.fail_at(s.node(key), s.key_name(key), " is a weight of the task-space cost; this task "
                  "uses Eq. (17) in joint space (set space = \"task\" to use it)");
      if (*value < 0.0) s.fail_at(s.node(key), s.key_name(key), " must be >= 0, got ", *value);
      *target = *value;
    }
  }

  if (const toml::table* success = top.optional_table("success")) {
    const Section s(*success, "[success]", source, {"via_mm", "end_mm", "orientation_deg"});
    for (const auto& [key, target] :
         {std::pair{"via_mm", &config.tolerances.via_mm},
          std::pair{"end_mm", &config.tolerances.end_mm},
          std::pair{"orientation_deg", &config.tolerances.orientation_deg}}) {
      const std::optional<double> value = s.optional_number(key);
      if (!value) continue;
      if (*value <= 0.0) s.fail_at(s.node(key), s.key_name(key), " must be > 0, got ", *value);
      *target = *value;
    }
  }

  if (const toml::node* via = top.node("via")) {
    const toml::array* list = via->as_array();
    if (!list || !list->is_array_of_tables())
      top.fail_at(via, "via must be a list of via points, each written as a [[via]] table, got ",
                  type_name(*via));
    std::vector<std::string> keys = kPointKeys;
    keys.insert(keys.begin(), "time");
    keys.push_back("rpy");
    for (size_t v = 0; v < list->size(); ++v) {
      const Section s(*(*list)[v].as_table(), "[[via]] " + std::to_string(v + 1), source, keys);
      TaskViaSpec spec;
      spec.time = s.number("time", "when the movement should pass the point, s");
      try {
        grid->index_of(spec.time, (s.label() + " time").c_str());
      } catch (const std::invalid_argument& error) {
        s.fail_at(s.node("time"), error.what());
      }
      if (!config.via.empty() && spec.time <= config.via.back().time)
        s.fail_at(s.node("time"), "via points must be listed in time order: ", s.label(), " at ",
                  spec.time, " s comes after [[via]] ", v, " at ", config.via.back().time, " s");
      spec.point = read_point(s);
      if (const std::optional<Eigen::VectorXd> rpy = s.optional_numbers("rpy")) {
        if (rpy->size() != 3)
          s.fail_at(s.node("rpy"), s.key_name("rpy"), " must have 3 entries (roll, pitch, yaw, "
                    "rad), got ", rpy->size());
        if (config.cost_space != CostSpace::kTask)
          s.fail_at(s.node("rpy"), s.key_name("rpy"), " (the tool's orientation) is used only "
                    "by the task-space cost; set [cost] space = \"task\"");
        if (spec.point.q)
          s.fail_at(s.node("rpy"), s.key_name("rpy"), " needs a Cartesian point (position, "
                    "position_cm or position_mm), but ", s.label(), " is given in joint space (q)");
        spec.point.rotation = rotation_from_rpy(*rpy);
      }
      config.via.push_back(std::move(spec));
    }
  }

  if (const toml::table* demo = top.optional_table("demonstration")) {
    const Section s(*demo, "[demonstration]", source, {"type", "path"});
    const std::string type =
        s.string("type", "\"minimum_jerk\", or \"csv\" with a path to a recording");
    const std::optional<std::string> path = s.optional_string("path");
    if (type == "minimum_jerk") {
      if (path)
        s.fail_at(s.node("path"),
                  "[demonstration] path is only for type = \"csv\", but the "
                  "type is \"minimum_jerk\"");
      config.demonstration = DemonstrationKind::kMinimumJerk;
    } else if (type == "csv") {
      if (!path) s.missing("path", "the recorded CSV: a time column and one column per joint");
      config.demonstration = DemonstrationKind::kCsv;
      config.demonstration_path = resolve(*path, base_dir);
    } else {
      s.fail_at(s.node("type"), "[demonstration] type must be \"minimum_jerk\" or \"csv\", got \"",
                type, "\"");
    }
  }

  if (const toml::table* dmp = top.optional_table("dmp")) {
    const Section s(*dmp, "[dmp]", source,
                    {"n_basis", "alpha_y", "beta_y", "alpha_x", "basis_overlap", "fit"});
    if (const auto n = s.optional_integer("n_basis")) {
      if (*n < 2 || *n > kMaxTaskBasis)
        s.fail_at(s.node("n_basis"), "[dmp] n_basis must be in [2, ", kMaxTaskBasis, "], got ",
                  *n);
      config.dmp.n_basis = static_cast<int>(*n);
      const double work = static_cast<double>(grid->n_steps()) * *n * *n;
      if (work > kMaxTaskFitWork)
        s.fail_at(s.node("n_basis"), "[dmp] n_basis = ", *n, " on ", grid->n_steps(),
                  " time steps is too much to fit (steps x n_basis^2 = ", work, ", at most ",
                  kMaxTaskFitWork, "): use fewer basis functions or a coarser dt");
    }
    // The bounds of Dmp::validate (dmp.cpp), checked here too so that the message points at
    // the key: gains up to 1e6 and alpha_x up to 100 keep every roll-out finite.
    const auto bounded = [&s](const char* key, double upper) {
      const std::optional<double> value = s.optional_number(key);
      if (value && !(*value > 0.0 && *value <= upper))
        s.fail_at(s.node(key), s.key_name(key), " must be in (0, ", upper, "], got ", *value);
      return value;
    };
    if (const auto v = bounded("alpha_y", 1e6)) config.dmp.alpha_y = *v;
    if (const auto v = bounded("beta_y", 1e6)) config.dmp.beta_y = *v;
    if (const auto v = bounded("alpha_x", 100.0)) config.dmp.alpha_x = *v;
    if (const auto v = s.optional_number("basis_overlap")) {
      if (*v <= 0.0 || *v >= 1.0)
        s.fail_at(s.node("basis_overlap"), "[dmp] basis_overlap must be in (0, 1), got ", *v);
      config.dmp.basis_overlap = *v;
    }
    if (const auto fit = s.optional_string("fit")) {
      if (*fit == "least_squares") {
        config.fit_method = FitMethod::kLeastSquares;
      } else if (*fit == "lwr") {
        config.fit_method = FitMethod::kLocallyWeighted;
      } else {
        s.fail_at(s.node("fit"), "[dmp] fit must be \"least_squares\" or \"lwr\", got \"", *fit,
                  "\"");
      }
    }
  }

  {  // [learning]
    const Section s(top.required_table("learning", "iterations, repeats and exploration"),
                    "[learning]", source, {"iterations", "repeats", "exploration", "warm_start"});
    for (const auto& [key, target] :
         {std::pair{"iterations", &config.iterations}, std::pair{"repeats", &config.repeats}}) {
      const auto value = s.optional_integer(key);
      if (!value) continue;
      if (*value < 1 || *value > 1000000)
        s.fail_at(s.node(key), s.key_name(key), " must be in [1, 1000000], got ", *value);
      *target = static_cast<int>(*value);
    }
    config.exploration = s.number("exploration",
                                  "lambda_init, the initial exploration covariance per basis "
                                  "function");
    if (!(config.exploration > 0.0 && config.exploration <= kMaxExploration))
      s.fail_at(s.node("exploration"), "[learning] exploration must be in (0, ",
                kMaxExploration, "] (a variance of the forcing-term weights), got ",
                config.exploration);
    if (const auto start = s.optional_string("warm_start")) {
      if (*start == "demonstration") {
        config.warm_start = WarmStart::kDemonstration;
      } else if (*start == "model") {
        config.warm_start = WarmStart::kModel;
      } else if (*start == "kinematic") {
        config.warm_start = WarmStart::kKinematic;
      } else {
        s.fail_at(s.node("warm_start"), "[learning] warm_start must be \"demonstration\" (the "
                  "DMP fitted to the demonstration), \"model\" (the optimum of the task's cost "
                  "on the planning model) or \"kinematic\" (IK at the via times and a "
                  "minimum-jerk path through them), got \"", *start, "\"");
      }
    }
  }

  // A robot beside the model changes the tool's positions, not the commanded joints: the
  // joint-space cost of Eq. (17) would be the same on it, and learning would have nothing to
  // correct.
  if (config.actual_robot && config.cost_space != CostSpace::kTask) {
    const toml::node* actual = document.at_path("robot.actual").node();
    top.fail_at(actual, "[robot.actual] (a robot that differs from the model) needs the "
                "task-space cost, [cost] space = \"task\": this task's cost is Eq. (17) on "
                "joint configurations, which calibration errors do not change");
  }
  return config;
}

}  // namespace pi2kcca
