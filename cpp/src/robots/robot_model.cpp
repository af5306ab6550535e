#include "pi2kcca/robots/robot_model.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <limits>
#include <mutex>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/files.hpp"
#include "pi2kcca/robots/urdf_to_kdl.hpp"

namespace pi2kcca {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// urdfdom reports what is wrong with a document only through console_bridge, on the console.
// While parsing, this handler collects those messages instead, so that the exception can say
// what the problem is.
class CollectMessages : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors.push_back(text);
  }
  std::vector<std::string> errors;
};

// Installs a CollectMessages handler for its lifetime. console_bridge's handler is global, so
// parses are serialised.
class CollectUrdfdomErrors {
 public:
  CollectUrdfdomErrors() : lock_(mutex()), level_(console_bridge::getLogLevel()) {
    console_bridge::useOutputHandler(&handler_);
    console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  }
  ~CollectUrdfdomErrors() {
    console_bridge::setLogLevel(level_);
    console_bridge::restorePreviousOutputHandler();
  }
  CollectUrdfdomErrors(const CollectUrdfdomErrors&) = delete;
  CollectUrdfdomErrors& operator=(const CollectUrdfdomErrors&) = delete;

  std::vector<std::string>& errors() { return handler_.errors; }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  console_bridge::LogLevel level_;
  CollectMessages handler_;
};

std::string type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

JointInfo describe(const urdf::Joint& joint) {
  JointInfo info;
  info.name = joint.name;
  info.type = type_name(joint.type);
  info.parent_link = joint.parent_link_name;
  info.child_link = joint.child_link_name;
  info.mimic = joint.mimic != nullptr;
  info.velocity = joint.limits ? joint.limits->velocity : kInfinity;
  if (joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::PRISMATIC) {
    // urdfdom refuses a revolute or prismatic joint without <limit>, so limits is set here.
    info.lower = joint.limits->lower;
    info.upper = joint.limits->upper;
    require(std::isfinite(info.lower) && std::isfinite(info.upper) && info.lower <= info.upper,
            "joint '", joint.name, "' has invalid limits [", info.lower, ", ", info.upper,
            "]: expected finite lower <= upper (a ", joint.type == urdf::Joint::REVOLUTE ?
            "revolute" : "prismatic", " joint needs both; use type \"continuous\" for a "
            "revolute joint without limits)");
  } else if (joint.type == urdf::Joint::CONTINUOUS) {
    info.lower = -kInfinity;
    info.upper = kInfinity;
  }
  require(!(info.velocity < 0.0), "joint '", joint.name, "' has a negative velocity limit ",
          info.velocity);
  return info;
}

// The offset of the first byte that is not part of well-formed UTF-8, or npos. urdfdom (through
// TinyXML) does not check the encoding, and names that are not UTF-8 could not be handed to
// Python (UnicodeDecodeError on robot.link_names).
size_t invalid_utf8_offset(const std::string& text) {
  size_t i = 0;
  while (i < text.size()) {
    const auto byte = static_cast<unsigned char>(text[i]);
    size_t length = 0;
    unsigned int code = 0;
    if (byte < 0x80) {
      ++i;
      continue;
    } else if (byte >= 0xC2 && byte <= 0xDF) {
      length = 2, code = byte & 0x1F;
    } else if (byte >= 0xE0 && byte <= 0xEF) {
      length = 3, code = byte & 0x0F;
    } else if (byte >= 0xF0 && byte <= 0xF4) {
      length = 4, code = byte & 0x07;
    } else {
      return i;
    }
    if (i + length > text.size()) return i;
    for (size_t k = 1; k < length; ++k) {
      const auto next = static_cast<unsigned char>(text[i + k]);
      if ((next & 0xC0) != 0x80) return i;
      code = (code << 6) | (next & 0x3F);
    }
    // Overlong forms, UTF-16 surrogates and code points beyond U+10FFFF.
    if ((length == 3 && code < 0x800) || (length == 4 && code < 0x10000) ||
        (code >= 0xD800 && code <= 0xDFFF) || code > 0x10FFFF)
      return i;
    i += length;
  }
  return std::string::npos;
}

