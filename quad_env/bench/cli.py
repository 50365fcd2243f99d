"""What the command-line tools in ``scripts/`` share: one help format, one flag vocabulary.

Every tool's ``--help`` prints its module docstring as written and each option's default. The same
flag means the same thing in every tool: ``--seeds`` training seeds, ``--eval-seeds`` evaluation
seeds (a count of the fixed ones), ``--scenarios`` evaluation scenarios or suites,
``--train-scenario`` the training scenario, ``--agents`` saved agents (``final_model.zip``),
``--controllers`` baselines by name, ``--out`` an output directory, ``--jobs`` parallel jobs,
``--backend`` where they run.
"""

from __future__ import annotations

import argparse


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """The description as written; ``(default: X)`` after every option that has a default (an
    option whose default is None says in its help what applies instead)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "%(default)" in text or action.default in (None, argparse.SUPPRESS, False) or not action.option_strings:
            return text
        return text + " (default: %(default)s)"


def parser(doc: str | None) -> argparse.ArgumentParser:
    """An argument parser with :class:`HelpFormatter` and ``doc`` as its description."""
    return argparse.ArgumentParser(description=doc, formatter_class=HelpFormatter)
