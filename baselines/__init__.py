"""Analytic controllers sharing one interface (:class:`baselines.base.Controller`)."""

from baselines.base import Controller
from baselines.linear_error import LinearErrorController

__all__ = ["Controller", "LinearErrorController"]
