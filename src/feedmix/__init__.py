"""feedmix: tyre wear of mobile combined feed mixers.

Turns the 4-DOF Lagrangian mixer model of the source paper (Revenko et al.,
"Improving efficiency of mobile combined feed mixer") into a simulator, a
slip-energy tyre-wear model and field-log tools.  The model is documented in
``docs/model.md``.

The layers, from the physics out (each module's docstring says its one job):

Model (pure functions and parameter sets, no I/O)
    :mod:`feedmix.params`       the mixer's parameters: values, units, sources, bands
    :mod:`feedmix.designs`      auger designs and their net unbalance
    :mod:`feedmix.dynamics`     equations of motion, contact laws, the hopper accelerometer
    :mod:`feedmix.simulate`     integration: runs from rest, periodic steady states
    :mod:`feedmix.dutycycle`    the working day: phases and the day's slip energy
    :mod:`feedmix.wear`         the wear law: tread wear, tyre life, gain
    :mod:`feedmix.calibration`  tread-depth readings and the k_a fit
    :mod:`feedmix.reproduction` the paper's published values against the model
    :mod:`feedmix.verdict`      the claim verdict: P(G >= claim) and one word
    :mod:`feedmix.fusion`       Kalman fusion of accelerometer logs with the model
    :mod:`feedmix.sensors`      one reader per logger format, the normalised log

Study (the one orchestrator of the physics)
    :mod:`feedmix.study`        :class:`~feedmix.study.Study`: compare, Monte Carlo,
                                sensitivity, calibration, example series; result objects

Pipeline and edges (the only code that touches storage)
    :mod:`feedmix.config`               pipeline definitions and the one override grammar
    :mod:`feedmix.pipeline.catalog`     every dataset of a run folder: path, kind, units
    :mod:`feedmix.pipeline.stages`      the stages as pure nodes on their config slice
    :mod:`feedmix.pipeline.runner`      cache, staging, commits, the run lock
    :mod:`feedmix.pipeline.store`       hashes, the lock file, atomic commits
    :mod:`feedmix.pipeline.executors`   local process pool or Dask
    :mod:`feedmix.datasets`             Parquet with units and provenance, atomic writes
    :mod:`feedmix.report`               formats a run's results as HTML, Markdown, PNG
    :mod:`feedmix.export`               a run's tables for a spreadsheet, two runs side by side
    :mod:`feedmix.compiled`             whether numba's cache holds the kernels (a first run says it compiles)
    :mod:`feedmix.cli`                  the ``feedmix`` command (also ``python -m feedmix``)

Messages go to the :mod:`logging` logger ``feedmix`` (warnings at WARNING, progress lines at
INFO, details at DEBUG); route or silence them as any library's, e.g.
``logging.getLogger("feedmix").setLevel(logging.WARNING)``.
"""

import logging as _logging

__version__ = "0.1.0"
"""The one version source (pyproject.toml reads it: ``[tool.setuptools.dynamic]``)."""

# Library use: every message of a command or a pipeline run is a record of the ``feedmix`` logger
# (:class:`feedmix.terminal.Echo` prints on top of it); silent unless the application configures logging.
_logging.getLogger(__name__).addHandler(_logging.NullHandler())
