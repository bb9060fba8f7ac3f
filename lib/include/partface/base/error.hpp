#pragma once
// The one exception type of PartFace: thrown at API and IO boundaries with an actionable, one-line message.
#include <stdexcept>
#include <string>

namespace partface {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// "FILE: problem" — the form every file-related error takes.
inline Error file_error(const std::string& file, const std::string& problem) {
  return Error(file + ": " + problem);
}

}  // namespace partface
