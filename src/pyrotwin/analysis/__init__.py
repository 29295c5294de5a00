"""pyrotwin.analysis: linearisation, step tests, fitting, tuning (SIMC), RGA and pairing.

The step-test names are resolved lazily (as in :mod:`pyrotwin`), so that importing the
plant-free modules (``rga``, ``identify``, ``tuning``) does not import the plant.
"""

from __future__ import annotations

import importlib

# public name -> module that defines it
_EXPORTS = {
    "run_step_tests": "pyrotwin.analysis.steptest",
    "StepTests": "pyrotwin.analysis.steptest",
    "fit_step_tests": "pyrotwin.analysis.steptest",
    "StepFits": "pyrotwin.analysis.steptest",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'pyrotwin.analysis' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
