"""Learner state files (``hgdl.learner/1``): reading them back safely and validating every value.

``Learner.save`` writes the learning state of one sample function; ``Machine.restore`` reads it.
A state file is data from outside (it may be corrupt, truncated, edited by hand or another
file altogether), so before a learner continues from it every value is checked against what the
learning scheme can produce:

* probabilities p in [0, 1], summing to 1 over the real actions of each automaton (5.18),
  (5.24), and 0 in the padded slots;
* reliability estimates R^ and running means (Fu's acceleration) in [0, 1];
* update and observation counts non-negative whole numbers; padded slots 0;
* ``seed`` and ``episodes`` non-negative whole numbers; the generator states well formed;
* where the machine estimates a state or detects changes (docs/state.md), ``estimation``: the
  estimators' current estimates (value indices in their domains), each filter's belief (a
  distribution), the monitors' error counts, the sensor stream's state, and the detectors'
  statistics, alarm counts and first alarms (the events' automata's, and the subsets'
  under ``subset_``);
* the schemes the file was saved under are the machine's (a file from before schemes were
  recorded was saved under the thesis's), and each scheme accepts its part of the state
  (:meth:`hgdl.schemes.base.Scheme.problem`); arrays of other schemes are checked to be finite.

Every problem is an :class:`~hgdl.errors.HgdlRuntimeError` (exit 1: the state file is at fault)
naming the file and the value; a file that cannot be read at all (missing, a FIFO, a device,
too large) is an :class:`~hgdl.errors.HgdlUsageError` (exit 2).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.files import MAX_STATE_BYTES, read_json_bounded

if TYPE_CHECKING:
    from hgdl.machine import Machine
    from hgdl.runtime.hlsa import StageLearning
    from hgdl.runtime.learner import Learner

STATE_SCHEMA = "hgdl.learner/1"
_TOLERANCE = 1e-9

#: stage array -> (what it holds, kind): "probability", "fraction" (in [0, 1]) or "count".
_ARRAYS = {
    "p": ("probabilities", "probability"),
    "reliability": ("reliability estimates", "fraction"),
    "mean": ("running means", "fraction"),
    "updates": ("update counts", "count"),
    "observations": ("observation counts", "count"),
}


#: the scheme record of a state file written before schemes were recorded
_THESIS_ONLY = {
    "bottom": [{"name": "thesis", "parameters": {}}],
    "top": [{"name": "thesis", "parameters": {}}],
}


def scheme_record(stage: StageLearning) -> list[dict[str, Any]]:
    """The stage's schemes as a state file records them (with their automata when mixed)."""
    out: list[dict[str, Any]] = []
    for g, c in enumerate(stage.stage.schemes):
        entry: dict[str, Any] = {"name": c.name, "parameters": dict(c.parameters)}
        if len(stage.schemes) > 1:
            entry["automata"] = np.flatnonzero(stage.scheme_of == g).tolist()
        out.append(entry)
    return out


def _scheme_text(record: Any) -> str:
    try:
        return ", ".join(
            e["name"] + "".join(f" {k} {v:g}" for k, v in e["parameters"].items()) for e in record
        )
    except (KeyError, TypeError, AttributeError):
        return repr(record)


def read_state(path: str | Path) -> Any:
    """The JSON of a learner state file, read with a size limit; corrupt content is exit 1."""
    return read_json_bounded(path, MAX_STATE_BYTES, "learner state", HgdlRuntimeError)


