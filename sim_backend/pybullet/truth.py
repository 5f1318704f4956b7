"""Evaluation-only access to the PyBullet world's truth: noise-free poses, contacts, goal
positions, depth and segmentation renders. Never handed to perception, planning or control."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hyreach.contacts import ContactReport
from hyreach.se3 import Array
from sim_backend.pybullet.camera import Frame, camera_from_tip, render

if TYPE_CHECKING:
    from sim_backend.pybullet.backend import PyBulletArm

TOUCH_DISTANCE = 0.002  # m: the tip counts as touching a goal this close


class PyBulletTruth:
    """`SimulatorTruth` for a `PyBulletArm`."""

    def __init__(self, arm: PyBulletArm) -> None:
        self._arm = arm

    def true_tip_pose(self) -> Array:
        return self._arm.true_tip()

    def true_camera_pose(self) -> Array:
        """Noise-free T_world_cam (4, 4), OpenCV axes."""
        return camera_from_tip(self._arm.true_tip(), self._arm.arm.camera)

    def goal_positions(self) -> dict[str, Array]:
        pb = self._arm.client
        bodies = self._arm._bodies
        return {
            n: np.asarray(pb.getBasePositionAndOrientation(b)[0]) for n, b in bodies.goals.items()
        }

    def contacts(self) -> ContactReport:
        a = self._arm
        pb = a.client
        rigid, soft, soft_links, tips = set(), set(), set(), set()
        tip_links = {a._tip_idx} | ({max(a._soft_link_idx)} if a._soft_link_idx else set())
        for c in pb.getContactPoints(bodyA=a._arm_id):
            other, link, dist = c[2], c[3], c[8]
            if other == a._arm_id or dist > 0:
                continue
            name = a._bodies.names.get(other, f"body_{other}")
            if link in a._soft_link_idx or link == a._tip_idx:
                soft.add(name)
                soft_links.add(link)
            else:
                rigid.add(name)
        for name, body in a._bodies.goals.items():
            for link in tip_links:
                if pb.getClosestPoints(a._arm_id, body, TOUCH_DISTANCE, linkIndexA=link):
                    tips.add(name)
        return ContactReport(
            rigid=tuple(sorted(rigid)),
            soft=tuple(sorted(soft)),
            soft_links=len(soft_links),
            tip_goals=tuple(sorted(tips)),
        )

    def render(
        self, T_world_cam: Array, width: int | None = None, height: int | None = None
    ) -> Frame:
        """RGB + metric depth + segmentation from any camera pose (evaluation, oracle ablation)."""
        a = self._arm
        scene = a._scene
        assert scene is not None
        return render(
            a.client,
            T_world_cam,
            a.arm.camera,
            scene.scene.lighting,
            with_truth=True,
            width=width,
            height=height,
        )

    def body_names(self) -> dict[int, str]:
        """PyBullet body id -> scene object name (to read segmentation renders)."""
        return dict(self._arm._bodies.names)
