"""Print the ``struct mjData`` layout entry of :data:`quad_env.native.LAYOUTS` for a MuJoCo release.

    quad-env native-layout                       # the installed release's headers
    quad-env native-layout --include DIR --version 4.0.1   # another release's headers

The native law callback reads five fields of ``struct mjData`` at byte offsets; this tool takes
them, and ``sizeof(mjData)``, from the release's own C headers (the ``mujoco`` wheel ships them
under ``mujoco/include``) by compiling a small C program with ``offsetof``. It needs a C compiler
(``cc``); it is a maintainer's tool, run once per new MuJoCo release, whose output line goes into
``LAYOUTS`` together with the release in pyproject's tested range.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from quad_env.bench.cli import parser

FIELDS = ("time", "qpos", "qvel", "ctrl", "userdata")

_PROGRAM = """#include <stddef.h>
#include <stdio.h>
#include <mujoco/mujoco.h>
int main(void) {
  printf("%zu %zu %zu %zu %zu %zu\\n", offsetof(mjData, time), offsetof(mjData, qpos), offsetof(mjData, qvel),
         offsetof(mjData, ctrl), offsetof(mjData, userdata), sizeof(mjData));
  return 0;
}
"""


def layout(include: Path, compiler: str = "cc") -> dict[str, int]:
    """{field: byte offset, "size": sizeof(mjData)} from the headers under ``include``."""
    with tempfile.TemporaryDirectory() as tmp:
        src, exe = Path(tmp) / "layout.c", Path(tmp) / "layout"
        src.write_text(_PROGRAM)
        subprocess.run([compiler, "-I", str(include), str(src), "-o", str(exe)], check=True)
        values = [int(x) for x in subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()]
    return {**dict(zip(FIELDS, values[:5], strict=True)), "size": values[5]}


def main(argv: list[str] | None = None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--include", default=None, help="the release's include directory (default: the installed wheel's)")
    ap.add_argument("--version", default=None, help="the release the headers belong to (default: the installed one)")
    ap.add_argument("--cc", default=os.environ.get("CC", "cc"), help="C compiler ($CC if set)")
    args = ap.parse_args(argv)
    if args.include is None:
        import mujoco

        include, version = Path(mujoco.__file__).parent / "include", mujoco.__version__
    else:
        include, version = Path(args.include), args.version
    if not version:
        sys.exit("--version is needed with --include")
    print(f'    "{version}": {layout(include, args.cc)},')


if __name__ == "__main__":
    main()
