"""The pymunk world of the planar backend, in 2D plane coordinates (m, gravity along -y = world
-z; see `sim_backend.planar.geometry`).

- The rigid arm is three kinematic bodies (upper arm, forearm, wrist + mount) moved each step
  with the velocities that carry them to the next joint set-point, plus the static base column.
  Kinematic bodies do not collide with static ones, so rigid links pass through obstacles;
  their contacts are reported by `contacts`, as the scorer needs.
- The soft segment is `n_links` dynamic links (capsules of the segment's radius) and a distal
  end cap (camera and sensor) joined to each other and to the wrist by pivot joints with damped
  rotary springs at arc lengths 0, l, ..., L; the two end joints stand for half a link of
  material each and are twice as stiff, so a uniform moment puts every joint on the arc and
  turns the cap by the arc's full angle. The chambers' bending moment acts across every joint;
  the internal pairs cancel, so it is applied as one torque on the end cap (where the pressure
  pushes), reacted by the wrist. Rotary dampers from each body to the wrist damp the whole
  segment's sway (pymunk's per-joint damping cannot reach it). pymunk applies spring torques
  explicitly, so each body's rotary inertia is raised to at least 4 k dt^2 to keep them stable;
  equilibria do not depend on inertia.
- Scene sections (and the optional ground) are static shapes; the soft links collide with them
  and not with the arm itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pymunk

from hyreach.arm_description import ArmDescription
from hyreach.contacts import ContactReport
from hyreach.se3 import Array
from sim_backend.planar.config import PlanarConfig
from sim_backend.planar.geometry import PlanarGeometry, rot2
from sim_backend.planar.sections import Section

GROUND = "ground"
_ARM_GROUP = 1
_COLLISION_SLOP = 5e-4  # m of allowed overlap (pymunk's default, 0.1, assumes pixels)


class PlanarWorld:
    """One scene's physics. `q3` (3,) rad holds the rigid joints' current set-point."""

    def __init__(
        self,
        config: PlanarConfig,
        geometry: PlanarGeometry,
        q3: Array,
        sections: Sequence[Section],
        goal_names: frozenset[str],
    ) -> None:
        self.config, self.geo = config, geometry
        self.dt = config.time_step
        self.q3 = np.asarray(q3, dtype=float).copy()
        self.time = 0.0
        space = pymunk.Space()
        space.gravity = (0.0, -config.gravity)
        space.iterations = config.solver_iterations
        space.collision_slop = _COLLISION_SLOP
        self.space = space
        self._names: dict[pymunk.Shape, str] = {}
        self._goal_names = goal_names
        self._build_static(sections)
        self._build_rigid(config.arm)
        self._poses = self.geo.body_poses(self.q3)
        self._was_moving = False
        self._build_soft(config)

    # construction -------------------------------------------------------------------------

    def _build_static(self, sections: Sequence[Section]) -> None:
        body = self.space.static_body
        shapes: list[pymunk.Shape] = []
        for sec in sections:
            if sec.radius > 0:
                shape: pymunk.Shape = pymunk.Circle(body, sec.radius, tuple(sec.points[0]))
            else:
                shape = pymunk.Poly(body, [tuple(p) for p in sec.points])
            self._names[shape] = sec.name
            shapes.append(shape)
        if self.config.ground:
            floor = pymunk.Poly(body, [(-5.0, -0.1), (5.0, -0.1), (5.0, 0.0), (-5.0, 0.0)])
            self._names[floor] = GROUND
            shapes.append(floor)
        for shape in shapes:
            shape.friction = 1.0  # pymunk multiplies frictions: the soft side sets the value
        self.space.add(*shapes)

    def _build_rigid(self, arm: ArmDescription) -> None:
        arm_filter = pymunk.ShapeFilter(group=_ARM_GROUP)
        a, b, r = self.geo.base_link
        column = pymunk.Segment(self.space.static_body, a, b, r)
        column.filter = arm_filter
        self.space.add(column)
        angles, pos = self.geo.body_poses(self.q3)
        self.rigid_bodies: list[pymunk.Body] = []
        self.rigid_shapes: list[pymunk.Shape] = []
        for k, segments in enumerate(self.geo.links):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position, body.angle = tuple(pos[k]), float(angles[k])
            self.space.add(body)
            for a, b, r in segments:
                if math.dist(a, b) < 1e-9:  # the wrist's out-of-plane offset, seen end-on
                    shape: pymunk.Shape = pymunk.Circle(body, r, a)
                else:
                    shape = pymunk.Segment(body, a, b, r)
                shape.filter = arm_filter
                self.space.add(shape)
                self.rigid_shapes.append(shape)
            self.rigid_bodies.append(body)

    def _build_soft(self, config: PlanarConfig) -> None:
        n, soft, k = config.n_links, config.arm.soft, config.joint_stiffness
        link = soft.length / n
        joints = self.geo.soft_base[None] + np.arange(n + 1)[:, None] * link * self.geo.tangent
        wrist = self.rigid_bodies[-1]
        R, origin, pivot = rot2(wrist.angle), np.asarray(wrist.position), self.geo.pivots[2]
        arm_filter = pymunk.ShapeFilter(group=_ARM_GROUP)
        # pymunk applies spring torques explicitly: keep k dt^2 (1/I_a + 1/I_b) <= 1 (stable)
        inertia_floor = 4.0 * k * self.dt**2
        self.soft_bodies: list[pymunk.Body] = []
        self.soft_shapes: list[pymunk.Shape] = []
        self._link_segments: list[pymunk.Segment] = []
        parent = wrist
        for j in range(n + 1):
            cap = j == n  # the distal end cap: camera and sensor
            m = config.tip_mass if cap else config.link_mass
            m = max(m, 1e-4)
            centre = joints[j] if cap else (joints[j] + joints[j + 1]) / 2
            moment = m * (3 * soft.radius**2 + (0.0 if cap else link**2)) / 12
            body = pymunk.Body(m, max(moment, inertia_floor))
            body.position, body.angle = tuple(origin + R @ (centre - pivot)), wrist.angle
            if cap:
                shape: pymunk.Shape = pymunk.Circle(body, soft.radius)
            else:
                a, b = tuple(joints[j] - centre), tuple(joints[j + 1] - centre)
                shape = pymunk.Segment(body, a, b, soft.radius)
                self._link_segments.append(shape)
            shape.filter, shape.friction = arm_filter, config.friction
            # end joints stand for half a link of material each: twice the stiffness
            k_j = 2 * k if j in (0, n) else k
            pin = pymunk.PivotJoint(parent, body, tuple(origin + R @ (joints[j] - pivot)))
            spring = pymunk.DampedRotarySpring(parent, body, 0.0, k_j, config.joint_damping)
            sway = pymunk.DampedRotarySpring(wrist, body, 0.0, 0.0, config.sway_damping)
            for c in (pin, spring, sway):
                c.collide_bodies = False
            self.space.add(body, shape, pin, spring, sway)
            self.soft_bodies.append(body)
            self.soft_shapes.append(shape)
            parent = body

    # stepping -----------------------------------------------------------------------------

    def step(self, q3_next: Array, bend_torque: float) -> float:
        """Advance one time step, moving the rigid joints to `q3_next` (3,) rad and applying
        the chambers' bending torque (N m, 2D sense). Returns the largest soft-joint speed
        (rad/s) after the step."""
        dt = self.dt
        a0, p0 = self._poses
        moving = not np.array_equal(q3_next, self.q3)
        if moving or self._was_moving:
            a1, p1 = self.geo.body_poses(q3_next) if moving else (a0, p0)
            for k, body in enumerate(self.rigid_bodies):
                body.velocity = ((p1[k, 0] - p0[k, 0]) / dt, (p1[k, 1] - p0[k, 1]) / dt)
                body.angular_velocity = (a1[k] - a0[k]) / dt
            self._poses = (a1, p1)
        self._was_moving = moving
        self.soft_bodies[-1].torque = bend_torque
        self.space.step(dt)
        if moving:
            a1, p1 = self._poses
            for k, body in enumerate(self.rigid_bodies):  # remove the integrator's drift
                body.position, body.angle = (p1[k, 0], p1[k, 1]), a1[k]
            self.q3 = np.array(q3_next, dtype=float)
        self.time += dt
        return self.soft_joint_speed()

    def soft_joint_speed(self) -> float:
        """The largest relative angular velocity across a soft joint (rad/s)."""
        w_prev = self.rigid_bodies[-1].angular_velocity
        fastest = 0.0
        for body in self.soft_bodies:
            w = body.angular_velocity
            fastest = max(fastest, abs(w - w_prev))
            w_prev = w
        return fastest

    # readings -----------------------------------------------------------------------------

    def tip_2d(self) -> tuple[Array, float]:
        """The tip point (2,) m and the end cap's 2D angle (rad)."""
        cap = self.soft_bodies[-1]
        return np.asarray(cap.position), float(cap.angle)

    def true_tip_pose(self) -> Array:
        """Noise-free T_world_tip (4, 4)."""
        p, angle = self.tip_2d()
        return self.geo.pose_3d(p, angle)

    def soft_points(self) -> Array:
        """The soft backbone's joints in 2D (n_links + 1, 2) m, base to tip."""
        links = zip(self.soft_bodies[:-1], self._link_segments, strict=True)
        pts = [tuple(body.local_to_world(seg.a)) for body, seg in links]
        pts.append(tuple(self.soft_bodies[-1].position))
        return np.array(pts)

    def _touching(self, shape: pymunk.Shape) -> set[str]:
        return {
            self._names[hit.shape]
            for hit in self.space.shape_query(shape)
            if hit.shape in self._names
        }

    def contacts(self) -> ContactReport:
        """In-plane contacts between the arm and the scene's static shapes."""
        rigid: set[str] = set()
        for shape in self.rigid_shapes:
            rigid |= self._touching(shape)
        soft: set[str] = set()
        links = 0
        for shape in self.soft_shapes:
            hit = self._touching(shape)
            links += bool(hit)
            soft |= hit
        tip_goals = self._touching(self.soft_shapes[-1]) & self._goal_names
        return ContactReport(
            rigid=tuple(sorted(rigid)),
            soft=tuple(sorted(soft)),
            soft_links=links,
            tip_goals=tuple(sorted(tip_goals)),
        )
