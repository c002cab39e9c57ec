"""The meshing process of `tessera.fem` (run as `python -m tessera._mesher SRC DST`): gmsh in a
process of its own, so that the same input gives the same mesh and a failure inside gmsh
cannot take the calling host down."""

import sys

from tessera.fem import FemError, _mesher_main

if __name__ == "__main__":
    try:
        _mesher_main(sys.argv[1], sys.argv[2])
    except FemError as e:
        print(f"{type(e).__name__}: {e}", file=sys.stderr)
        raise SystemExit(3) from None
