"""Configurations written by older versions, read in today's sections (old run folders still load).

Before the sections a configuration was flat (every field at the top, the PPO arguments in
``ppo``); before kinds had one name it said ``agent`` or ``mode``; a direct agent carried residual
settings that did nothing. :func:`upgrade` maps each onto today's keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from agents.config import assign, merge
from agents.registry import agent_kind

#: Kinds no longer in the registry, and the live kind of the same mode their saved configs load as.
RETIRED_KINDS = {"residual_mlp": "residual"}
#: Where each key of the flat configurations written before the sections lives now.
FLAT_KEYS = {"env_id": "env.id", "scenario": "env.scenario", "reference": "env.reference",
             "env_kwargs": "env.kwargs", "guard": "env.guard", "vec_env": "env.vec_env",
             "env_threads": "env.threads", "actor": "actor.name", "observer_taus": "actor.observer_taus",
             "estimate_differences": "actor.estimate_differences", "integral": "actor.integral",
             "history": "actor.history", "privileged_critic": "actor.privileged_critic", "base": "residual.base",
             "residual_scale": "residual.scale", "residual_penalty": "residual.penalty",
             "actor_init": "residual.init", "total_timesteps": "ppo.n_timesteps", "n_envs": "ppo.n_envs",
             "actor_net": "ppo.policy_kwargs.net_arch.pi", "log_std_init": "ppo.policy_kwargs.log_std_init",
             "seed": "run.seed", "eval_freq": "run.eval_freq", "eval_episodes": "run.eval_episodes",
             "eval_scenarios": "run.eval_scenarios", "checkpoint_freq": "run.checkpoint_freq",
             "runs_dir": "run.runs_dir", "progress_bar": "run.progress_bar"}  # fmt: skip


def upgrade(fields: Mapping[str, Any]) -> dict[str, Any]:
    """A configuration mapping written by an older version in today's sections. Flat keys move to
    their section (:data:`FLAT_KEYS`); a direct agent's residual keys, which did nothing, are
    dropped; ``tilt_penalty``/``tilt_margin`` become ``env.tilt``; ``actor_inputs`` is the actor's
    old key; a run saved before the guards existed had them off and flew on the paper's law;
    ``agent`` or ``mode`` named the kind; a retired kind loads as the live one of its mode; the
    actor widths and ``log_std_init`` copied into ``ppo.policy_kwargs`` stay there."""
    fields = {k: v for k, v in fields.items() if k not in ("normalize_reward", "torch_threads")}
    if fields.get("kind") in RETIRED_KINDS:  # a saved config names every key: only the mode is the kind's
        fields["kind"] = RETIRED_KINDS[fields["kind"]]
    flat = {*FLAT_KEYS, "actor_inputs", "agent", "mode", "tilt_penalty", "tilt_margin"} - {"actor"}
    if not (set(fields) & flat or isinstance(fields.get("actor"), str)):
        return fields  # already in sections
    if "actor_inputs" in fields:
        fields["actor"] = fields.pop("actor_inputs")
    if "kind" not in fields and ("agent" in fields or "mode" in fields):
        fields.setdefault("guard", False)
        fields.setdefault("base", "linear_error")
        fields["kind"] = fields.pop("agent", None) or fields["mode"]
    fields.pop("agent", None)
    fields.pop("mode", None)
    fields["kind"] = RETIRED_KINDS.get(fields.get("kind", "residual"), fields.get("kind", "residual"))
    penalty, margin = fields.pop("tilt_penalty", 0.0), fields.pop("tilt_margin", 0.8)
    if agent_kind(fields["kind"]).mode == "direct":
        for key in ("base", "residual_scale", "residual_penalty", "actor_init"):
            fields.pop(key, None)
    out: dict[str, Any] = {"kind": fields.pop("kind")}
    ppo = dict(fields.pop("ppo", None) or {})
    kw = dict(ppo.pop("policy_kwargs", None) or {})
    arch = kw.pop("net_arch", None)
    for key, value in fields.items():
        if key not in FLAT_KEYS:
            raise TypeError(f"unknown configuration key {key!r}")
        assign(out, FLAT_KEYS[key], list(value) if isinstance(value, tuple) else value)
    if penalty:
        assign(out, "env.tilt", {"penalty": penalty, "margin": margin})
    if ppo:
        out["ppo"] = merge(ppo, out.get("ppo", {}))
    if isinstance(arch, Mapping) and "vf" in arch:
        assign(out, "ppo.policy_kwargs.net_arch.vf", list(arch["vf"]))
        if "pi" in arch and "actor_net" not in fields:
            assign(out, "ppo.policy_kwargs.net_arch.pi", list(arch["pi"]))
    for key, value in kw.items():
        out.setdefault("ppo", {}).setdefault("policy_kwargs", {}).setdefault(key, value)
    return out
