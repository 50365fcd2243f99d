"""What ``info`` says after a step: the one definition (:func:`step_info`) that the single env
and the vector env both call, for one env (Python scalars) or a batch (arrays over the envs)."""

from __future__ import annotations

from typing import Any

import numpy as np

from quad_env import kernel as K
from quad_env.tasks import REWARD_TERMS

INFO_KEYS = ("time", "position", "reference_position", "velocity", "thrust", "gamma", "q_p", "tilt",
             "rotor_thrusts", "saturation", "linearization_valid", "virtual_input", "action_clipped", "effort",
             "termination_reason", *(f"reward_{k}" for k in REWARD_TERMS))  # fmt: skip


def _item(a: list, k: int) -> float:
    return a[k]


def _same(a: Any) -> Any:
    return a


def _column(a: np.ndarray, k: int) -> np.ndarray:
    return a[:, k].copy()


def step_info(*, time: Any, position: np.ndarray, reference_position: np.ndarray, velocity: np.ndarray,
              diag: np.ndarray, counters: np.ndarray, tilt: Any, rotor_thrusts: np.ndarray,
              virtual_input: np.ndarray | None, action_clipped: Any, effort: Any, termination_reason: Any,
              terms: np.ndarray) -> dict:  # fmt: skip
    """The ``info`` of one agent step (:data:`INFO_KEYS`): the one definition of what ``info``
    says, which ``QuadEnv`` and the vector env both call.

    For one env (``diag`` of shape (N_DIAG,)): scalars as Python floats, bools and ints, the
    arrays as given (fresh arrays of the caller's). For a batch (a leading env axis everywhere):
    every value an array over the envs, copied, so the caller may reuse its buffers. ``diag`` and
    ``counters`` are the law's diagnostics and per-step counters (:mod:`quad_env.kernel`),
    ``terms`` the reward terms in :data:`~quad_env.tasks.REWARD_TERMS` order.
    """
    d, c = diag, counters
    if d.ndim == 1:  # one env: the rows as Python floats once (the same doubles, fewer lookups)
        d, c, terms = d.tolist(), c.tolist(), terms.tolist()
        col, own = _item, _same
        valid = bool(d[K.D_VALID] > 0 and c[K.K_BAD] == 0)
        saturation = c[K.K_SAT] / max(c[K.K_EVAL], 1.0)
    else:
        col, own = _column, np.copy
        valid = (d[:, K.D_VALID] > 0) & (c[:, K.K_BAD] == 0)
        saturation = c[:, K.K_SAT] / np.maximum(c[:, K.K_EVAL], 1.0)
    info = {
        "time": own(time),
        "position": own(position),
        "reference_position": own(reference_position),
        "velocity": own(velocity),
        "thrust": col(d, K.D_S),
        "gamma": col(d, K.D_GAMMA),
        "q_p": col(d, K.D_QP),
        "tilt": own(tilt),
        "rotor_thrusts": own(rotor_thrusts),
        "saturation": saturation,
        "linearization_valid": valid,
        "virtual_input": own(virtual_input),
        "action_clipped": own(action_clipped),
        "effort": own(effort),
        "termination_reason": own(termination_reason),
    }
    for k, key in enumerate(_REWARD_KEYS):
        info[key] = col(terms, k)
    return info


_REWARD_KEYS = tuple(f"reward_{name}" for name in REWARD_TERMS)
