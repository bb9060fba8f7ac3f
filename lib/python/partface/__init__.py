"""PartFace: part-based 3D face morphable models with anthropometric local control.

The library from Python: meshes as numpy arrays (vertices float64 #V by 3, in mm for models), a built
model (``Model.load``), its measurements and the local edit. Errors raise ``partface.Error`` with the
library's one-line message.
"""
from ._partface import (  # noqa: F401
    Error,
    Methods,
    build,
    EditResult,
    Model,
    __version__,
    home_parts,
    measure,
    measurement_names,
    part_names,
    read_mesh,
    register,
    write_field,
    write_mesh,
)
