"""[mission] on_end: the mode every aircraft is left in when the mission ends."""

import copy

import pytest
from mission_tables import BASE

from guidance.mission import MissionError
from sitl.mission import load_mission, parse_mission


def test_on_end_defaults_to_loiter():
    mission = parse_mission(copy.deepcopy(BASE), "m.toml")
    assert mission.on_end == "loiter" and mission.end_mode == "LOITER"


@pytest.mark.parametrize(("on_end", "mode"), [("loiter", "LOITER"), ("rtl", "RTL"), ("guided", None)])
def test_each_value_names_the_arduplane_mode_or_none(on_end, mode):
    data = copy.deepcopy(BASE)
    data["mission"]["on_end"] = on_end
    mission = parse_mission(data, "m.toml")
    assert mission.on_end == on_end and mission.end_mode == mode


@pytest.mark.parametrize(("value", "why"), [
    ("land", "expected one of 'loiter', 'rtl', 'guided', got 'land'"),
    ("LOITER", "expected one of 'loiter', 'rtl', 'guided', got 'LOITER'"),
    (12, "expected a string, got an integer"),
])
def test_a_wrong_on_end_names_the_file_the_key_and_the_values(tmp_path, value, why):
    path = tmp_path / "bad.toml"
    text = f'[mission]\nname = "t"\nduration_s = 10\non_end = {value!r}\n'.replace("'", '"')
    path.write_text(text)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert ("mission.on_end", why) in info.value.problems
    assert f"{path}: mission.on_end: {why}" in str(info.value)
