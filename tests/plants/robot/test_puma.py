"""PUMA 560 rigid-body dynamics (hgdl.plants.robot.puma).

The reference torques were computed once, outside hgdl, from an independent Lagrangian model:
the AKB parameters of plants.md, a separately written chain of 4x4 modified-DH transforms,
kinetic energy sum(m v_c^2 / 2 + w^T I w / 2 + Jm G^2 qd^2 / 2), potential energy
sum(m g z_c), and tau = d/dt(dL/dqd) - dL/dq by symbolic differentiation (CasADi SX).
"""

from __future__ import annotations

import casadi
import numpy as np
import pytest

from hgdl.plants.robot import puma

# (q [rad], qd [rad/s], qdd [rad/s^2], tau [N m]) from the independent Lagrangian model.
REFERENCE = [
    (
        [-0.155053, -3.080682, 0.134899, -2.220216, -2.004301, 0.391432],
        [0.131051, 0.375543, 1.819064, 1.964176, -0.693324, -1.189519],
        [-2.112185, 2.298417, 1.152373, -4.014914, 2.723576, 4.229016],
        [-8.996140978142467, 56.33565314921132, 3.2347940619388473,
         -0.8197559411458456, 0.46617029059114157, 0.870765649716839],
    ),
    (
        [-2.100316, -1.767467, -2.487667, -1.950424, -0.487018, -1.649947],
        [-0.840037, -0.611151, 1.323324, 0.58823, 0.157839, -1.588481],
        [-2.180343, -3.724113, -1.94574, 3.636475, -1.557277, -2.314359],
        [-3.8860659901902905, -24.039893971074395, -10.32385899976453,
         0.7572970147545232, -0.27814975599457964, -0.4763603199373948],
    ),
    (
        [-0.73246, 1.098612, 2.801698, -0.549606, 1.954638, 1.690078],
        [1.85858, -0.166282, -0.75623, 0.565441, 0.218491, -1.494643],
        [3.930159, 0.238935, 2.552052, 4.395174, -1.921164, -3.7522],
        [12.031793471667774, -3.593626153250475, 9.075590660210544,
         0.9029464611878141, -0.33578430873226933, -0.7724650095265093],
    ),
    (
        [-1.289019, 2.845136, 2.313262, -0.839321, 0.043371, -2.170454],
        [-0.195421, 0.036294, 0.894978, 1.630671, 0.348095, -1.824082],
        [-4.508595, -4.777031, 2.413552, -3.707133, -2.371304, -4.337396],
        [-23.613306887194785, 9.056848630440385, 7.999009671855185,
         -0.759094640822288, -0.4284375799420593, -0.8931671489396988],
    ),
]  # fmt: skip


@pytest.mark.parametrize("q, qd, qdd, tau", REFERENCE)
def test_rnea_matches_independent_lagrangian(q, qd, qdd, tau) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_allclose(puma.rnea(q, qd, qdd), tau, rtol=0, atol=1e-11)


def test_rnea_is_vectorized() -> None:
    q, qd, qdd, tau = (np.array(column) for column in zip(*REFERENCE, strict=True))
    np.testing.assert_allclose(puma.rnea(q, qd, qdd), tau, atol=1e-11)


