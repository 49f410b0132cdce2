"""Draw docs/strain.png, the worst neck of a bridged sheet in docs/joints.md (``python docs/strain_picture.py``).

The example, optimized, as a 4x4 leather sheet (``auxfab run --joint bridge-leather`` writes the same
``strain.png`` into its output folder).
"""

from __future__ import annotations

from pathlib import Path

from auxfab import fabricate, optimize, read
from auxfab.fab.exporters.strain import write_strain


def main() -> None:
    fab = fabricate(optimize(read("example:")), joint="bridge-leather", grid=(4, 4))
    out = write_strain(fab.report.strain_field, Path(__file__).resolve().parent / "strain.png", dpi=110)
    print(out, fab.info["bridge"]["peak_strain"])


if __name__ == "__main__":
    main()
