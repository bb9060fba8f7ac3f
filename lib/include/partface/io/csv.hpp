#pragma once
// The small CSV dialect of the project's inputs (manifests, label and point files): comma-separated fields,
// no quoting, surrounding blanks trimmed.
#include <string>
#include <vector>

namespace partface::io {

std::string trim(const std::string& text);                    // blanks, tabs and CR removed at both ends
std::vector<std::string> split_csv(const std::string& line);  // fields, trimmed; "a," gives {"a", ""}

}  // namespace partface::io
