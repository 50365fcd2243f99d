"""The recurrent residual actor (sb3-contrib's ``RecurrentPPO``): an LSTM memory of the
disturbance estimates that is still exactly zero wherever the model is right.

The actor reads only the observer's estimate columns (zero on the nominal model) through an LSTM
*without biases* and a bias-free mean head: with a zero input and a zero state every gate is
sigmoid(0) = 1/2 and the cell input tanh(0) = 0, so the cell and the hidden state stay exactly zero
and so does the residual, whatever the weights -- the memoryless residuals' guarantee
(:mod:`agents.residual_policy`) kept with memory. The critic reads the whole observation through
a linear layer (no LSTM: the value needs no memory for this guarantee, and a critic LSTM would
double the recurrent cost).
"""

from __future__ import annotations

from typing import Any

import torch as th
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


class ColumnsExtractor(BaseFeaturesExtractor):
    """The observation's columns ``[start, stop)``, as they are."""

    def __init__(self, observation_space: Any, start: int, stop: int) -> None:
        super().__init__(observation_space, stop - start)
        self.start, self.stop = start, stop

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return observations[..., self.start : self.stop]


class RecurrentResidualPolicy(RecurrentActorCriticPolicy):
    """Recurrent actor-critic whose mean action is a bias-free LSTM (and head) of the estimate
    columns only: zero estimates from the episode's start give a zero residual (module docstring).

    Args:
        actor_columns: (start, stop) of the columns the actor reads (the observer's estimates).
        critic_only: Trailing columns only the critic reads (the privileged block); the actor never
            reads them (its columns end before).
        lstm_hidden_size: The LSTM's width (its layers: ``n_lstm_layers``).
        *args, **kwargs: :class:`~sb3_contrib.common.recurrent.policies.RecurrentActorCriticPolicy`
            arguments; ``net_arch`` ``dict(pi=[], vf=[...])`` (the actor's head is linear on the
            LSTM's output; a hidden pi layer would need biases to be useful).
    """

    def __init__(self, *args: Any, actor_columns: tuple[int, int], critic_only: int = 0,
                 lstm_hidden_size: int = 16, **kwargs: Any) -> None:  # fmt: skip
        start, stop = int(actor_columns[0]), int(actor_columns[1])
        if not 0 <= start < stop:
            raise ValueError(f"actor_columns must be 0 <= start < stop, got {actor_columns!r}")
        for key, wanted in (("lstm_kwargs", None), ("shared_lstm", False), ("enable_critic_lstm", False),
                            ("share_features_extractor", False)):  # fmt: skip
            if kwargs.get(key, wanted) != wanted:
                raise ValueError(f"the recurrent residual fixes {key} (to {wanted!r}), got {kwargs[key]!r}")
        self.actor_columns, self.critic_only = (start, stop), int(critic_only)
        arch = kwargs.get("net_arch")
        if isinstance(arch, dict) and arch.get("pi"):
            raise ValueError("the recurrent residual's actor head is linear on the LSTM: net_arch.pi must be []")
        super().__init__(*args, lstm_hidden_size=lstm_hidden_size, shared_lstm=False, enable_critic_lstm=False,
                         share_features_extractor=False, **kwargs)  # fmt: skip
        if stop > self.features_dim - self.critic_only:
            raise ValueError(f"actor_columns {self.actor_columns} exceed the actor's {self.features_dim} columns")
        # the actor: the estimate columns, a bias-free LSTM, a bias-free head
        self.pi_features_extractor = self.features_extractor = ColumnsExtractor(self.observation_space, start, stop)
        n_layers = self.lstm_actor.num_layers
        self.lstm_actor = nn.LSTM(stop - start, lstm_hidden_size, num_layers=n_layers, bias=False)
        self.optimizer = self.optimizer_class(self.parameters(), lr=self._lr, **self.optimizer_kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self._lr = lr_schedule(1)
        head = nn.Linear(self.mlp_extractor.latent_dim_pi, self.action_net.out_features, bias=False)
        nn.init.orthogonal_(head.weight, gain=0.01)
        self.action_net = head

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["actor_columns"] = self.actor_columns
        data["critic_only"] = self.critic_only
        data["lstm_hidden_size"] = self.lstm_actor.hidden_size
        data["n_lstm_layers"] = self.lstm_actor.num_layers
        return data
