"""Errors a user can cause. The CLI prints them as one line and exits non-zero."""


class MusclerunError(Exception):
    """Base class of all user-facing errors; ``str(err)`` is the one line to print."""


class ConfigError(MusclerunError):
    """An experiment file is invalid: the message names the file, the field and what is valid."""


class ModelError(MusclerunError):
    """A model file is missing, does not compile, or lacks the named muscles/joints."""


class SimulationUnstable(MusclerunError):
    """The simulation produced NaN/Inf or a MuJoCo warning; the log up to this point is kept."""


class SimulationFailed(MusclerunError):
    """MuJoCo stopped the simulation with an error (e.g. its memory ran out); the log up to
    that point is kept."""


class LogFormatError(MusclerunError):
    """A file is not a musclerun MCAP log, or lacks a required topic."""


class PathError(MusclerunError):
    """A file or folder named on the command line cannot be used: missing, a folder where a
    file is needed (or the reverse), below a file, or not writable."""


def one_line(text: object) -> str:
    """``str(text)`` on one line: each run of whitespace (newlines included) one space. How
    every message from another library (MuJoCo, YAML, the OS) goes into musclerun's one
    error line."""
    return " ".join(str(text).split())