// Elements nested deeper than this are refused before urdfdom sees the document: TinyXML parses
// them recursively, so 5,000 levels (55 kB) overflowed a thread's 1 MiB stack and 20,000 levels
// took minutes. A URDF nests four levels (robot, link, visual, geometry, box: five).
constexpr int kMaxXmlDepth = 100;

struct XmlShape {
  std::vector<std::string> roots;  // the names of the top-level elements, in order
};

bool is_name_start(char c) {
  return std::isalpha(static_cast<unsigned char>(c)) || c == '_' || c == ':' ||
         static_cast<unsigned char>(c) >= 0x80;
}

// One linear pass over the markup: comments, CDATA, processing instructions and declarations
// are skipped whole, attribute values in quotes are skipped inside tags. Only the nesting and the
// top-level elements are found; urdfdom checks everything else. Throws if elements nest deeper
// than kMaxXmlDepth.
XmlShape scan_xml(const std::string& text) {
  XmlShape shape;
  int depth = 0;
  const auto skip_past = [&text](size_t from, const char* end) {
    const size_t at = text.find(end, from);
    return at == std::string::npos ? text.size() : at + std::strlen(end);
  };
  size_t i = 0;
  while ((i = text.find('<', i)) != std::string::npos) {
    if (text.compare(i, 4, "<!--") == 0) {
      i = skip_past(i + 4, "-->");
    } else if (text.compare(i, 9, "<![CDATA[") == 0) {
      i = skip_past(i + 9, "]]>");
    } else if (text.compare(i, 2, "<?") == 0) {
      i = skip_past(i + 2, "?>");
    } else if (text.compare(i, 2, "<!") == 0) {  // <!DOCTYPE ... [ ... ]>
      int brackets = 0;
      for (i += 2; i < text.size(); ++i) {
        if (text[i] == '[') ++brackets;
        else if (text[i] == ']') --brackets;
        else if (text[i] == '>' && brackets <= 0) break;
      }
      ++i;
    } else if (text.compare(i, 2, "</") == 0) {
      --depth;
      i = skip_past(i + 2, ">");
    } else if (i + 1 < text.size() && is_name_start(text[i + 1])) {
      size_t end = i + 1;
      while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end])) &&
             text[end] != '>' && text[end] != '/')
        ++end;
      if (depth <= 0) shape.roots.push_back(text.substr(i + 1, end - i - 1));
      char quote = 0;
      for (; end < text.size(); ++end) {
        if (quote) {
          if (text[end] == quote) quote = 0;
        } else if (text[end] == '"' || text[end] == '\'') {
          quote = text[end];
        } else if (text[end] == '>') {
          break;
        }
      }
      const bool empty_element = end < text.size() && text[end - 1] == '/';
      if (depth + 1 > kMaxXmlDepth)
        fail("could not parse URDF: elements are nested more than ", kMaxXmlDepth,
             " levels deep (at byte ", i, "); a URDF needs about 5");
      if (!empty_element) ++depth;
      i = end + 1;
    } else {
      ++i;  // a '<' that starts no markup: TinyXML reports it
    }
  }
  return shape;
}

}  // namespace

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "" : ", ") + name;
  return out;
}

