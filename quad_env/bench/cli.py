"""What the command-line tools in ``scripts/`` share: one help format, one flag vocabulary.

Every tool's ``--help`` prints its module docstring as written and each option's default. The
flags several tools share are defined once (:data:`SHARED`, added with :func:`add_shared`), so
each means one thing with one default: ``--eval-seeds`` evaluation seeds (a count of the fixed
ones), ``--agents`` saved agents (``final_model.zip``), ``--jobs`` parallel jobs, ``--backend``
where they run, ``--runs-dir`` the run folders' parent. By convention ``--seeds`` are training
seeds, ``--scenarios`` evaluation scenarios or suites, ``--train-scenario`` the training
scenario, ``--controllers`` baselines by name, ``--out`` an output directory.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """The description as written; ``(default: X)`` after every option that has a default (an
    option whose default is None says in its help what applies instead)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "%(default)" in text or action.default in (None, argparse.SUPPRESS, False, []) or not action.option_strings:
            return text
        return text + " (default: %(default)s)"


def parser(doc: str | None) -> argparse.ArgumentParser:
    """An argument parser with :class:`HelpFormatter` and ``doc`` as its description."""
    return argparse.ArgumentParser(description=doc, formatter_class=HelpFormatter)


#: Backends a tool's jobs can run on (:class:`quad_env.bench.jobs.TaskPool`).
BACKENDS = ("process", "serial", "ray")
#: Every flag two or more tools share, defined once: (flag, argparse keyword arguments). A tool adds
#: them with :func:`add_shared`; its own default for a shared flag is not possible, so a flag means
#: one thing with one default everywhere. (The benchmark's preset overrides are its own flags.)
SHARED: dict[str, dict] = {
    "--eval-seeds": {"type": int, "default": 10, "metavar": "N",
                     "help": "evaluation seeds per scenario, cell or magnitude (the fixed seeds 1,000,000 + i)"},
    "--jobs": {"type": int, "default": None, "metavar": "N",
               "help": "parallel jobs (default: the machine's cores)"},
    "--backend": {"choices": BACKENDS, "default": "process",
                  "help": "where the jobs run (process: a local pool; serial: this process; ray: a Ray cluster)"},
    "--agents": {"nargs": "*", "default": None, "metavar": "ZIP", "help": "saved agents (a run's final_model.zip)"},
    "--runs-dir": {"default": "runs", "help": "parent of the training run directories"},
}  # fmt: skip


def add_shared(ap: argparse.ArgumentParser, *flags: str) -> None:
    """Add the :data:`SHARED` definitions of ``flags`` (``"--jobs"``, ...) to ``ap``."""
    for flag in flags:
        ap.add_argument(flag, **SHARED[flag])


def command_line(name: str, argv: Sequence[str] | None) -> str:
    """The ``quad-env <name> ...`` command that reruns this invocation (``argv``: the arguments after
    the command name; None: ``sys.argv[1:]``), for a run's ``command.txt``."""
    return shlex.join(["quad-env", name, *(sys.argv[1:] if argv is None else argv)])


def check_vehicle(agents: Sequence[str], vehicle: str) -> None:
    """Saved agents fly the vehicle they were trained on: one trained on another than ``vehicle`` is
    a ValueError (its row would sit in another vehicle's table)."""
    from agents.policy import vehicle_of

    for path in agents:
        if (theirs := vehicle_of(path)) != vehicle:
            raise ValueError(f"{path} was trained on the {theirs}, this run is on the {vehicle} "
                             f"(--vehicle {theirs} evaluates it)")  # fmt: skip


def check_scenarios(ap: argparse.ArgumentParser, names: Sequence[str], vehicle: str = "hummingbird") -> list[str]:
    """The scenarios of ``names`` (suites expanded); an unknown one, or one ``vehicle`` cannot fly
    (:meth:`quad_env.scenarios.Scenario.check`), is a usage error (exit 2) naming the choices or
    the range, before any work starts."""
    from quad_env.bench.presets import expand_scenarios
    from quad_env.params import vehicle_params
    from quad_env.scenarios import make_scenario
    from quad_env.tasks import Envelope

    out = expand_scenarios(names)
    for name in out:
        try:
            make_scenario(name).check(vehicle_params(vehicle), Envelope().max_tilt)
        except ValueError as e:
            ap.error(str(e))
    return out


def check_controllers(ap: argparse.ArgumentParser, names: Sequence[str], vehicle: str = "hummingbird",
                      tuned_on: str | None = None) -> list[str]:  # fmt: skip
    """``names`` if each is a baseline (:data:`baselines.CONTROLLERS`) whose tuned setting for
    ``vehicle`` (or ``tuned_on``'s) exists, else a usage error listing them or naming the command
    that writes the setting."""
    from baselines import CONTROLLERS, tuning_of
    from baselines.tuning import load

    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        ap.error(f"unknown controllers {unknown}; choose from {sorted(CONTROLLERS)}")
    for name in names:
        if (tuned := tuning_of(name)) is not None:
            try:
                load(tuned, vehicle=tuned_on or vehicle)
            except FileNotFoundError as e:
                ap.error(str(e))
    return list(names)


def check_agents(ap: argparse.ArgumentParser, paths: Sequence[str] | None) -> list[str]:
    """``paths`` (None: the flag not given, no agents) if each is a quad_env agent's zip (a file
    that says its kind), else a usage error naming the first that is not (missing, or another
    program's zip such as rl-zoo3's); ``--agents`` with no path is an error too."""
    if paths is None:
        return []
    if not paths:
        ap.error("--agents needs at least one saved agent (a run's final_model.zip)")
    missing = [p for p in paths if not Path(p).is_file()]
    if missing:
        ap.error(f"no saved agent at {', '.join(missing)}")
    if paths:
        import zipfile

        from agents.policy import kind_of

        for p in paths:
            try:
                kind_of(p)
            except (OSError, ValueError, zipfile.BadZipFile) as e:
                ap.error(f"{p} is not a quad_env agent: {e}")
    return list(paths)


def agent_labels(paths: Sequence[str]) -> list[str]:
    """One distinct label per saved agent: its run folder's name (a zip named like the files a run
    saves, ``final_model.zip``, ``best_model.zip`` or a checkpoint), else the zip's own name; labels
    that would repeat get ``-2``, ``-3``, ... so no two agents share an output file."""
    run_files = ("final_model", "best_model")
    out: list[str] = []
    for p in map(Path, paths):
        in_run = p.stem in run_files or p.parent.name == "checkpoints"
        label = (p.parent.parent if p.parent.name == "checkpoints" else p.parent).name if in_run else p.stem
        base, k = label or p.stem, 2
        label = base
        while label in out:
            label, k = f"{base}-{k}", k + 1
        out.append(label)
    return out


def episode_seconds(ap: argparse.ArgumentParser, env_id: str) -> float:
    """The length [s] of an episode of ``env_id`` (its step limit times its agent period); an
    unknown id is a usage error."""
    import gymnasium as gym

    import quad_env  # noqa: F401 - registers the ids

    try:
        env = gym.make(env_id)
    except gym.error.Error as e:
        ap.error(f"--env-id: {e}")
    return env.spec.max_episode_steps * env.unwrapped.ctrl_dt


def check_positive(ap: argparse.ArgumentParser, **counts: int | None) -> None:
    """A usage error for any count (``eval_seeds=args.eval_seeds``, ...) given and below 1."""
    for name, value in counts.items():
        if value is not None and value < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1, got {value}")