def test_gravity_by_hand_at_the_zero_position() -> None:
    # Upper arm horizontal along x, forearm up.  Joint 2 carries the link-2 moment
    # m2 g (a_2 * 0 + x_c2) plus links 3-6 at the elbow and beyond; joint 3 only sees the
    # forearm's small horizontal offsets.  Values by hand:
    #   tau2 = -g [17.4 * 0.068 + 4.8 * 0.4318 + (0.82 + 0.34 + 0.09) * (0.4318 - 0.0203)]
    #   tau3 = -g [4.8 * 0 + (0.82 + 0.34 + 0.09) * (-0.0203)]
    g = puma.GRAVITY
    tau2 = -g * (17.4 * 0.068 + 4.8 * 0.4318 + 1.25 * (0.4318 - 0.0203))
    tau3 = -g * (1.25 * -0.0203)
    expected = np.array([0.0, tau2, tau3, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(puma.gravity_torque(np.zeros(6)), expected, atol=1e-12)


def test_mass_matrix_is_symmetric_positive_definite_with_armature() -> None:
    rng = np.random.default_rng(3)
    m = puma.mass_matrix(rng.uniform(-np.pi, np.pi, (50, 6)))
    np.testing.assert_allclose(m, np.swapaxes(m, -1, -2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    assert np.all(np.diagonal(m, axis1=-2, axis2=-1) >= puma.ARMATURE)
    np.testing.assert_allclose(puma.ARMATURE, [1.14, 4.75, 0.86, 0.20, 0.18, 0.21], atol=6e-3)


def test_forward_dynamics_inverts_rnea() -> None:
    rng = np.random.default_rng(4)
    q, qd, qdd = (rng.uniform(-2, 2, (20, 6)) for _ in range(3))
    np.testing.assert_allclose(puma.forward_dynamics(q, qd, puma.rnea(q, qd, qdd)), qdd, atol=1e-11)


def test_casadi_and_numpy_agree() -> None:
    q, qd, tau = (casadi.SX.sym(name, 6) for name in ("q", "qd", "tau"))
    functions = casadi.Function(
        "dynamics",
        [q, qd, tau],
        [puma.rnea(q, qd, tau), puma.forward_dynamics(q, qd, tau), puma.mass_matrix(q)],
    )
    rng = np.random.default_rng(5)
    for _ in range(3):
        x, v, t = (rng.uniform(-2, 2, 6) for _ in range(3))
        inverse, forward, mass = (np.array(out) for out in functions(x, v, t))
        np.testing.assert_allclose(inverse.ravel(), puma.rnea(x, v, t), atol=1e-12)
        np.testing.assert_allclose(forward.ravel(), puma.forward_dynamics(x, v, t), atol=1e-10)
        np.testing.assert_allclose(mass, puma.mass_matrix(x), atol=1e-12)


def _energy_drift(step: float, gravity: float, duration: float = 1.0) -> tuple[float, float]:
    """Max relative energy change of the free arm (tau = 0) over ``duration`` under RK4."""
    q, qd = casadi.SX.sym("q", 6), casadi.SX.sym("qd", 6)
    zero = casadi.DM.zeros(6)

    def rate(a, b):  # type: ignore[no-untyped-def]
        return b, puma.forward_dynamics(a, b, zero, gravity=gravity)

    k1 = rate(q, qd)
    k2 = rate(q + step / 2 * k1[0], qd + step / 2 * k1[1])
    k3 = rate(q + step / 2 * k2[0], qd + step / 2 * k2[1])
    k4 = rate(q + step * k3[0], qd + step * k3[1])
    x = casadi.vertcat(q, qd)
    x_next = x + step / 6 * casadi.vertcat(
        k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0], k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]
    )
    rk4 = casadi.Function("rk4", [x], [x_next]).mapaccum(round(duration / step))
    x0 = np.r_[0.3, -0.8, 0.6, 0.2, 0.9, -0.4, 1.0, -1.5, 2.0, 3.0, -2.5, 4.0]
    states = np.vstack([x0, np.array(rk4(x0)).T])
    energy = puma.kinetic_energy(states[:, :6], states[:, 6:])
    if gravity:
        energy = energy + puma.potential_energy(states[:, :6], gravity)
    scale = puma.kinetic_energy(x0[:6], x0[6:])
    return float(np.max(np.abs(energy - energy[0])) / scale), float(np.abs(states[:, 6:]).max())


@pytest.mark.parametrize("gravity", [0.0, puma.GRAVITY])
def test_free_arm_conserves_energy_to_rk4_accuracy(gravity: float) -> None:
    # RK4's global error over a time T is O(T Omega^5 h^4), Omega the fastest rate of the motion
    # (bounded here by the largest joint speed): energy must stay within that bound, and
    # halving h must divide the drift by about 2^4 = 16 (accept 8..32).
    duration = 1.0
    coarse, omega = _energy_drift(0.008, gravity, duration)
    fine, _ = _energy_drift(0.004, gravity, duration)
    assert coarse < duration * omega**5 * 0.008**4
    assert fine < duration * omega**5 * 0.004**4
    assert 8.0 < coarse / fine < 32.0
