#pragma once
// Checked reads of integers from JSON: nlohmann's get<int>() converts any number (1e40 too, which is
// undefined behaviour), so the readers of the project's formats go through these. Throw partface::Error
// naming the field; the callers prefix the file.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace partface::io {

int json_int(const nlohmann::json& value, const std::string& field);
std::vector<int> json_int_array(const nlohmann::json& value, const std::string& field);

// The envelope every JSON format of the project carries, {"format": FORMAT, "version": N, ...}: checks
// both and returns N, which must lie in [first, last]. `what` names the format in words ("mask file").
// Messages: "not a PartFace mask file ("format" must be "partface-mask")", "missing "version"",
// "unsupported mask file version 3 (this build reads 1 to 2)".
int json_format_version(const nlohmann::json& j, const std::string& format, const std::string& what,
                        int first, int last);

}  // namespace partface::io
