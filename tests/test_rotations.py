"""Rotation helpers: known answers and properties (hypothesis)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipeline.rotations import (
    axis_quat,
    euler_to_matrix,
    euler_to_quat,
    matrix_to_quat,
    quat_angle,
    quat_conjugate,
    quat_multiply,
    quat_normalize,
    quat_rotate,
    quat_to_euler,
    quat_to_matrix,
    slerp,
)

SEQS = ["x", "y", "z"] + ["".join(p) for n in (2, 3) for p in itertools.permutations("xyz", n)]
angle = st.floats(-2 * np.pi, 2 * np.pi, allow_nan=False)
quat = (
    arrays(np.float64, 4, elements=st.floats(-1, 1, allow_nan=False))
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(quat_normalize)
)


def same_rotation(q1, q2, atol=1e-9):
    return quat_angle(q1, q2) < atol


def test_axis_rotations_known_answers():
    # Rx(90) takes y to z, Ry(90) takes z to x, Rz(90) takes x to y (right-handed)
    h = np.pi / 2
    np.testing.assert_allclose(euler_to_matrix([h], "x") @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(euler_to_matrix([h], "y") @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(euler_to_matrix([h], "z") @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_sequence_applies_rotations_in_order_about_fixed_axes():
    a, b, c = 0.3, -0.7, 1.1
    rx, ry, rz = (euler_to_matrix([v], s) for v, s in ((a, "x"), (b, "y"), (c, "z")))
    np.testing.assert_allclose(euler_to_matrix([a, b, c], "xyz"), rz @ ry @ rx, atol=1e-15)
    np.testing.assert_allclose(euler_to_matrix([c, b, a], "zyx"), rx @ ry @ rz, atol=1e-15)
    np.testing.assert_allclose(euler_to_matrix([a, c], "xz"), rz @ rx, atol=1e-15)
    np.testing.assert_allclose(euler_to_matrix(np.zeros(0), ""), np.eye(3))


def test_matches_scipy_extrinsic_convention():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(1)
    for seq in [s for s in SEQS if len(s) == 3]:
        ang = rng.uniform(-3, 3, (50, 3))
        np.testing.assert_allclose(euler_to_matrix(ang, seq), Rotation.from_euler(seq, ang).as_matrix(), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(quat, quat, quat)
def test_composition_is_associative_and_matches_matrices(p, q, r):
    assert same_rotation(quat_multiply(quat_multiply(p, q), r), quat_multiply(p, quat_multiply(q, r)))
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(p, q)), quat_to_matrix(p) @ quat_to_matrix(q), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(quat, arrays(np.float64, 3, elements=st.floats(-10, 10, allow_nan=False)))
def test_inverse_and_rotate(q, v):
    assert same_rotation(quat_multiply(q, quat_conjugate(q)), np.array([0.0, 0, 0, 1]))
    np.testing.assert_allclose(quat_rotate(q, v), quat_to_matrix(q) @ v, atol=1e-10)
    np.testing.assert_allclose(quat_rotate(quat_conjugate(q), quat_rotate(q, v)), v, atol=1e-10)


@settings(max_examples=300, deadline=None)
@given(quat)
def test_quat_matrix_round_trip(q):
    m = quat_to_matrix(q)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(m) == pytest.approx(1.0)
    assert same_rotation(matrix_to_quat(m), q)


def test_matrix_to_quat_half_turns():
    for axis in "xyz":
        m = euler_to_matrix([np.pi], axis)
        assert same_rotation(matrix_to_quat(m), axis_quat(axis, np.pi))


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([s for s in SEQS if len(s) == 3]), angle, st.floats(-1.55, 1.55), angle)
def test_three_axis_euler_round_trip(seq, a, b, c):
    q = euler_to_quat([a, b, c], seq)
    back = quat_to_euler(q, seq)
    assert same_rotation(euler_to_quat(back, seq), q, atol=1e-8)
    # with the input as the reference the same angles come back (whole turns included)
    np.testing.assert_allclose(quat_to_euler(q, seq, reference=[a, b, c]), [a, b, c], atol=1e-8)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from([s for s in SEQS if len(s) < 3]), st.lists(angle, min_size=2, max_size=2))
def test_fewer_axes_round_trip_exactly_inside_their_family(seq, ang):
    ang = np.array(ang[: len(seq)])
    q = euler_to_quat(ang, seq)
    np.testing.assert_allclose(quat_to_euler(q, seq, reference=ang), ang, atol=1e-8)


def test_gimbal_lock_still_reproduces_the_rotation():
    for seq in [s for s in SEQS if len(s) == 3]:
        for b in (np.pi / 2, -np.pi / 2):
            q = euler_to_quat([0.4, b, -0.9], seq)
            assert same_rotation(euler_to_quat(quat_to_euler(q, seq), seq), q, atol=1e-7)


def test_slerp_known_answer_and_endpoints():
    q0, q1 = axis_quat("x", 0.0), axis_quat("x", np.deg2rad(80))
    assert same_rotation(slerp(q0, q1, 0.25), axis_quat("x", np.deg2rad(20)))
    assert same_rotation(slerp(q0, q1, 0.0), q0) and same_rotation(slerp(q0, q1, 1.0), q1)


def test_slerp_takes_the_short_way_for_sign_flipped_inputs():
    """170 deg and 190 deg about z are 20 deg apart; their midpoint is 180 deg, not 0 deg."""
    q0 = axis_quat("z", np.deg2rad(170))
    q1 = -axis_quat("z", np.deg2rad(190))  # the same rotation written in the other hemisphere
    assert np.dot(q0, q1) < 0
    mid = slerp(q0, q1, 0.5)
    assert same_rotation(mid, axis_quat("z", np.pi), atol=1e-12)
    assert same_rotation(slerp(q0, -q0, 0.5), q0)  # q and -q: no motion at all


@settings(max_examples=200, deadline=None)
@given(quat, quat, st.floats(0, 1))
def test_slerp_is_on_the_geodesic(q0, q1, a):
    q = slerp(q0, q1, a)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    total = quat_angle(q0, q1)
    assert quat_angle(q0, q) + quat_angle(q, q1) == pytest.approx(total, abs=1e-7)
    assert quat_angle(q0, q) == pytest.approx(a * total, abs=1e-7)
