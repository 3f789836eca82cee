"""Calibrate and measure the robot case study's emergent reliabilities (docs/robot.md).

Monte Carlo of the real plant simulations (stereo e3, minimum-jerk e4, computed-torque e1,
accommodation e2, hard grasp e5) in fixed contexts, so that each algorithm's reliability is
measured where the learned machine uses it:

* e3 (a31, a32): first event of the task, lights on and off;
* e1 (a11, a12): after e3(a32) and e4, lights on (the optimal task's prefix);
* e2 (a21-a24) and e5 (a51): after e3(a32) e4 e1(a12), lights on and off (the optimal task's
  prefix; with the lights off the worse stereo estimates reach the grasp), and after e4 e1(a12)
  with the rough estimate (production 1, skipping e3).

In one context every grasp algorithm starts from the same post-e1 states (common random
numbers) and draws its own force noise.  Every run has its own generator seeded with
``(seed, context, algorithm, run)``, so the figures do not depend on batching.  The
specifications are those of ``examples/robot.hgd``.

Run::

    .venv/bin/python bench/calibrate_robot.py --samples 2000 --seed 1994

Options set the calibrated quantities (contact stiffness Ke, rough-estimate joint noise) to
explore them; ``--json FILE`` also writes the figures as JSON (atomically).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

import hgdl.plants.robot.computed_torque as e1
from hgdl.environment.protocol import Batch
from hgdl.plants.robot import compliance, stereo, trajectory
from hgdl.plants.robot.world import ROUGH_JOINT_NOISE, StrutWorld

# Table 7.3, for comparison only
THESIS = {
    "a11": 0.77, "a12": 0.90, "a21": 0.80, "a22": 0.80, "a23": 0.50, "a24": 0.50,
    "a31": 0.85, "a32": 0.93, "a41": 1.00, "a51": 0.75,
}

# The algorithms' parameters and the events' specifications, as in examples/robot.hgd.
E3 = {
    "a31": {"closed_loop": 0, "spot_noise_on": 0.20, "spot_noise_off": 0.40},
    "a32": {"closed_loop": 1, "spot_noise_on": 0.05, "spot_noise_off": 0.30},
}
E1 = {"a11": {"kp": 100.0, "kv": 10.0}, "a12": {"kp": 100.0, "kv": 8.0}}
E2 = {
    "a21": {"B": 50.0, "K": 10.0, "position_widening": 0.2, "orientation_widening": 0.5},
    "a22": {"B": 30.0, "K": 10.0, "position_widening": 0.2, "orientation_widening": 0.5},
    "a23": {"B": 30.0, "K": 50.0, "position_widening": 0.1, "orientation_widening": 0.3},
    "a24": {"B": 50.0, "K": 50.0, "position_widening": 0.1, "orientation_widening": 0.3},
}
E5 = {"a51": {"position_widening": 0.0, "orientation_widening": 0.2}}
E1_TOLERANCE = 1e-5  # spec final_error^2 < 1e-5 m^2
E3_TOLERANCE = 0.005  # spec depth_disagreement < 5 mm
FORCE_TOLERANCE = 0.1  # spec force_error < 0.1 N


def e3_success(out: Mapping[str, np.ndarray]) -> np.ndarray:
    return np.asarray(out["depth_disagreement"]) < E3_TOLERANCE


def e1_success(out: Mapping[str, np.ndarray]) -> np.ndarray:
    return np.asarray(out["final_error"]) ** 2 < E1_TOLERANCE


def grasp_success(out: Mapping[str, np.ndarray]) -> np.ndarray:
    ok = (np.asarray(out["position_margin"]) > 0) & (np.asarray(out["orientation_margin"]) > 0)
    if "force_error" in out:
        ok &= np.asarray(out["force_error"]) < FORCE_TOLERANCE
    return ok


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a Bernoulli mean."""
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


