"""What produced a file: the versions of auxfab and of the libraries its geometry depends on.

Geometry hashes and measured figures depend on these releases (a manifold3d
boolean or a shapely buffer may place a vertex differently from one release
to the next), so ``manifest.json`` and a sweep's ``results.json`` record them.
Versions are read from the installed distributions' metadata: nothing is
imported, so this costs no start-up time.

>>> v = library_versions()
>>> sorted(v) == sorted(GEOMETRY_LIBRARIES)
True
>>> all(isinstance(x, str) and x for x in v.values())
True
"""

from __future__ import annotations

from functools import lru_cache

__all__ = ["GEOMETRY_LIBRARIES", "library_versions"]

#: Distributions whose release can change auxfab's output, auxfab first.
GEOMETRY_LIBRARIES = ("auxfab", "manifold3d", "trimesh", "shapely", "numpy", "scipy", "ezdxf", "lib3mf")


@lru_cache(maxsize=1)
def library_versions() -> dict[str, str]:
    """``{distribution: version}`` for :data:`GEOMETRY_LIBRARIES` (``"not installed"`` when absent)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in GEOMETRY_LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out
