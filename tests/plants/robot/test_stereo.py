"""Parallel stereo and event e3 (Appendix A.3, eqs A.8-A.10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hgdl.plants.robot import geometry as g
from hgdl.plants.robot.stereo import (
    image_noise,
    image_noises,
    locate_object,
    nominal_image,
    stereo_estimate,
    triangulate,
)
from hgdl.plants.robot.world import StrutWorld
from hgdl.protocol import Batch

TOLERANCE = 0.005  # the thesis's specification |Z1 - Z2| < 5 mm
A31 = {"resolution_error": 0.5, "spot_noise_on": 0.20, "spot_noise_off": 0.40,
       "spot_coverage": 0.4}
A32 = {"resolution_error": 0.46, "spot_noise_on": 0.05, "spot_noise_off": 0.30,
       "spot_coverage": 0.4}


def batch_of(world: StrutWorld, n: int, seed: int, first: int = 0) -> Batch:
    runs = np.arange(first, first + n)
    rngs = tuple(np.random.default_rng([seed, int(i)]) for i in runs)
    states = tuple({"lights": world.lights} for _ in runs)
    return Batch(runs, 0, (world,) * n, rngs, states)


def test_triangulation_inverts_projection() -> None:
    image = nominal_image(g.STRUT_IN_WORLD)
    points = triangulate(image)
    expected = g.strut_extremes(np.linalg.inv(g.CAMERA_IN_WORLD) @ g.STRUT_IN_WORLD)
    np.testing.assert_allclose(points, expected, atol=1e-12)


def test_noise_free_estimate_is_the_true_pose() -> None:
    disagreement, estimate = stereo_estimate(nominal_image(g.STRUT_IN_WORLD)[None])
    assert disagreement[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(estimate[0], g.STRUT_IN_WORLD, atol=1e-12)


def test_one_pixel_of_disparity_is_4_85_mm_of_depth() -> None:
    image = nominal_image(g.STRUT_IN_WORLD)
    wider, narrower = image.copy(), image.copy()
    wider[:, 1] += g.PIXEL_WIDTH  # Y^l one pixel more: disparity + 1 pixel
    narrower[:, 1] -= g.PIXEL_WIDTH
    # central difference: Z^2 |d delta| / (lambda B) at Z = 1.97 m
    step = (triangulate(narrower)[0, 2] - triangulate(wider)[0, 2]) / 2
    assert step == pytest.approx(4.85e-3, abs=0.01e-3)
    # lateral resolution: one pixel of X^l at 1.97 m
    assert pytest.approx(1.23e-3, abs=0.01e-3) == 1.97 * g.PIXEL_WIDTH / g.FOCAL_LENGTH


def _pass_probability(delta0: float, shifts: tuple[float, float], rho: float,
                      grid: int) -> float:
    """P(|Z(delta0 + e1) - Z(delta0 + e2)| < 5 mm), e_i = t_i + shift_i, t_i the difference of
    two independent U[-rho pw, rho pw] (triangular on [-2 rho pw, 2 rho pw]), by quadrature."""
    bl = g.BASELINE * g.FOCAL_LENGTH
    if rho == 0:
        return float(abs(bl / (delta0 + shifts[0]) - bl / (delta0 + shifts[1])) < TOLERANCE)
    width = 2 * rho * g.PIXEL_WIDTH
    t = np.linspace(-width, width, grid)
    weight = 1 - np.abs(t) / width
    weight /= weight.sum()
    z1 = bl / (delta0 + t + shifts[0])
    z2 = bl / (delta0 + t + shifts[1])
    ok = np.abs(z1[:, None] - z2[None, :]) < TOLERANCE
    return float(weight @ ok @ weight)


def _spot_shift(coverage: float) -> dict[float, float]:
    """Distribution of one disparity's spot-noise error Y^l - Y^r in a spot-noise run: each
    coordinate is off by -1, 0, +1 pixel with probabilities c/2, 1 - c, c/2."""
    pw = g.PIXEL_WIDTH
    one = {-pw: coverage / 2, 0.0: 1 - coverage, pw: coverage / 2}
    shift: dict[float, float] = {}
    for a, pa in one.items():
        for b, pb in one.items():
            shift[a - b] = shift.get(a - b, 0.0) + pa * pb
    return shift


def analytic_reliability(parameters: dict, lights: str) -> float:
    """e3's reliability computed independently of the simulation (quadrature / enumeration).

    Only the disparities matter for the specification; each gets the difference of two
    resolution errors (triangular) plus, in a spot-noise run, the difference of two spot errors.
    """
    image = nominal_image(g.STRUT_IN_WORLD)
    delta0 = float(image[0, 1] - image[0, 3])
    assert delta0 == pytest.approx(float(image[1, 1] - image[1, 3]))  # strut parallel to images
    rho, fraction = parameters["resolution_error"], parameters[f"spot_noise_{lights}"]
    shift = _spot_shift(parameters["spot_coverage"])
    base = _pass_probability(delta0, (0.0, 0.0), rho, 1201)
    spot = sum(p1 * p2 * _pass_probability(delta0, (s1, s2), rho, 1201)
               for s1, p1 in shift.items() for s2, p2 in shift.items())
    return (1 - fraction) * base + fraction * spot


def test_closed_form_without_resolution_error() -> None:
    # no resolution error, full coverage: only equal disparity shifts (-2, 0, +2 pixels with
    # probabilities 1/4, 1/2, 1/4) pass in a spot run, probability 3/8
    full = {"resolution_error": 0.0, "spot_noise_on": 0.05, "spot_noise_off": 0.30,
            "spot_coverage": 1.0}
    assert analytic_reliability(full, "on") == pytest.approx(1 - 0.05 * 5 / 8)
    assert analytic_reliability(full, "off") == pytest.approx(1 - 0.30 * 5 / 8)
    # without resolution error no spot-free run fails, so 1 - f bounds the reliability: the
    # thesis's closed loop (f = 5 %) cannot reach Table 7.3's 0.93
    for coverage in (0.2, 0.4, 0.7, 1.0):
        assert analytic_reliability({**full, "spot_coverage": coverage}, "on") >= 0.95


def test_calibrated_values_are_table_7_3() -> None:
    # the file's parameters (docs/robot.md): within 0.01 of Table 7.3's 0.85 and 0.93 with the
    # lights on; with the lights off J(production 0) = 1 - R(a32) + 0.35 > 0.5 = J(production 1)
    assert analytic_reliability(A31, "on") == pytest.approx(0.85, abs=0.01)
    assert analytic_reliability(A32, "on") == pytest.approx(0.93, abs=0.01)
    assert 1 - analytic_reliability(A32, "off") + 0.35 > 0.5


@pytest.mark.parametrize(
    ("parameters", "lights"),
    [(A31, "on"), (A31, "off"), (A32, "on"), (A32, "off")],
    ids=["a31-on", "a31-off", "a32-on", "a32-off"],
)
def test_reliability_matches_analytic_value(parameters: dict, lights: str) -> None:
    world = StrutWorld()
    world.lights = lights
    n = 20000
    outputs = locate_object(batch_of(world, n, seed=11), **parameters)
    measured = float(np.mean(outputs["depth_disagreement"] < TOLERANCE))
    expected = analytic_reliability(parameters, lights)
    standard_error = math.sqrt(expected * (1 - expected) / n)
    assert abs(measured - expected) < 4 * standard_error + 1e-3  # 1e-3: quadrature error bound


def test_estimate_written_to_world_and_close_to_truth() -> None:
    world = StrutWorld()
    world.begin_task({"lights": "on"}, np.random.default_rng(0))
    locate_object(batch_of(world, 1, seed=3), **A31)
    error = np.linalg.inv(world.estimate) @ world.true_pose
    # open loop, at most 1.5 pixels per coordinate: millimetres, not centimetres
    assert np.linalg.norm(error[:3, 3]) < 0.02
    np.testing.assert_allclose(world.estimate[:3, :3].T @ world.estimate[:3, :3], np.eye(3),
                               atol=1e-12)


def test_registration_error_moves_the_estimate_sideways_by_its_lever_arm() -> None:
    # Images from the true camera pose T_c^w R(phi), estimate with the calibrated T_c^w: to first
    # order the estimated strut moves by r x (R_c phi), r = strut origin - camera origin, so its
    # offset along a horizontal unit vector n across the strut is (n x r) . (R_c phi), standard
    # deviation sigma |n x r| (about 1.97 sigma at 1.97 m).  Closed loop, no spot noise.
    sigma, n = 0.9e-3, 4000
    rng = np.random.default_rng(21)
    worlds = []
    for _ in range(n):
        world = StrutWorld(camera_registration_error=sigma)
        world.begin_task({"lights": "on"}, rng)
        worlds.append(world)
    runs = np.arange(n)
    batch = Batch(runs, 0, tuple(worlds), tuple(np.random.default_rng([9, int(i)]) for i in runs),
                  tuple({"lights": "on"} for _ in runs))
    out = locate_object(batch, resolution_error=0.0, spot_noise_on=0.0, spot_noise_off=0.0,
                        spot_coverage=0.0)
    # a tilt phi changes the depth difference of the extremes by about |phi| d: standard deviation
    # sigma d (0.2 mm), far inside the 5 mm specification; none beyond 6 of them
    assert np.all(out["depth_disagreement"] < 6 * sigma * g.STRUT_LENGTH)
    dy, yaw = g.grasp_error(np.stack([w.estimate for w in worlds]), g.STRUT_IN_WORLD)
    across = g.STRUT_IN_WORLD[:3, 1]  # Y_s: horizontal, across the strut
    lever = g.STRUT_IN_WORLD[:3, 3] - g.CAMERA_IN_WORLD[:3, 3]
    expected = sigma * float(np.linalg.norm(np.cross(across, lever)))
    assert 1.96 * sigma < expected < 1.98 * sigma
    # the sample standard deviation of n normal values has standard error sigma / sqrt(2 n)
    assert float(np.std(dy)) == pytest.approx(expected, rel=4 / math.sqrt(2 * n))
    assert abs(float(np.mean(dy))) < 4 * expected / math.sqrt(n)
    assert float(np.max(np.abs(yaw))) < 6 * sigma  # the yaw error is the angle itself


def test_results_do_not_depend_on_batching() -> None:
    world = StrutWorld()
    whole = locate_object(batch_of(world, 10, seed=5), **A31)["depth_disagreement"]
    first = locate_object(batch_of(world, 4, seed=5), **A31)["depth_disagreement"]
    rest = locate_object(batch_of(world, 6, seed=5, first=4), **A31)["depth_disagreement"]
    np.testing.assert_array_equal(whole, np.concatenate([first, rest]))


def test_misspelled_or_invalid_parameters_are_rejected() -> None:
    from hgdl.errors import HgdlRuntimeError

    world = StrutWorld()
    with pytest.raises(TypeError):
        locate_object(batch_of(world, 1, seed=0), resolution_error=0.0, spot_noise_on=0.05,
                      spot_noise_of=0.3, spot_coverage=0.4)
    with pytest.raises(HgdlRuntimeError):
        locate_object(batch_of(world, 1, seed=0), resolution_error=0.0, spot_noise_on=1.5,
                      spot_noise_off=0.3, spot_coverage=0.4)
    with pytest.raises(HgdlRuntimeError, match="resolution_error"):
        locate_object(batch_of(world, 1, seed=0), resolution_error=2.0, spot_noise_on=0.05,
                      spot_noise_off=0.3, spot_coverage=0.4)


@pytest.mark.parametrize("trial", range(12))
def test_batched_image_noise_has_each_runs_bits_and_leaves_its_stream_as_image_noise(
    trial: int,
) -> None:
    """image_noises (raw outputs made doubles over the batch) against image_noise run by run,
    after earlier draws of every kind (an odd number of 32-bit halves among them)."""
    b = 1 + 2 * trial
    batched = [np.random.default_rng([trial, r]) for r in range(b)]
    alone = [np.random.default_rng([trial, r]) for r in range(b)]
    for r, pair in enumerate(zip(batched, alone, strict=True)):
        for rng in pair:
            rng.normal(size=1 + r % 4)
            if r % 3 == 1:
                rng.integers(0, 2, 3)
    fractions = [(0.05, 0.3, 0.0, 1.0)[(trial + r) % 4] for r in range(b)]
    coverage, resolution = (0.4, 0.0, 1.0)[trial % 3], (0.46, 0.5, 1.0)[trial % 3]
    got = image_noises(batched, resolution_error=resolution, spot_fractions=fractions,
                       spot_coverage=coverage)
    want = np.stack([image_noise(h, resolution_error=resolution, spot_fraction=f,
                                 spot_coverage=coverage)
                     for h, f in zip(alone, fractions, strict=True)])
    assert got.shape == (b, 2, 4)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
    for mine, theirs in zip(batched, alone, strict=True):
        assert mine.bit_generator.state == theirs.bit_generator.state
    other = [np.random.Generator(np.random.MT19937(trial))]  # not a PCG64: run by run
    twin = np.random.Generator(np.random.MT19937(trial))
    assert np.array_equal(
        image_noises(other, resolution_error=0.5, spot_fractions=[0.4], spot_coverage=0.4)[0],
        image_noise(twin, resolution_error=0.5, spot_fraction=0.4, spot_coverage=0.4))
