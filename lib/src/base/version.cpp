#include "partface/base/version.hpp"

namespace partface {

const std::string& version() {
  static const std::string v = PARTFACE_VERSION;
  return v;
}

}  // namespace partface
