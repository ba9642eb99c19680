"""The TOML writer campaigns write each run's mission with (sitl/campaign/toml_out.py): what
it writes reads back through tomllib as the same data, for every shipped mission and for
the awkward cases (nested arrays of tables, escapes, non-finite floats, quoted keys)."""

import math
import tomllib

import pytest

from sitl.campaign import dumps, write

from helpers import REPO_ROOT

MISSIONS = sorted((REPO_ROOT / "missions").glob("*.toml"))


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_every_shipped_mission_reads_back_as_the_same_data(path):
    data = tomllib.loads(path.read_text())
    assert tomllib.loads(dumps(data)) == data


def test_tables_inside_arrays_of_tables_strings_and_floats_read_back_exactly():
    data = {
        "odd key": True,
        "text": 'quote " backslash \\ tab \t newline \n del \x7f bell \x07 accent é',
        "floats": [0.1, 1e-300, 1.7976931348623157e308, -0.0, 5e-324],
        "nested": [[1, 2], [3.5]],
        "empty": [],
        "a": {"b": [{"x": 1, "s": {"y": "in the first entry"}}, {"x": 2}]},
    }
    back = tomllib.loads(dumps(data))
    assert back == data
    assert math.copysign(1.0, back["floats"][3]) == -1.0  # the sign of zero survives too


def test_infinities_and_nan_are_toml_literals():
    back = tomllib.loads(dumps({"up": math.inf, "down": -math.inf, "none": math.nan}))
    assert back["up"] == math.inf and back["down"] == -math.inf and math.isnan(back["none"])


@pytest.mark.parametrize("value", [None, {1, 2}, [{"a": 1}, 2], b"bytes"])
def test_a_value_toml_cannot_hold_is_refused(value):
    with pytest.raises(TypeError):
        dumps({"key": value})


def test_write_leaves_the_whole_file_and_no_partial_one(tmp_path):
    path = write({"mission": {"name": "m"}}, tmp_path / "mission.toml")
    assert tomllib.loads(path.read_text()) == {"mission": {"name": "m"}}
    assert [p.name for p in tmp_path.iterdir()] == ["mission.toml"]
