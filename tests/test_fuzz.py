"""A seeded, bounded fuzz of every shipped scenario (issue 17): corrupt one leaf value at a time (wrong type,
negative, NaN, inf, huge, empty, deleted) and load it. Each either loads or is refused with ConfigError, one
line per problem naming the file and a key; nothing else may escape."""
import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from twin.scenario import load_scenario
from twin.typed_yaml import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
PER_SCENARIO = 300
CORRUPTIONS = ("wrong type", "negative", "nan", "inf", "huge", "empty", "deleted", "zero")


def leaves(data, path=()):
    """The paths of every leaf value (numbers, strings, booleans, null, empty lists) of plain data."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from leaves(v, path + (k,))
    elif isinstance(data, list) and data:
        for i, v in enumerate(data):
            yield from leaves(v, path + (i,))
    else:
        yield path


def corrupt(data, path, how: str, rng):
    out = copy.deepcopy(data)
    parent = out
    for k in path[:-1]:
        parent = parent[k]
    key, value = path[-1], parent[path[-1]]
    if how == "deleted":
        del parent[key]
        return out
    parent[key] = {"wrong type": "ten" if isinstance(value, (int, float)) else [1, 2],
                   "negative": -abs(value) - 1 if isinstance(value, (int, float)) and not isinstance(value, bool)
                   else -1,
                   "nan": math.nan, "inf": math.inf, "huge": 10 ** int(rng.integers(9, 30)), "empty": [],
                   "zero": 0}[how]
    return out


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_no_corruption_of_a_shipped_scenario_escapes_as_anything_but_a_config_error(path, tmp_path):
    data = yaml.safe_load(path.read_text())
    paths = list(leaves(data))
    rng = np.random.default_rng(17)
    refused = 0
    for n in range(PER_SCENARIO):
        where = paths[rng.integers(len(paths))]
        how = CORRUPTIONS[rng.integers(len(CORRUPTIONS))]
        bad = tmp_path / path.name  # beside nothing: package:// models resolve from the repository's package
        text = yaml.safe_dump(corrupt(data, where, how, rng))
        bad.write_text(text)
        try:
            load_scenario(bad)
        except ConfigError as e:
            refused += 1
            for problem in e.problems:
                line = str(problem)
                assert "\n" not in line and line.startswith(str(bad)) and problem.problem, (where, how, line)
        except Exception as e:  # a traceback a user would see
            pytest.fail(f"{path.name}: {'.'.join(map(str, where))} {how}: {type(e).__name__}: {e}")
    assert refused > PER_SCENARIO // 4  # most corruptions are caught (a fuzz that refuses nothing tests nothing)