class Context:
    """n worlds in one state, each with its own generators keyed by (seed, context, stream)."""

    def __init__(self, n: int, seed: int, index: int, lights: str, rough_joint_noise: float):
        self.n, self.seed, self.index, self.lights = n, seed, index, lights
        self.worlds = tuple(StrutWorld(rough_joint_noise=rough_joint_noise) for _ in range(n))
        begin = self.rngs(0)
        for world, rng in zip(self.worlds, begin.rngs, strict=True):
            world.begin_task({"lights": lights}, rng)

    def rngs(self, stream: int) -> Batch:
        """A batch over this context's worlds with fresh generators for ``stream``."""
        rngs = tuple(
            np.random.default_rng([self.seed, self.index, stream, i]) for i in range(self.n)
        )
        states = tuple({"lights": self.lights} for _ in range(self.n))
        return Batch(np.arange(self.n), 0, self.worlds, rngs, states)

    def run(self, function: Callable[..., Mapping[str, np.ndarray]], stream: int, **kw: float):
        return function(self.rngs(stream), **kw)

    def snapshot(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(w.tip.copy(), w.q.copy()) for w in self.worlds]

    def restore(self, saved: list[tuple[np.ndarray, np.ndarray]]) -> None:
        for world, (tip, q) in zip(self.worlds, saved, strict=True):
            world.tip, world.q = tip.copy(), q.copy()


def tip_error_sigma(reliability: float) -> float:
    """Per-axis standard deviation [m] of an isotropic Gaussian tip error that meets e1's
    specification |e|^2 < 1e-5 m^2 with probability ``reliability`` (|e| / sigma ~ chi_3)."""
    from scipy.stats import chi

    return math.sqrt(E1_TOLERANCE) / float(chi.ppf(reliability, 3))


def modelled_move(batch: Batch, *, kp: float, kv: float) -> dict[str, np.ndarray]:
    """The tip-error model standing in for e1 (``--tip-error-model``): the tool ends at the
    planned goal plus an isotropic Gaussian position error whose size makes e1 as reliable as
    Table 7.3 says (a11: 0.77, a12: 0.90); the orientation is the goal's."""
    from hgdl.plants.robot.kinematics import inverse_kinematics_nearest

    sigma = tip_error_sigma(THESIS["a11"] if kv == 10.0 else THESIS["a12"])
    error = np.full(len(batch), np.nan)
    for i, (world, rng) in enumerate(zip(batch.worlds, batch.rngs, strict=True)):
        offset = rng.normal(0.0, sigma, 3)
        tip = world.plan.goal_pose.copy()
        tip[:3, 3] += offset
        world.tip = tip
        world.q = inverse_kinematics_nearest(tip, world.q)
        error[i] = float(np.linalg.norm(offset))
    return {"final_error": error}


