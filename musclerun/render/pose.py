"""Posing the model on a logged sample: the body, the muscle colours, the free obstacles
and the lost legs (:class:`Poser`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.errors import LogFormatError
from musclerun.render.muscles import (
    HIDDEN_GROUP,
    PULL_RGBA,
    SLACK_RGBA,
    draw_joint_muscles,
    joint_muscles,
)
from musclerun.render.playback import Replay


class Poser:
    """Sets a logged sample on the body (:meth:`~musclerun.body.Body.set_pose`), the muscle
    colours in its model, the free obstacles' positions and the lost legs' visibility.

    A free obstacle (a box of ``musclerun.world``) is moved so that its geom's centre is the
    logged ``/obstacles`` position; its orientation is not logged and stays the initial one
    (``qpos0``), so a box that tips or turns is drawn upright and unturned. A lower leg lost
    at ``t`` (``musclerun.events``) is hidden (geom alpha 0, as the run did) in the samples at
    or after ``t``, and so are the muscles (tendons) with a site on it.
    """

    def __init__(self, body: Any, replay: Replay, log_path: Path) -> None:
        from musclerun import readouts

        self.body, self.model, self.data, self.replay = body, body.model, body.data, replay
        model = body.model
        if replay.joint_pos is not None and list(replay.joint_names) != list(body.joint_names):
            raise LogFormatError(
                f"{log_path}: /joints names {list(replay.joint_names)}, but model.xml has the "
                f"joints {list(body.joint_names)}"
            )
        tendons = body.muscle_tendon_ids(replay.muscle_names)
        self.tendon_mask = np.array([t is not None for t in tendons], dtype=bool)
        self.tendon_ids = np.array([t for t in tendons if t is not None], dtype=int)
        if len(self.tendon_ids):
            model.tendon_matid[self.tendon_ids] = -1  # colour by rgba, not by a material
        self.slack = np.array(SLACK_RGBA)
        self.pull = np.array(PULL_RGBA)
        self.obstacles = readouts.free_obstacles(model, replay.obstacle_names)
        self.lost = [_lost_parts(model, bodies, log_path) for _, bodies in replay.amputations]
        self.lost_at = np.array([t for t, _ in replay.amputations], dtype=float)
        self.geom_alpha = np.array(model.geom_rgba[:, 3])
        self.tendon_group = np.array(model.tendon_group)
        self.joint_muscles = joint_muscles(model, self.tendon_ids)
        self.joint_muscle_m = 0.0  # the balls' radius [m], set once the robot is framed
        # directional lights of the world follow the torso (see :mod:`musclerun.render`)
        self.suns = readouts.world_suns(model)

    def pose(self, i: int) -> None:
        """Set sample ``i`` (positions, orientation, muscle colours); then mj_fwdPosition."""
        import mujoco

        from musclerun import readouts

        r, data = self.replay, self.data
        self.body.set_pose(
            None if r.joint_pos is None else r.joint_pos[i],
            None if r.body_pos is None else r.body_pos[i],
            None if r.body_quat is None else r.body_quat[i],
        )
        if r.activity is not None and len(self.tendon_ids):
            a = r.activity[i][self.tendon_mask][:, None]
            self.model.tendon_rgba[self.tendon_ids] = (1.0 - a) * self.slack + a * self.pull
        if r.obstacle_pos is not None:
            for k, adr, offset in self.obstacles:
                readouts.place_free_body(data, adr, r.obstacle_pos[i, 3 * k : 3 * k + 3] - offset)
        if len(self.lost):
            self._hide_lost(float(r.time_s[i]))
        mujoco.mj_fwdPosition(self.model, data)
        root = self.body.root_id
        if root is not None and len(self.suns):
            readouts.follow_root(data, self.suns, root)

    def draw_joint_muscles(self, scene: Any) -> None:
        """Add a ball per fixed-tendon muscle to ``scene`` (after ``update_scene``), in the
        colour :meth:`pose` gave its tendon (see
        :func:`~musclerun.render.muscles.draw_joint_muscles`)."""
        draw_joint_muscles(scene, self.model, self.data, self.joint_muscles, self.joint_muscle_m)

    def _hide_lost(self, time_s: float) -> None:
        """Geoms and tendons of the legs lost by ``time_s`` invisible, the others as built:
        geoms by alpha 0 (MuJoCo leaves them out), tendons by moving them to the group
        ``HIDDEN_GROUP``, which MuJoCo's default options (and the video's) do not draw (a
        tendon of alpha 0 is still drawn)."""
        m = self.model
        m.geom_rgba[:, 3] = self.geom_alpha
        m.tendon_group[:] = self.tendon_group
        for (geoms, tendons), at in zip(self.lost, self.lost_at, strict=True):
            if time_s >= at - 1e-9:
                m.geom_rgba[geoms, 3] = 0.0
                m.tendon_group[tendons] = HIDDEN_GROUP


def _lost_parts(
    model: Any, bodies: Sequence[str], log_path: Path
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Geoms of the named bodies and the tendons with a site on one of them
    (:func:`musclerun.readouts.lost_parts`); LogFormatError for a body the model lacks."""
    from musclerun import readouts

    parts = readouts.lost_parts(model, bodies)
    if isinstance(parts, str):
        raise LogFormatError(
            f"{log_path}: musclerun.events names the body {parts!r}, which model.xml lacks"
        )
    return parts
