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

}  // namespace partface::io
