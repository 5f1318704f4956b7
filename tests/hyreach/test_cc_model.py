"""Properties of the constant-curvature soft model."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hyreach import DEFAULT_ARM
from hyreach.cc_model import (
    cc_from_tip_position,
    cc_to_pressures,
    cc_transform,
    net_bending,
    pressures_to_cc,
)

kappas = st.floats(0.0, 40.0)
phis = st.floats(-np.pi, np.pi)
arcs = st.floats(0.0, 0.3)


@given(kappas, phis, arcs)
def test_cc_transform_is_a_proper_rigid_transform(kappa, phi, s):
    T = cc_transform(kappa, phi, s)
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0.999999
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])


@given(phis, arcs)
def test_zero_curvature_is_the_straight_segment(phi, s):
    T = cc_transform(0.0, phi, s)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0, 0, s], atol=1e-12)
    # and the limit is continuous: a tiny curvature is almost straight, without NaNs
    T_eps = cc_transform(1e-9, phi, s)
    assert np.isfinite(T_eps).all()
    np.testing.assert_allclose(T_eps, T, atol=1e-9)


@settings(max_examples=50)
@given(st.floats(0.5, 30.0), phis, st.floats(0.01, 0.25))
def test_tangent_is_the_derivative_of_position_and_arc_length_is_kept(kappa, phi, s):
    ss = np.linspace(0.0, s, 2001)
    T = cc_transform(kappa, phi, ss)
    p = T[:, :3, 3]
    d = np.gradient(p, ss, axis=0)
    np.testing.assert_allclose(d[1:-1], T[1:-1, :3, 2], atol=1e-4)
    np.testing.assert_allclose(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)), s, rtol=1e-5)


def test_the_bend_has_no_torsion_and_phi_is_its_direction():
    T = cc_transform(10.0, np.pi / 2, 0.2)
    # bending towards +y: tip moves to +y, tangent tilts to +y, x axis stays put
    assert T[1, 3] > 0.05 and abs(T[0, 3]) < 1e-12
    np.testing.assert_allclose(T[:3, 0], [1, 0, 0], atol=1e-12)


def test_pressurising_a_chamber_bends_away_from_it():
    soft = DEFAULT_ARM.soft
    for i, angle in enumerate(np.deg2rad(soft.chamber_angles_deg)):
        p = np.zeros((1, 3))
        p[0, i] = soft.pressure_max
        kappa, phi = pressures_to_cc(p, soft)
        assert kappa[0] > 0
        tip = cc_transform(kappa[0], phi[0], soft.length)[:3, 3]
        towards_chamber = np.array([np.cos(angle), np.sin(angle)])
        assert tip[:2] @ towards_chamber < -0.05


def test_equal_pressures_cancel():
    m, _ = net_bending(np.full((1, 3), 60.0), DEFAULT_ARM.soft)
    assert m[0] < 1e-12


@settings(max_examples=60)
@given(st.floats(0.0, 13.5), phis)  # reachable in every bending direction (13.8 m^-1 at worst)
def test_cc_to_pressures_inverts_pressures_to_cc(kappa, phi):
    soft = DEFAULT_ARM.soft
    p = cc_to_pressures(np.array([kappa]), np.array([phi]), soft)
    assert (p >= 0).all() and (p <= soft.pressure_max + 1e-9).all()
    k2, phi2 = pressures_to_cc(p, soft)
    np.testing.assert_allclose(k2, kappa, atol=1e-6)
    if kappa > 1e-3:
        assert abs(np.angle(np.exp(1j * (phi2[0] - phi)))) < 1e-6


@settings(max_examples=60)
@given(st.floats(0.01, 15.0), phis)
def test_tip_position_inversion_recovers_the_arc(kappa, phi):
    p = cc_transform(kappa, phi, 0.2)[:3, 3]
    k2, phi2 = cc_from_tip_position(p[None])
    np.testing.assert_allclose(k2[0], kappa, rtol=1e-9, atol=1e-9)
    assert abs(np.angle(np.exp(1j * (phi2[0] - phi)))) < 1e-6
