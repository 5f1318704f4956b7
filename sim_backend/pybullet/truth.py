"""Evaluation-only access to the PyBullet world's truth: noise-free poses, contacts, goal
positions, depth and segmentation renders. Never handed to perception, planning or control."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hyreach.contacts import ContactReport
from hyreach.errors import SceneError
from hyreach.scoring import ContactTally, TruthSnapshot
from hyreach.se3 import Array
from hyreach.state import CameraView
from sim_backend.pybullet.camera import Frame, camera_from_tip, render

if TYPE_CHECKING:
    from sim_backend.pybullet.backend import PyBulletArm

TOUCH_DISTANCE = 0.002  # m: the tip counts as touching a goal this close
PROBE_RADIUS = 1e-4  # m: the point probe used to measure distances to goal surfaces
FAR = 5.0  # m: farther than any goal can be from the tip
TRUTH_NEAR = 0.001  # m: near plane of the visibility render (the camera's own is 1 cm)


class PyBulletTruth:
    """`SimulatorTruth` for a `PyBulletArm`."""

    def __init__(self, arm: PyBulletArm) -> None:
        self._arm = arm
        self._probe: int | None = None

    def true_tip_pose(self) -> Array:
        return self._arm.true_tip()

    def true_camera_pose(self) -> Array:
        """Noise-free T_world_cam (4, 4), OpenCV axes."""
        return camera_from_tip(self._arm.true_tip(), self._arm.arm.camera)

    def tip_frame(self) -> CameraView:
        """The tip camera's view rendered as `capture` renders it, with the noise-free camera
        pose: for the scorer's pictures. It reads no sensor, so it draws none of the noise
        the robot's own readings do (a capture would, and a picture taken while a reach runs
        would then change every sensed pose after it)."""
        a = self._arm
        with a._lock:
            T = self.true_camera_pose()
            frame = render(a.client, T, a.arm.camera, a.scene_lighting)
            return CameraView(rgb=frame.rgb, T_world_cam=T, K=a.arm.camera.K, stamp=a._sim_time)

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
        pairs = a._self_pairs
        return ContactReport(
            rigid=tuple(sorted(rigid)),
            soft=tuple(sorted(soft)),
            soft_links=len(soft_links),
            tip_goals=tuple(sorted(tips)),
            self_pairs=tuple(sorted(pairs.names[k] for k in pairs.touching(pb, a._arm_id))),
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

    # -- scoring (evaluation only) ---------------------------------------------------------
    def _goal_body(self, goal: str) -> int:
        bodies = self._arm._bodies.goals
        if goal not in bodies:
            raise SceneError(f"no goal object {goal!r} in this scene; goals: {sorted(bodies)}")
        return bodies[goal]

    def surface_distance(self, goal: str, p_world: Array) -> float:
        """Distance (m) from the point `p_world` (3,) to goal `goal`'s collision surface
        (PyBullet closest points against a point probe; negative inside the object)."""
        pb = self._arm.client
        body = self._goal_body(goal)
        if self._probe is None:  # one per world: a reset makes a new PyBulletTruth
            self._probe = int(pb.createCollisionShape(pb.GEOM_SPHERE, radius=PROBE_RADIUS))
        hits = pb.getClosestPoints(
            bodyA=-1,
            bodyB=body,
            distance=FAR,
            collisionShapeA=self._probe,
            collisionShapePositionA=[float(x) for x in p_world],
        )
        if not hits:
            return FAR
        return float(min(h[8] for h in hits)) + PROBE_RADIUS

    def visible_pixels(self, goal: str, T_world_cam: Array) -> int:
        """Pixels of goal `goal` in a truth segmentation render from `T_world_cam` (4, 4),
        at the tip camera's resolution with a 1 mm near plane: occluders hide it, out of view
        counts 0."""
        body = self._goal_body(goal)
        a = self._arm
        cam = a.arm.camera.model_copy(update={"near": TRUTH_NEAR})  # close goals not clipped
        frame = render(a.client, T_world_cam, cam, a.scene_lighting, with_truth=True)
        assert frame.segmentation is not None
        return int(np.count_nonzero((frame.segmentation & 0xFFFFFF) == body))

    def contact_tally(self) -> ContactTally:
        """Contacts observed during motions since the last reset."""
        return self._arm.contact_tally.report()

    def snapshot(self, goal: str, T_world_tip: Array | None = None) -> TruthSnapshot:
        """The scoring facts about `goal` now, from the true tip pose (or `T_world_tip`
        (4, 4), for hand-built situations: the contacts are always the arm's own)."""
        a = self._arm
        with a._lock:
            T = self.true_tip_pose() if T_world_tip is None else np.asarray(T_world_tip, float)
            body = self._goal_body(goal)
            centre = np.asarray(a.client.getBasePositionAndOrientation(body)[0], float)
            p = T[:3, 3]
            c = self.contacts()
            T_cam = camera_from_tip(T, a.arm.camera)
            to_goal = centre - T_cam[:3, 3]
            cos_ahead = float(T_cam[:3, 2] @ to_goal) / max(1e-9, float(np.linalg.norm(to_goal)))
            half_fov = np.radians(min(a.arm.camera.hfov_deg, a.arm.camera.vfov_deg) / 2)
            return TruthSnapshot(
                goal=goal,
                tip_position_m=tuple(float(x) for x in p),
                tip_z=tuple(float(x) for x in T[:3, 2]),
                goal_centre_m=tuple(float(x) for x in centre),
                centre_distance_m=float(np.linalg.norm(p - centre)),
                surface_distance_m=self.surface_distance(goal, p),
                visible_pixels=self.visible_pixels(goal, T_cam),
                camera_surface_distance_m=self.surface_distance(goal, T_cam[:3, 3]),
                goal_ahead=cos_ahead >= float(np.cos(half_fov)),
                tip_contact=goal in c.tip_goals,
                rigid_now=c.rigid,
                soft_now=c.soft,
                self_now=c.self_pairs,
                tally=self.contact_tally(),
            )
