"""The records a run writes when a seed or the run finishes, each read back checked:
``seed_<n>/result.json`` (with its checksum, ``write_result``/``read_result``) and
``summary.json`` (``read_summary``). Every value is checked against what the run's
options and task imply; a record that fails is a ``RunFolderError`` naming the file,
the key, what was expected and what was found.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rrcc import storage
from rrcc.env.task import OUTCOMES, Reach
from rrcc.env.taskfile import TaskSpec
from rrcc.runs.folder import RunFolderError, csv_bytes, read_json, verified, write_record
from rrcc.runs.names import CURVE, RESULT
from rrcc.runs.options import RunOptions

CURVE_HEADER = ["decisions", "reward"]

RESULT_TIMING = ("decisions_per_second", "agent_share", "wall_seconds")
"""The figures of a result that measure time, not learning: outside its checksum, so that
two runs of one seed write the same checksum."""
RESULT_KEYS = (
    "seed",
    "decisions",
    "curve",
    "first_goal",
    "goals",
    "episodes",
    "greedy_path_length",
    "greedy_reach_rate",
    "sample_reach_rate",
    "sample_median_length",
    *RESULT_TIMING,
    "greedy_path",
)
SUMMARY_KEYS = (
    "task",
    "coding",
    "selection",
    "rule",
    "decisions",
    "window",
    "seeds",
    "mean_curve",
    "std_curve",
    "greedy_reached",
    "greedy_median_length",
    "mean_final_reward",
    "mean_decisions_per_second",
    "mean_wall_seconds",
)
_PATH_STEP = ("targets", "outcome", "tip", "q")


class Fields:
    """The values of one JSON object of a file, each taken with its check."""

    def __init__(self, path: Path, record: Any, keys: tuple[str, ...], what: str, *, extra: tuple[str, ...] = ()):
        self.path, self.record, self.what = path, record, what
        if not isinstance(record, dict):
            raise RunFolderError(f"{path}: expected {what} (a JSON object), found {type(record).__name__}")
        missing = [k for k in keys if k not in record]
        unknown = [k for k in record if k not in keys and k not in extra]
        if missing or unknown:
            raise RunFolderError(
                f"{path}: expected {what} with the keys {', '.join(keys)}"
                + (f"; missing {', '.join(missing)}" if missing else "")
                + (f"; unknown {', '.join(map(repr, unknown))}" if unknown else "")
            )

    def error(self, key: str, expected: str, found: Any) -> RunFolderError:
        shown = repr(found)
        return RunFolderError(
            f"{self.path}: {self.what}: {key}: expected {expected}, found {shown[:120]}{'...' * (len(shown) > 120)}"
        )

    def number(self, key: str, low: float, high: float, *, optional: bool = False, value: Any = ...) -> float | None:
        """A finite number in [low, high] (None too if ``optional``)."""
        found = self.record[key] if value is ... else value
        if found is None and optional:
            return None
        if not (_is_number(found) and low <= found <= high):
            expected = f"a number from {low:g} to {high:g}" + (" or null" if optional else "")
            raise self.error(key, expected, found)
        return found

    def integer(self, key: str, low: int, high: float, *, optional: bool = False) -> int | None:
        found = self.record[key]
        if found is None and optional:
            return None
        if not (isinstance(found, int) and not isinstance(found, bool) and low <= found <= high):
            raise self.error(key, f"an integer from {low} to {high:g}" + (" or null" if optional else ""), found)
        return found

    def numbers(self, key: str, length: int, low: float, high: float, *, value: Any = ...) -> list:
        found = self.record[key] if value is ... else value
        if not isinstance(found, list) or len(found) != length:
            raise self.error(key, f"a list of {length} numbers", found)
        for x in found:
            self.number(key, low, high, value=x)
        return found

    def text(self, key: str) -> str:
        if not isinstance(self.record[key], str):
            raise self.error(key, "a string", self.record[key])
        return self.record[key]


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def write_result(folder: Path, result: dict[str, Any], window: int) -> None:
    """A finished seed's records: its curve.csv and its result.json (with its checksum), last."""
    storage.replace_bytes(folder / CURVE, curve_bytes(result["curve"], window))
    write_record(folder / RESULT, result, skip=RESULT_TIMING)


