// Compiled as part of the mesh area (Layering.ADownwardIncludeCompiles): the control of the upward probe,
// a header of mesh itself and one of base, below it.
#include "partface/base/error.hpp"
#include "partface/mesh/mesh.hpp"
