#pragma once
// A mesh file copied with some of its vertices moved and every other byte kept: the scan's own topology,
// texture coordinates, colours, normals, comments and the unmoved vertices' exact digits, whatever of them
// the file carries (an edited raw scan goes back to the user's tools as it came).
#include <filesystem>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

// Writes `target` (atomically) as a copy of `source` in which each vertex v with moved[v] has the position
// V.row(v) (the file's own unit; #V by 3, #V the file's vertex count); the other vertices, the polygons and
// every attribute keep the source's bytes. OBJ ("v" lines: a moved line keeps what follows its three
// coordinates), PLY (ascii, binary little or big endian; x, y, z as float or double, the vertex element
// without list properties) and ASCII OFF. Coordinates are printed in the fewest digits that read back to
// the same double (float for a float PLY). Throws partface::Error naming the file for another layout, a
// vertex count other than #V, or a file that cannot be read or written.
void write_with_moved_vertices(const std::filesystem::path& source, const std::filesystem::path& target,
                               const Vertices& V, const std::vector<char>& moved);

}  // namespace partface::mesh