RobotModel RobotModel::from_urdf_string(const std::string& urdf) {
  const size_t bad_byte = invalid_utf8_offset(urdf);
  if (bad_byte != std::string::npos)
    fail("could not parse URDF: the document is not valid UTF-8 (byte ", bad_byte, " of ",
         urdf.size(), ")");
  if (urdf.find_first_not_of(" \t\r\n") == std::string::npos)
    fail("could not parse URDF: the document is empty");
  const XmlShape shape = scan_xml(urdf);
  // TinyXML reads plain text, JSON or TOML as an empty document ("Error document empty").
  if (shape.roots.empty())
    fail("could not parse URDF: the text is not XML (it has no element; a URDF is one <robot> "
         "element)");
  // TinyXML stops after the first top-level element, and urdfdom reads only that one: a second
  // <robot> would be silently ignored.
  if (shape.roots.size() > 1) {
    std::string names;
    for (const std::string& name : shape.roots) names += (names.empty() ? "<" : ", <") + name + ">";
    fail("could not parse URDF: the document has ", shape.roots.size(), " top-level elements (",
         names, "); a URDF is exactly one <robot> element");
  }
  urdf::ModelInterfaceSharedPtr parsed;
  {
    CollectUrdfdomErrors collect;
    try {
      parsed = urdf::parseURDF(urdf);
    } catch (const std::exception& error) {  // urdfdom throws for some bad numbers
      collect.errors().push_back(error.what());
      parsed.reset();
    }
    if (!parsed) {
      std::string details;
      for (const std::string& error : collect.errors())
        details += (details.empty() ? "" : "; ") + error;
      if (urdf.find_first_not_of(" \t\r\n") == std::string::npos) details = "the document is empty";
      if (details.empty()) details = "urdfdom gave no reason";
      fail("could not parse URDF: ", details);
    }
  }
  // urdfdom's links own their children (shared_ptr): the links of a cycle of joints, refused
  // below, would keep each other alive forever (LeakSanitizer). Cut the ownership on every exit.
  struct CutChildLinks {
    urdf::ModelInterface& parsed;
    ~CutChildLinks() {
      for (auto& named : parsed.links_) named.second->child_links.clear();
    }
  } cut_child_links{*parsed};

  // urdfdom keeps a <mimic> naming a joint the robot does not have.
  for (const auto& [name, joint] : parsed->joints_)
    if (joint->mimic && parsed->joints_.count(joint->mimic->joint_name) == 0)
      fail("could not parse URDF: joint '", name, "' mimics joint '", joint->mimic->joint_name,
           "', which the robot does not have");

  RobotModel model;
  model.name_ = parsed->getName();
  model.root_link_ = parsed->getRoot()->name;
  model.tree_ = urdf_to_kdl_tree(*parsed);
  // The same depth-first order as the converter's, so that names come in a readable order.
  std::vector<urdf::LinkConstSharedPtr> pending{parsed->getRoot()};
  while (!pending.empty()) {
    const urdf::LinkConstSharedPtr link = pending.back();
    pending.pop_back();
    model.link_names_.push_back(link->name);
    if (link->parent_joint) {
      JointInfo info = describe(*link->parent_joint);
      model.joint_names_.push_back(info.name);
      model.joint_by_child_[info.child_link] = info.name;
      model.joints_[info.name] = std::move(info);
    }
    for (auto it = link->child_links.rbegin(); it != link->child_links.rend(); ++it)
      pending.push_back(*it);
  }
  // urdfdom accepts links that a cycle of joints cuts off from the root (b -> c -> b beside the
  // root a): nothing would reach them, so they would silently vanish from the model.
  if (model.link_names_.size() != parsed->links_.size()) {
    std::vector<std::string> unreachable;
    for (const auto& [name, link] : parsed->links_)
      if (!model.has_link(name)) unreachable.push_back(name);
    fail("could not parse URDF: link(s) ", join_names(unreachable),
         " cannot be reached from the root link '", model.root_link_,
         "' (their joints form a cycle)");
  }
  return model;
}

RobotModel RobotModel::from_urdf_file(const std::string& path) {
  // A directory opens and reads as empty, which would be reported as an empty document.
  std::error_code error;
  require(!std::filesystem::is_directory(path, error), "cannot read the URDF file '", path,
          "': it is a directory");
  const std::string text = read_file(path);
  try {
    return from_urdf_string(text);
  } catch (const std::invalid_argument& error) {
    fail(error.what(), " (in '", path, "')");
  }
}

bool RobotModel::has_link(const std::string& link) const {
  return link == root_link_ || joint_by_child_.count(link) > 0;
}

const JointInfo& RobotModel::joint(const std::string& name) const {
  const auto it = joints_.find(name);
  if (it == joints_.end())
    fail("robot '", name_, "' has no joint '", name,
         "'; its joints are: ", join_names(joint_names_));
  return it->second;
}

const JointInfo& RobotModel::joint_to(const std::string& link) const {
  const auto it = joint_by_child_.find(link);
  if (it == joint_by_child_.end()) {
    require(has_link(link), "robot '", name_, "' has no link '", link,
            "'; its links are: ", join_names(link_names_));
    fail("link '", link, "' is the root of robot '", name_, "': no joint leads to it");
  }
  return joints_.at(it->second);
}

std::string RobotModel::parent_link(const std::string& link) const {
  if (link == root_link_) return "";
  return joint_to(link).parent_link;
}

}  // namespace pi2kcca