def _whole(value: Any, what: str, bad: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise bad(f"'{what}' must be a whole number >= 0, got {value!r}")
    return value


def _check_array(
    stage_name: str, key: str, arr: np.ndarray, real: np.ndarray, bad: Any
) -> None:
    what, kind = _ARRAYS.get(key, (key, ""))
    where = f"{stage_name}.{key} ({what})"
    if not np.all(np.isfinite(arr)):
        raise bad(f"{where} holds non-finite values")
    if not kind:  # another scheme's array: its scheme's problem() judges it
        return
    if kind == "count":
        if np.any(arr < 0) or np.any(arr != np.floor(arr)):
            raise bad(f"{where} must be whole numbers >= 0")
    elif np.any(arr < -_TOLERANCE) or np.any(arr > 1 + _TOLERANCE):
        raise bad(f"{where} outside [0, 1]")
    if arr.shape[-1:] == real.shape[-1:] and arr.ndim == 3 and key != "reliability":
        padded = np.broadcast_to(~real, arr.shape)
        if np.any(arr[padded] != 0):
            raise bad(f"{where}: the padded slots (no action) must be 0")
    if kind == "probability":
        sums = np.where(real, arr, 0).sum(axis=-1)
        if np.any(np.abs(sums - 1) > _TOLERANCE):
            raise bad(f"{where} do not sum to 1 over each automaton's actions")


def _check_generator(state: Any, what: str, bad: Any) -> None:
    inner = state.get("state") if isinstance(state, dict) else None
    if not isinstance(inner, dict) or state.get("bit_generator") != "PCG64" or not all(
        isinstance(inner.get(k), int) and not isinstance(inner.get(k), bool) and inner[k] >= 0
        for k in ("state", "inc")
    ):
        raise bad(f"'{what}' is not a PCG64 generator state")


def restore(cls: type[Learner], machine: Machine, data: Any, source: str) -> Learner:
    """A learner of ``machine`` continuing exactly from state ``data`` (read from ``source``)."""

    def bad(why: str) -> HgdlRuntimeError:
        return HgdlRuntimeError(f"{source}: not a usable learner state: {why}")

    if not isinstance(data, dict):
        raise bad("expected a JSON object")
    if data.get("schema") != STATE_SCHEMA:
        raise bad(f"schema is {data.get('schema')!r}, expected {STATE_SCHEMA!r}")
    if data.get("fingerprint") != machine.fingerprint:
        raise HgdlRuntimeError(
            f"{source}: saved from a different machine (machine "
            f"{data.get('machine')!r}, scenario {data.get('scenario')!r}); this is "
            f"{machine.model.name!r}, scenario {machine.scenario!r}"
        )
    seed = _whole(data.get("seed"), "seed", bad)
    episodes = _whole(data.get("episodes"), "episodes", bad)
    for name in ("rng", "plant_rng"):
        _check_generator(data.get(name), name, bad)
    learner = cls(machine, seed)
    learner.episodes = episodes
    saved_schemes = data.get("schemes", _THESIS_ONLY)
    if not isinstance(saved_schemes, dict):
        raise bad("'schemes' must be an object")
    try:
        for stage_name in ("bottom", "top"):
            stage = getattr(learner._hlsa, stage_name)
            mine = scheme_record(stage)
            if saved_schemes.get(stage_name, mine) != mine:
                raise HgdlRuntimeError(
                    f"{source}: saved under the {stage_name} stage's scheme(s) "
                    f"{_scheme_text(saved_schemes[stage_name])}; this machine learns with "
                    f"{_scheme_text(mine)}"
                )
            saved = data.get(stage_name)
            if not isinstance(saved, dict):
                raise bad(f"'{stage_name}' must be an object of arrays")
            real = (machine.program.bottom if stage_name == "bottom" else machine.program.top).mask
            for key, current in stage.state.items():
                arr = _saved_array(saved, stage_name, key, current, bad)
                _check_array(stage_name, key, arr, real, bad)
                current[...] = arr
            for g, scheme in enumerate(stage.schemes):
                why = scheme.problem(stage.state, np.flatnonzero(stage.scheme_of == g))
                if why is not None:
                    raise bad(f"{stage_name} {why}")
        learner._stream.state = data["rng"]
        learner._plant_rng.bit_generator.state = data["plant_rng"]
        _restore_extras(learner, data, bad)
    except HgdlRuntimeError:
        raise
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise bad(f"{type(exc).__name__}: {exc}") from exc
    return learner


# ---------------------------------------------------------------------- estimation, detection
def state_extras(learner: Learner) -> dict[str, Any]:
    """The ``estimation`` record of a learner that estimates or detects (else nothing, so the
    files of other machines are unchanged)."""
    est, det, top = learner._estimation, learner._detection, learner._subset_detection
    if not est.active and not det.active and not top.active:
        return {}
    out: dict[str, Any] = {k: v.tolist() for k, v in est.state_arrays().items()}
    if est.rngs:
        out["sensor_rng"] = est.rngs[0].bit_generator.state
    for prefix, d in (("", det), ("subset_", top)):
        if d.active:
            out[f"{prefix}detectors"] = {str(g): {k: v.tolist() for k, v in st.items()}
                                         for g, st in d.stats.items()}
            for k in _DETECTION_COUNTS:
                out[f"{prefix}{k}"] = getattr(d, k).tolist()
    return {"estimation": out}


#: the per-run counts of a stage's detectors a state file keeps
_DETECTION_COUNTS = ("alarms", "first_alarm", "false_alarms")


def _saved_array(saved: dict[str, Any], section: str, key: str, current: np.ndarray,
                 bad: Any) -> np.ndarray:
    """``saved[key]`` as a float array of ``current``'s shape (a located error otherwise)."""
    if key not in saved:
        raise bad(f"{section}.{key} is missing")
    try:
        arr = np.asarray(saved[key], dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise bad(f"{section}.{key} is not an array of numbers") from None
    if arr.size == 0 and current.size == 0:  # JSON keeps no shape of an empty array
        arr = arr.reshape(current.shape)
    if arr.shape != current.shape:
        raise bad(f"{section}.{key} has shape {arr.shape}, expected {current.shape}")
    return arr


def _array(saved: dict[str, Any], key: str, current: np.ndarray, bad: Any) -> np.ndarray:
    arr = _saved_array(saved, "estimation", key, current, bad)
    if not np.all(np.isfinite(arr)):
        raise bad(f"estimation.{key} holds non-finite values")
    return arr


def _restore_extras(learner: Learner, data: dict[str, Any], bad: Any) -> None:
    mine = state_extras(learner)
    if not mine:
        return
    saved = data.get("estimation")
    if not isinstance(saved, dict):
        raise bad("'estimation' must be an object (this machine estimates its state or "
                  "detects changes)")
    est, det = learner._estimation, learner._detection
    arrays = est.state_arrays()
    loaded = {k: _array(saved, k, v, bad) for k, v in arrays.items()}
    for k, values in loaded.items():
        if k.startswith("belief."):
            if np.any(values < -_TOLERANCE) or np.any(np.abs(values.sum(axis=-1) - 1) > _TOLERANCE):
                raise bad(f"estimation.{k} is not a distribution over the variable's values")
        elif k == "estimate":
            sizes = np.array([len(learner.machine.program.values[v]) for v in est.variable])
            if np.any(values != np.floor(values)) or np.any(values < 0) or np.any(
                    values >= sizes[:, None]):
                raise bad("estimation.estimate holds an index outside its variable's values")
        elif np.any(values < 0) or np.any(values != np.floor(values)):
            raise bad(f"estimation.{k} must be whole numbers >= 0")
    est.restore({k: v.astype(arrays[k].dtype) for k, v in loaded.items()})
    if est.rngs:
        _check_generator(saved.get("sensor_rng"), "estimation.sensor_rng", bad)
        est.rngs[0].bit_generator.state = saved["sensor_rng"]
    for prefix, d in (("", det), ("subset_", learner._subset_detection)):
        if not d.active:
            continue
        detectors = saved.get(f"{prefix}detectors")
        if not isinstance(detectors, dict):
            raise bad(f"estimation.{prefix}detectors must be an object")
        for g, stats in d.stats.items():
            got = detectors.get(str(g))
            if not isinstance(got, dict):
                raise bad(f"estimation.{prefix}detectors.{g} is missing")
            for k, current in stats.items():
                current[...] = _array(got, k, current, bad)
        for k in _DETECTION_COUNTS:
            current = getattr(d, k)
            current[...] = _array(saved, f"{prefix}{k}", current, bad).astype(current.dtype)
