#include "partface/io/json_read.hpp"

#include <limits>

#include "partface/base/error.hpp"

namespace partface::io {

int json_int(const nlohmann::json& v, const std::string& field) {
  if (v.is_number_unsigned()) {
    if (v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
      return v.get<int>();
  } else if (v.is_number_integer()) {
    const auto x = v.get<std::int64_t>();
    if (x >= std::numeric_limits<int>::min() && x <= std::numeric_limits<int>::max())
      return static_cast<int>(x);
  } else {
    throw Error("\"" + field + "\" must be an integer, got " + v.dump());
  }
  throw Error("\"" + field + "\" is out of range: " + v.dump());
}

std::vector<int> json_int_array(const nlohmann::json& v, const std::string& field) {
  if (!v.is_array()) throw Error("\"" + field + "\" must be an array of integers");
  std::vector<int> out;
  out.reserve(v.size());
  for (const auto& x : v) out.push_back(json_int(x, field));
  return out;
}

int json_format_version(const nlohmann::json& j, const std::string& format, const std::string& what,
                        int first, int last) {
  if (!j.is_object() || !j.contains("format") || j["format"] != format)
    throw Error("not a PartFace " + what + " (\"format\" must be \"" + format + "\")");
  if (!j.contains("version") || !j["version"].is_number_integer()) throw Error("missing \"version\"");
  const int version = json_int(j["version"], "version");
  if (version < first || version > last) {
    const std::string reads = first == last ? "version " + std::to_string(last)
                                            : std::to_string(first) + " to " + std::to_string(last);
    throw Error("unsupported " + what + " version " + std::to_string(version) + " (this build reads " +
                reads + ")");
  }
  return version;
}

}  // namespace partface::io
