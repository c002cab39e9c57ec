"""Tessera: space-filling, topologically interlocking tiles (Delaunay Lofts) from Python.

The compiled module is `tessera._tessera`; this package re-exports it. Reference: the type
stub `__init__.pyi` beside this file.
"""

from ._tessera import *  # noqa: F403
from ._tessera import __all__, __version__  # noqa: F401
