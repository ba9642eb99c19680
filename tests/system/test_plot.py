"""`formation plot RUN_DIR` writes the paper-style PNG figures of a run; a folder that
is not a run gets a clear message and no traceback."""

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from sitl.cli import main
from sitl.mission import load_mission
from sitl.plots import FIGURES
from sitl.runs import run_mission

from helpers import short_mission

pytestmark = pytest.mark.sitl


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plot")
    mission = load_mission(short_mission(tmp, "paper_example", 60.0))
    out = tmp / "run"
    run_mission(mission, out, rerun=False)
    (tmp / mission.path).unlink()  # the run folder's own copy of the mission is enough
    return out


def test_plot_writes_every_figure_as_a_real_image(run_dir, tmp_path, capsys):
    assert main(["plot", str(run_dir), "--out", str(tmp_path / "figs")]) == 0
    printed = capsys.readouterr().out.split()
    assert sorted(Path(p).name for p in printed) == sorted(FIGURES)
    for name in ("trajectories.png", "relative_positions.png", "headings.png", "airspeeds.png", "turn_rates.png"):
        path = tmp_path / "figs" / name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        pixels = matplotlib.image.imread(path)
        height, width = pixels.shape[:2]
        assert 400 <= width <= 3000 and 300 <= height <= 3000, (name, pixels.shape)
        assert np.std(pixels[..., :3]) > 0.05  # drawn on, not a blank canvas
        assert path.stat().st_size > 20_000


def test_plot_defaults_to_a_figures_folder(run_dir):
    assert main(["plot", str(run_dir)]) == 0
    assert sorted(p.name for p in (run_dir / "figures").glob("*.png")) == sorted(FIGURES)


@pytest.mark.parametrize("make", ["missing", "empty", "no_mission"])
def test_a_folder_that_is_not_a_run_gets_a_message(make, run_dir, tmp_path, capsys):
    target = tmp_path / "not_a_run"
    if make == "empty":
        target.mkdir()
    elif make == "no_mission":
        target.mkdir()
        (target / "truth.npz").write_bytes((run_dir / "truth.npz").read_bytes())
    assert main(["plot", str(target)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("formation plot: ") and "Traceback" not in err
    assert str(target) in err
