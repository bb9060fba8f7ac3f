// A mesh file that includes a layer above (blend): the layering check must refuse it.
#include "partface/blend/blender.hpp"
