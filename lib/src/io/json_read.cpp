#include "partface/io/json_read.hpp"

#include <limits>

#include "partface/core/error.hpp"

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

}  // namespace partface::io
