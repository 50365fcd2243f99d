"""The recorded experiments (``experiments/agents/*.yaml``, in the repository, not installed): each
file is an agent kind and the settings it changes (``train --config FILE`` runs it), plus the
``result`` row of what it measured; :func:`experiment_table` is docs/agents.md's table of them
(``quad-env experiments --table``), generated from the files, so a row lives in one place."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import yaml

#: The columns of a recorded experiment's ``result`` row.
RESULT_COLUMNS = ("what", "base", "seeds", "nominal", "hard", "result")


def experiment_result(path: str | Path) -> dict[str, str] | None:
    """The ``result`` row of a recorded experiment file (:data:`RESULT_COLUMNS`), or None."""
    row = yaml.safe_load(Path(path).read_text()).get("result")
    if row is None:
        return None
    missing = set(RESULT_COLUMNS) - set(row)
    if missing:
        raise ValueError(f"{path}: the result row lacks {sorted(missing)}")
    return {k: str(row[k]) for k in RESULT_COLUMNS}


def experiment_table(paths: Iterable[str | Path]) -> str:
    """Markdown: a row per recorded experiment with a result, by file name."""
    lines = ["| config | what it is | base | seeds | nominal | `hard` | result |", "|---|---|---|---:|---:|---:|---|"]
    for path in sorted(map(Path, paths)):
        row = experiment_result(path)
        if row is not None:
            lines.append(f"| `{path.stem}` | " + " | ".join(row[k] for k in RESULT_COLUMNS) + " |")
    return "\n".join(lines)
