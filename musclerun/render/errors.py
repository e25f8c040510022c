"""The errors of rendering: :class:`RenderError` and its :class:`GLBackendError`."""

from __future__ import annotations

from musclerun.errors import MusclerunError


class RenderError(MusclerunError):
    """A log cannot be rendered as asked (bad size, camera, time range, model)."""


class GLBackendError(RenderError):
    """No OpenGL backend for offscreen rendering works on this machine."""
