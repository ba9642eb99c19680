"""``formation parm`` through the command line: one file to stdout, a folder of one file per
aircraft, and every bad input a clear error with exit code 2, never a traceback."""

import pytest
from pymavlink.mavparm import MAVParmDict

from guidance.mission import load_mission
from sitl.cli import main

from helpers import REPO_ROOT

CIRCLE = str(REPO_ROOT / "missions" / "circle_c172p.toml")
UNICYCLES = str(REPO_ROOT / "missions" / "paper_example.toml")


def loaded(path):
    parameters = MAVParmDict()
    assert parameters.load(str(path))
    return parameters


def test_one_vehicle_goes_to_stdout_as_a_file_mavproxy_loads(tmp_path, capsys):
    assert main(["parm", CIRCLE, "--vehicle", "right"]) == 0
    out = capsys.readouterr().out
    (tmp_path / "right.parm").write_text(out)
    assert loaded(tmp_path / "right.parm")["SYSID_THISMAV"] == 3


def test_without_a_vehicle_every_aircraft_gets_its_file_in_the_folder(tmp_path, capsys):
    out_dir = tmp_path / "parms"
    assert main(["parm", CIRCLE, "--out", str(out_dir), "--version", "master"]) == 0
    assert capsys.readouterr().out.split() == [str(out_dir / f"{v}.parm") for v in ("lead", "left", "right")]
    mission = load_mission(CIRCLE)
    assert sorted(p.name for p in out_dir.iterdir()) == ["lead.parm", "left.parm", "right.parm"]
    for vehicle in mission.vehicles:
        assert loaded(out_dir / f"{vehicle.name}.parm")["MAV_SYSID"] == mission.system_id(vehicle.name)


def test_with_a_vehicle_and_a_folder_only_that_file_is_written(tmp_path):
    assert main(["parm", CIRCLE, "--vehicle", "left", "--out", str(tmp_path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["left.parm"]


def test_the_default_folder_is_parms_and_the_mission_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["parm", CIRCLE]) == 0
    assert sorted(p.name for p in (tmp_path / "parms" / "circle_c172p").iterdir()) == [
        "lead.parm", "left.parm", "right.parm"]


def test_an_unknown_vehicle_names_the_missions_aircraft(capsys):
    assert main(["parm", CIRCLE, "--vehicle", "wingman"]) == 2
    err = capsys.readouterr().err
    assert "'wingman' is no vehicle of this mission" in err and "expected one of: lead, left, right" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(("option", "value", "expected"), [
    ("--version", "4.3", "known: 4.4, 4.5, 4.6, master"),
    ("--channel", "-1", "expected a MAVLink channel number, 0 or more"),
    ("--channel", "serial2", "expected a MAVLink channel number, 0 or more"),
])
def test_a_bad_option_is_a_usage_error_naming_what_is_expected(option, value, expected, capsys):
    with pytest.raises(SystemExit) as info:
        main(["parm", CIRCLE, option, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err


def test_an_unreadable_mission_names_the_file(tmp_path, capsys):
    missing = tmp_path / "nowhere.toml"
    assert main(["parm", str(missing)]) == 2
    assert f"{missing}: cannot read the file" in capsys.readouterr().err


def test_a_mission_of_unicycles_has_no_arduplane_to_write_for(tmp_path, capsys):
    assert main(["parm", UNICYCLES, "--vehicle", "v1"]) == 2
    assert "'v1' is an ideal unicycle, which no ArduPlane flies; expected one of: none" in capsys.readouterr().err
    assert main(["parm", UNICYCLES, "--out", str(tmp_path)]) == 2
    assert "no vehicle flies an ArduPlane" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_folder_that_cannot_be_written_is_a_clear_error(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["parm", CIRCLE, "--out", str(blocker)]) == 2
    err = capsys.readouterr().err
    assert f"--out {blocker}: cannot write" in err and "Traceback" not in err
