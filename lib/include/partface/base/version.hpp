#pragma once
// The version of this build (the project's CMake version), printed by --version and recorded in model files.
#include <string>

namespace partface {

const std::string& version();

}  // namespace partface