def measure(
    n: int,
    seed: int,
    contact_stiffness: float,
    rough_joint_noise: float,
    tip_error_model: bool = False,
) -> list[dict[str, object]]:
    """All rows of the calibration table (see the module docstring for the contexts)."""
    rows: list[dict[str, object]] = []
    move = modelled_move if tip_error_model else e1.computed_torque

    def record(algorithm: str, state: str, context: str, ok: np.ndarray) -> None:
        k = int(np.sum(ok))
        low, high = wilson(k, len(ok))
        rows.append({
            "algorithm": algorithm, "state": state, "context": context, "n": len(ok),
            "reliability": k / len(ok), "ci95": [low, high], "thesis": THESIS[algorithm],
        })

    grasp_kw = {"contact_stiffness": contact_stiffness}
    for index, (lights, use_stereo) in enumerate((("on", True), ("off", True), ("on", False))):
        ctx = Context(n, seed, index, lights, rough_joint_noise)
        prefix = "e3(a32) e4 e1(a12)" if use_stereo else "e4 e1(a12), rough estimate"
        if use_stereo:
            for stream, (name, kw) in enumerate(E3.items(), start=1):
                if name == "a32":
                    continue
                record(name, lights, "first event", e3_success(ctx.run(stereo.locate_object,
                                                                       stream, **kw)))
            # a32 last, so that its estimate is the one the rest of the task uses
            record("a32", lights, "first event",
                   e3_success(ctx.run(stereo.locate_object, 3, **E3["a32"])))
        reach = ctx.run(trajectory.plan_trajectory, 4)
        if index == 0:
            record("a41", lights, "after e3(a32)", np.asarray(reach["reachable"]) == 1.0)
            start = ctx.snapshot()
            ctx.restore(start)
            record("a11", lights, "after e3(a32) e4",
                   e1_success(ctx.run(move, 5, **E1["a11"])))
            ctx.restore(start)
        record("a12", lights, "after e3(a32) e4" if use_stereo else "after e4, rough estimate",
               e1_success(ctx.run(move, 6, **E1["a12"])))
        after_e1 = ctx.snapshot()
        for stream, (name, kw) in enumerate(E2.items(), start=7):
            ctx.restore(after_e1)
            out = ctx.run(compliance.grasp_with_compliance, stream, **kw, **grasp_kw)
            record(name, lights, f"after {prefix}", grasp_success(out))
        ctx.restore(after_e1)
        record("a51", lights, f"after {prefix}",
               grasp_success(ctx.run(compliance.grasp_hard, 11, **E5["a51"])))
    return rows


def markdown(rows: list[dict[str, object]]) -> str:
    lines = [
        "| algorithm | lights | context | n | measured R | 95 % CI | Table 7.3 |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in sorted(rows, key=lambda r: (r["context"] == "after e4 e1(a12), rough estimate",
                                         r["algorithm"], r["state"] != "on")):
        low, high = r["ci95"]  # type: ignore[misc]
        lines.append(
            f"| {r['algorithm']} | {r['state']} | {r['context']} | {r['n']} | "
            f"{r['reliability']:.3f} | [{low:.3f}, {high:.3f}] | {r['thesis']:.2f} |"
        )
    return "\n".join(lines)


def write_json(path: Path, payload: object) -> None:
    """Write ``payload`` as JSON atomically (temporary file + os.replace)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as handle:
            json.dump(payload, handle, indent=2)
            handle.write("\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=2000, help="runs per context")
    parser.add_argument("--seed", type=int, default=1994)
    parser.add_argument("--contact-stiffness", type=float, default=compliance.CONTACT_STIFFNESS,
                        help="Ke [N/m]")
    parser.add_argument("--rough-joint-noise", type=float, default=ROUGH_JOINT_NOISE,
                        help="standard deviation of the rough estimate's joint noise [rad]")
    parser.add_argument("--tip-error-model", action="store_true",
                        help="replace e1's simulation by the Gaussian tip-error model")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    rows = measure(args.samples, args.seed, args.contact_stiffness, args.rough_joint_noise,
                   args.tip_error_model)
    elapsed = time.perf_counter() - started
    print(markdown(rows))
    r_off = next(r["reliability"] for r in rows if r["algorithm"] == "a32" and r["state"] == "off")
    print(f"\nJ(production 0 | lights off, a32) = 1 - {r_off:.3f} + 0.35 = "
          f"{1 - r_off + 0.35:.3f}  vs  J(production 1) = 0.5")
    print(f"Ke = {args.contact_stiffness} N/m, rough joint noise = {args.rough_joint_noise} rad, "
          f"{args.samples} samples per context, seed {args.seed}, "
          f"e1: {'tip-error model' if args.tip_error_model else 'computed torque'}: "
          f"{elapsed:.1f} s")
    if args.json:
        write_json(args.json, {
            "samples": args.samples, "seed": args.seed,
            "contact_stiffness": args.contact_stiffness,
            "rough_joint_noise": args.rough_joint_noise,
            "tip_error_model": args.tip_error_model, "seconds": elapsed, "rows": rows,
        })
    return 0


if __name__ == "__main__":
    sys.exit(main())
