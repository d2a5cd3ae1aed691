"""The evaluation suite: experiments of methods × scenarios × parameters × seeds.

``acp eval EXPERIMENT.yaml --out DIR`` runs one (:func:`run_experiment`), ``acp plot DIR``
redraws its tables and figures. Methods are found by name through the ``acp_env.policies`` entry
points; nothing here imports another package of the project.

=================  ===================================================================
``config``         the experiment file: pydantic models, loading, errors
``specs``          expansion into episode specs with stable ids
``episode``        one episode in a worker: spec -> results row (+ trace)
``backends``       local process pool and Ray tasks
``results``        ``episodes.csv``: columns, crash-safe appending, reading, repair
``runner``         the run: validate, resume, write, progress, interruption
``summary``        ``summary.csv`` / ``summary.md``
``snapshot``       the Fig. 2-style snapshot's data
``plots``          the figures
``bench``          ``acp bench`` figures of the runner (episodes per minute, Ray overhead)
=================  ===================================================================
"""

from __future__ import annotations

from acp_eval.config import (
    ExperimentConfig,
    ExperimentError,
    list_experiments,
    load_experiment,
)
from acp_eval.results import ResultsError, load_rows
from acp_eval.runner import RunInterrupted, RunReport, run_experiment

__all__ = [
    "ExperimentConfig",
    "ExperimentError",
    "ResultsError",
    "RunInterrupted",
    "RunReport",
    "list_experiments",
    "load_experiment",
    "load_rows",
    "run_experiment",
]
