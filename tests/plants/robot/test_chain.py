"""The compiled forward-kinematics chain (hgdl.plants.robot.chain) gives numpy's bits."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.plants.robot import chain
from hgdl.plants.robot import kinematics as k


def _numpy_pose(q: np.ndarray) -> np.ndarray:
    pose = k.numpy_chain(k.link_transforms(q), 6).copy()
    pose[..., :3, 3] += k.TOOL_OFFSET * pose[..., :3, 2]
    return pose


def test_the_compiled_chain_is_used_on_this_machine() -> None:
    # gcc is part of the set-up, and numpy's BLAS here multiplies 4 x 4 matrices by fused
    # multiply-adds: the load-time check must pass (else e4 silently runs the slower chain)
    assert chain.kernel() is not None
    assert k.compiled_chain() is chain.kernel()


@pytest.mark.parametrize("shape", [(16,), (3, 200), (1, 17)])
def test_forward_kinematics_gives_numpy_bits(shape: tuple[int, ...]) -> None:
    q = np.random.default_rng(len(shape)).uniform(-np.pi, np.pi, shape + (6,))
    q[0] = 0.0  # exact zeros, +-0 entries of the links
    np.testing.assert_array_equal(k.forward_kinematics(q), _numpy_pose(q))
    frame6 = k.forward_kinematics(q, tool=False)
    np.testing.assert_array_equal(frame6, k.numpy_chain(k.link_transforms(q), 6))


def test_a_chain_unlike_numpy_is_not_used(monkeypatch: pytest.MonkeyPatch) -> None:
    # the load-time check compares with numpy's chain: a different product is refused
    k.compiled_chain.cache_clear()
    monkeypatch.setattr(k, "numpy_chain", lambda links, count: np.zeros(links.shape[:-3] + (4, 4)))
    try:
        assert k.compiled_chain() is None
    finally:
        monkeypatch.undo()
        k.compiled_chain.cache_clear()
    assert k.compiled_chain() is not None


def test_without_the_compiled_chain_the_same_poses(monkeypatch: pytest.MonkeyPatch) -> None:
    q = np.random.default_rng(9).uniform(-2.0, 2.0, (40, 6))
    fast = k.forward_kinematics(q)
    monkeypatch.setattr(k, "compiled_chain", lambda: None)
    np.testing.assert_array_equal(k.forward_kinematics(q), fast)


def test_compiled_path_segments_are_numpy_tips_and_norm() -> None:
    # fk_segments: each pose's chain, tip p + offset z, and sqrt((dx dx + dy dy) + dz dz) of
    # consecutive tips: numpy's forward kinematics, diff and linalg.norm, bit for bit.
    function = k.compiled_chain()
    assert function is not None
    q = np.random.default_rng(9).uniform(-np.pi, np.pi, (5, 37, 6))
    tips = _numpy_pose(q)[..., :3, 3]
    expected = np.linalg.norm(np.diff(tips, axis=-2), axis=-1)
    got = chain.segments(function, np.cos(q), np.sin(q), k.GEOMETRY, k.TOOL_OFFSET)
    np.testing.assert_array_equal(got, expected)
