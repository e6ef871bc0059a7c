"""The ``fixedtime`` command line (entry point ``fixedtime.cli:app``).

:mod:`~fixedtime.cli.main` holds ``app`` and the commands list, params, run and compare;
:mod:`~fixedtime.cli.bound` (``bound``), :mod:`~fixedtime.cli.montecarlo` (``montecarlo``,
``sweep``) and :mod:`~fixedtime.cli.report` (``reproduce``, ``report``) register theirs
on it.
"""

from __future__ import annotations

from fixedtime.cli.main import app, main

__all__ = ["app", "main"]