def curve_bytes(curve: list[float], window: int) -> bytes:
    """curve.csv of a learning curve: the decision that ends each window, and its reward."""
    return csv_bytes([CURVE_HEADER, *(((i + 1) * window, r) for i, r in enumerate(curve))])


def read_result(path: Path, *, seed: int, options: RunOptions, spec: TaskSpec) -> dict[str, Any]:
    """Seed ``seed``'s result record at ``path``, every value checked against the run's
    options and task, and its checksum against its content."""
    record = read_json(path)
    f = Fields(path, record, RESULT_KEYS, f"seed {seed}'s result", extra=("checksum",))
    record = verified(path, record, skip=RESULT_TIMING)
    if record["seed"] != seed:
        raise f.error("seed", f"{seed} (the seed of its folder)", record["seed"])
    done = f.integer("decisions", options.window, options.decisions)
    most = options.window * Reach.reward_of("goal")  # a goal a decision, each worth the goal's reward
    f.numbers("curve", done // options.window, 0.0, most)
    f.integer("first_goal", 1, done, optional=True)
    f.integer("goals", 0, done)
    f.integer("episodes", 0, done)
    cap = options.eval_cap
    f.number("greedy_path_length", 1, cap, optional=True)
    f.number("greedy_reach_rate", 0.0, 1.0)
    f.number("sample_reach_rate", 0.0, 1.0, optional=options.eval_episodes == 0)
    f.number("sample_median_length", 1, cap, optional=True)
    f.number("decisions_per_second", 0.0, math.inf, optional=True)
    f.number("agent_share", 0.0, 1.0, optional=True)
    f.number("wall_seconds", 0.0, math.inf)
    _check_path(f, spec, cap)
    return record


def _check_path(f: Fields, spec: TaskSpec, cap: int) -> None:
    """The greedy path: 1 to ``cap`` decisions, each with targets in the action box."""
    path = f.record["greedy_path"]
    if not isinstance(path, list) or not 1 <= len(path) <= cap:
        raise f.error("greedy_path", f"a list of 1 to {cap} decisions", path)
    box = spec.action
    for i, step in enumerate(path):
        key = f"greedy_path[{i}]"
        if not isinstance(step, dict) or sorted(step) != sorted(_PATH_STEP):
            raise f.error(key, f"an object with the keys {', '.join(_PATH_STEP)}", step)
        if step["outcome"] not in OUTCOMES:
            raise f.error(key + ".outcome", f"one of {list(OUTCOMES)}", step["outcome"])
        targets = step["targets"]
        if not isinstance(targets, list) or len(targets) != box.ndim:
            raise f.error(key + ".targets", f"{box.ndim} joint targets", targets)
        for name, x, lo, hi in zip(box.names, targets, box.low.tolist(), box.high.tolist()):
            f.number(f"{key}.targets ({name})", lo, hi, value=x)
        f.numbers(key + ".tip", 3, -math.inf, math.inf, value=step["tip"])
        f.number(key + ".q", -math.inf, math.inf, value=step["q"])


def read_summary(path: Path) -> dict[str, Any]:
    """A run's summary record (what ``rrcc compare`` draws), every value checked."""
    record = read_json(path)
    f = Fields(path, record, SUMMARY_KEYS, "a run's summary", extra=("description",))  # (none before 18 December)
    for key in ("task", "coding", "selection", "rule"):
        f.text(key)
    if "description" in record and not isinstance(record["description"], str):
        raise f.error("description", "the task's description (a string)", record["description"])
    done = f.integer("decisions", 1, math.inf)
    window = f.integer("window", 1, done)
    seeds = record["seeds"]
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, dict) for s in seeds):
        raise f.error("seeds", "a list of the seeds' records", seeds)
    for key in ("mean_curve", "std_curve"):
        f.numbers(key, done // window, 0.0, math.inf)
    f.integer("greedy_reached", 0, len(seeds))
    f.number("greedy_median_length", 1, math.inf, optional=True)
    f.number("mean_final_reward", 0.0, math.inf, optional=True)
    f.number("mean_decisions_per_second", 0.0, math.inf)
    f.number("mean_wall_seconds", 0.0, math.inf)
    return record
