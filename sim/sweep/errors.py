"""Errors of ``sim.sweep``: bad input is a :class:`SweepError` (a ``ValueError``) naming the key,
its unit and its allowed range; the CLI turns it into one stderr line and exit status 2."""

from __future__ import annotations

__all__ = ["PerturbationError", "SpecError", "SweepError"]


class SweepError(ValueError):
    """Root of the sweep's input errors."""


class SpecError(SweepError):
    """A sweep specification is invalid; the message names the key (e.g. ``axes.period[2]``)."""


class PerturbationError(SweepError):
    """A plant perturbation is out of its allowed range; the message names it and the range."""
