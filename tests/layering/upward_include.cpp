// Compiled as part of the mesh area (Layering.AnUpwardIncludeFailsToCompile): blend is an area above
// mesh, so its header is not on mesh's include path and this file must not compile.
#include "partface/blend/blender.hpp"
