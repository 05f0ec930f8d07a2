"""Every inference algorithm behind one entry point: a method name, its options, one result type.

``FactorGraph.infer(method, **options)`` looks the method up here, builds its frozen options
dataclass (which validates them) and runs it on the frozen graph.

==============================  ==========================  =======================================
method                          options                     algorithm
==============================  ==========================  =======================================
``"exact"``                     :class:`ExactConfig`        two-pass BP on a forest, else junction tree
``"bp"``, ``"loopy"``           :class:`LoopyBPConfig`      loopy belief propagation
``"meanfield"``                 :class:`MeanFieldConfig`    mean-field coordinate ascent
==============================  ==========================  =======================================
"""

from __future__ import annotations

from dataclasses import fields

from .bp import LoopyBPConfig, run_loopy
from .exact import ExactConfig, run_exact
from .layout import Problem
from .meanfield import MeanFieldConfig, run_meanfield
from .result import InferenceResult

_CONFIGS = {
    "exact": ExactConfig,
    "bp": LoopyBPConfig,
    "loopy": LoopyBPConfig,
    "meanfield": MeanFieldConfig,
}
_RUNNERS = {
    ExactConfig: run_exact,
    LoopyBPConfig: run_loopy,
    MeanFieldConfig: run_meanfield,
}
_Config = ExactConfig | LoopyBPConfig | MeanFieldConfig

METHODS = tuple(_CONFIGS)


def make_config(method: str, options: dict) -> _Config:
    """The validated options of ``method``; ValueError for an unknown method, TypeError for an unknown option."""
    if method not in _CONFIGS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    config_type = _CONFIGS[method]
    accepted = [f.name for f in fields(config_type)]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise TypeError(f"method {method!r} takes the options {accepted}, got unknown {unknown}")
    return config_type(**options)


def run(problem: Problem, config: _Config) -> InferenceResult:
    """Run the algorithm ``config`` belongs to on ``problem``."""
    return _RUNNERS[type(config)](problem, config)
