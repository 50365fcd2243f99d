"""The benchmark on top of the env: evaluation, statistics, jobs, reports, envelope, tuning, CLI.

``import quad_env`` never imports this package: the env needs gymnasium, mujoco, numpy, numba and
scipy only. The benchmark adds its own dependencies through the ``[bench]`` extra (matplotlib for
the plots, tqdm for the progress bars, optuna for the tuning studies; each imported only where it
is used) and the ``[train]`` extra adds the agents (stable-baselines3, torch).

* :mod:`~quad_env.bench.evaluation` -- one evaluation path for every controller on fixed seeds;
* :mod:`~quad_env.bench.stats` -- means, confidence intervals and the summary table;
* :mod:`~quad_env.bench.jobs` -- (controller, scenario, seeds) jobs in a process pool or on Ray, cached;
* :mod:`~quad_env.bench.reports` -- markdown, CSV and plots of the records;
* :mod:`~quad_env.bench.envelope` -- the sweep to each controller's breaking point per axis;
* :mod:`~quad_env.bench.tuning` -- the one tuning protocol of the hand designs (``quad-env tune``);
* :mod:`~quad_env.bench.cli` -- the command-line tools' shared help format.

The everyday entry points are re-exported here: ``from quad_env.bench import evaluate, summarize``.
"""

from quad_env.bench.evaluation import EVAL_SEED_BASE, EpisodeRecord, eval_seeds, evaluate, run_episodes
from quad_env.bench.stats import SummaryRow, summarize

__all__ = ["EVAL_SEED_BASE", "EpisodeRecord", "SummaryRow", "eval_seeds", "evaluate", "run_episodes", "summarize"]
