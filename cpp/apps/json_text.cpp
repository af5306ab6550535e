#include "json_text.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace pi2kcca::demo {

std::string python_repr(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  // The shortest digits that read back to x (std::to_chars without a precision, as Python's
  // repr since 3.1), taken from the scientific form d.ddde[+-]XX.
  char buffer[64];
  const auto end =
      std::to_chars(buffer, buffer + sizeof buffer, x, std::chars_format::scientific).ptr;
  const std::string text(buffer, end);
  const bool negative = text[0] == '-';
  const std::size_t e = text.find('e');
  std::string digits;
  for (std::size_t i = negative; i < e; ++i)
    if (text[i] != '.') digits += text[i];
  const int exponent = std::stoi(text.substr(e + 1));  // x = d.ddd * 10^exponent
  // Python's float_repr_style 'short' (format_float_short, mode 'r'): the exponent form when
  // x < 1e-4 or x >= 1e16, i.e. exponent < -4 or exponent >= 16; positional otherwise.
  std::string out = negative ? "-" : "";
  const int n = static_cast<int>(digits.size());
  if (exponent < -4 || exponent >= 16) {
    out += digits[0];
    if (n > 1) out += "." + digits.substr(1);
    char tail[16];
    std::snprintf(tail, sizeof tail, "e%c%02d", exponent < 0 ? '-' : '+', std::abs(exponent));
    return out + tail;
  }
  const int point = exponent + 1;  // digits before the decimal point
  if (point <= 0) return out + "0." + std::string(-point, '0') + digits;
  if (point < n) return out + digits.substr(0, point) + "." + digits.substr(point);
  return out + digits + std::string(point - n, '0') + ".0";
}

std::string json_float(double x, FloatStyle style) {
  if (!std::isfinite(x)) return "null";
  if (style == FloatStyle::kRepr) return python_repr(x);
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", x);
  // "%.17g" writes 100.0 as "100": JSON would read that back as an integer.
  if (std::strpbrk(buffer, ".e") == nullptr) std::strcat(buffer, ".0");
  return buffer;
}

namespace {

void append_escape(std::string& out, unsigned code) {
  char escape[8];
  std::snprintf(escape, sizeof escape, "\\u%04x", code);
  out += escape;
}

// The code point of the UTF-8 sequence at text[i] (advancing i past it); a byte that does not
// start a valid sequence stands for itself (U+0080 .. U+00FF), as Latin-1.
unsigned next_code_point(const std::string& text, std::size_t& i) {
  const auto byte = [&](std::size_t k) -> unsigned { return static_cast<unsigned char>(text[k]); };
  const unsigned lead = byte(i);
  const int extra = lead >= 0xf0 && lead < 0xf5   ? 3
                    : lead >= 0xe0 && lead < 0xf0 ? 2
                    : lead >= 0xc2 && lead < 0xe0 ? 1
                                                  : 0;
  if (extra == 0 || i + extra >= text.size()) return byte(i++);
  unsigned code = lead & (0x3fu >> extra);
  for (int k = 1; k <= extra; ++k) {
    if ((byte(i + k) & 0xc0) != 0x80) return byte(i++);
    code = (code << 6) | (byte(i + k) & 0x3f);
  }
  i += extra + 1;
  return code;
}

}  // namespace

std::string json_string(const std::string& text) {
  std::string out = "\"";
  for (std::size_t i = 0; i < text.size();) {
    const char c = text[i];
    switch (c) {
      case '"': out += "\\\""; ++i; continue;
      case '\\': out += "\\\\"; ++i; continue;
      case '\n': out += "\\n"; ++i; continue;
      case '\r': out += "\\r"; ++i; continue;
      case '\t': out += "\\t"; ++i; continue;
      case '\b': out += "\\b"; ++i; continue;
      case '\f': out += "\\f"; ++i; continue;
      default: break;
    }
    if (c >= ' ' && c <= '~') {
      out += c;
      ++i;
      continue;
    }
    const unsigned code = next_code_point(text, i);
    if (code > 0xffff) {  // a surrogate pair, as json.dumps writes it
      append_escape(out, 0xd800 + ((code - 0x10000) >> 10));
      append_escape(out, 0xdc00 + ((code - 0x10000) & 0x3ff));
    } else {
      append_escape(out, code);
    }
  }
  return out + "\"";
}

namespace {

void dump_into(const nlohmann::ordered_json& value, FloatStyle style, std::string& out) {
  using Type = nlohmann::ordered_json::value_t;
  switch (value.type()) {
    case Type::null: out += "null"; break;
    case Type::boolean: out += value.get<bool>() ? "true" : "false"; break;
    case Type::number_integer: out += std::to_string(value.get<std::int64_t>()); break;
    case Type::number_unsigned: out += std::to_string(value.get<std::uint64_t>()); break;
    case Type::number_float: out += json_float(value.get<double>(), style); break;
    case Type::string: out += json_string(value.get_ref<const std::string&>()); break;
    case Type::array: {
      out += '[';
      bool first = true;
      for (const auto& item : value) {
        if (!first) out += ", ";
        first = false;
        dump_into(item, style, out);
      }
      out += ']';
      break;
    }
    case Type::object: {
      out += '{';
      bool first = true;
      for (const auto& item : value.items()) {
        if (!first) out += ", ";
        first = false;
        out += json_string(item.key()) + ": ";
        dump_into(item.value(), style, out);
      }
      out += '}';
      break;
    }
    default:  // binary and discarded values: the demo's documents have none
      throw std::logic_error("dump: a JSON value of an unexpected type");
  }
}

}  // namespace

std::string dump(const nlohmann::ordered_json& value, FloatStyle style) {
  std::string out;
  dump_into(value, style, out);
  return out;
}

}  // namespace pi2kcca::demo
