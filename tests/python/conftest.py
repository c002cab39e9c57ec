"""Shared fixtures of the `tessera` module tests (plain pytest, no Blender)."""

import numpy as np
import pytest

import tessera

#: A job of about a second on one core (4096 sites): long enough to be stopped midway.
LARGE = {"preset": "hex-quad-hex", "n": 64, "rows": 64}


@pytest.fixture(scope="session")
def hqh() -> tessera.Assembly:
    """The default hex-quad-hex domain (16 tiles)."""
    return tessera.generate("hex-quad-hex")


def same_arrays(a: tessera.Assembly, b: tessera.Assembly) -> bool:
    """Whether two assemblies have bit-identical tiles."""
    if len(a) != len(b):
        return False
    return all(
        np.array_equal(s.vertices, t.vertices)
        and np.array_equal(s.triangles, t.triangles)
        and np.array_equal(s.neighbors, t.neighbors)
        for s, t in zip(a.tiles, b.tiles)
    )
