"""The exceptions of cdsim. Each is a :class:`cdsim.Error` and also the builtin that cdsim raised
before it had its own (``ValueError`` or ``RuntimeError``), so an ``except`` written for those
still catches it.

- :class:`ScenarioError` (``ValueError``): a scenario file, its overrides, or an argument that
  names a part of it (the plant, the mode) — the message names the file and the field, as the
  CLI's does.
- :class:`CommandError` (``ValueError``): a command (its shape, a NaN, a negative stiffness, a
  torque past the joint's effort limit) or a controller's input (K_des, a target offset).
- :class:`StateError` (``RuntimeError``): a call at the wrong time (``step`` before ``reset`` or
  after the end, ``summary`` while the run goes on).
- :class:`RunStopped` (``RuntimeError``): the run stopped before its end (the simulation
  diverged, a controller failed); ``.summary`` is the summary so far and ``.stop`` how it ended.
- :class:`OutputError` (``ValueError``): the recording or the summary could not be written.
- :class:`PlantError` (``ValueError``): a plant written in Python (:class:`cdsim.Plant`) failed
  or returned a malformed sample at its ``reset()``; during a run the same message is the cause
  of the :class:`RunStopped` that ends it.
"""

from __future__ import annotations

from typing import Any, Optional

__all__ = [
    "Error", "ScenarioError", "CommandError", "StateError", "RunStopped", "OutputError", "PlantError",
]


class Error(Exception):
    """Any error cdsim raises itself."""


class ScenarioError(Error, ValueError):
    """A scenario, its overrides, or an argument naming a part of it, refused."""


class CommandError(Error, ValueError):
    """A command or a controller's input, refused; the message names the key, joint and value."""


class StateError(Error, RuntimeError):
    """A call at the wrong time for the run."""


class OutputError(Error, ValueError):
    """A file cdsim writes (the recording, the summary) could not be written."""


class PlantError(Error, ValueError):
    """A plant written in Python failed, or its sample was not one; the message names the call,
    the time and the field."""


class RunStopped(Error, RuntimeError):
    """The run stopped before its end. ``summary``: the summary so far (a dict); ``stop``: how it
    ended (``summary["stop"]``: ``kind`` and, for a stop before the end, ``t`` and the cause)."""

    summary: Optional[dict[str, Any]]

    def __init__(self, message: str, summary: Optional[dict[str, Any]] = None) -> None:
        super().__init__(message)
        self.summary = summary

    @property
    def stop(self) -> Optional[dict[str, Any]]:
        return None if self.summary is None else self.summary.get("stop")
