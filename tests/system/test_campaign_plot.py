"""`formation plot CAMPAIGN_DIR` (sitl/plots/campaign.py, docs/campaigns.md): each outcome against
each varied key and success maps, drawn from a results.csv written by the campaign's own table
writer, with runs that passed, flew and failed a check, and could not fly told apart; a run without
a value on the axis's top edge, not dropped; grid keys spread so no point hides another; every
table that cannot be plotted refused with the file and what was expected."""

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from sitl.campaign import CAMPAIGN_RECORD, FIGURES, columns, load_campaign, write_tables
from sitl.cli import main
from sitl.plots import OUTCOMES, PlotError, campaign_figures, plot_campaign, read_results

from helpers import REPO_ROOT

MISSION = REPO_ROOT / "missions" / "circle_c172p.toml"
# a grid of numbers, a random draw and a grid of strings: 2 x 3 x 2 = 12 runs
CAMPAIGN = f"""\
[campaign]
mission = "{MISSION}"
seed = 5
samples = 3

[[vary]]
key = "gains.k1_mps"
values = [4.0, 6.0]

[[vary]]
key = "vehicles.left.north_m"
uniform = [-500.0, 0.0]

[[vary]]
key = "vehicles.left.aircraft"
values = ["c172p", "unicycle"]
"""
KEYS = ["gains.k1_mps", "vehicles.left.north_m", "vehicles.left.aircraft"]
NOT_FLOWN, NEVER_CONVERGED = 0, 1  # the run that could not fly, the one that flew and never converged


def outcome_row(run):
    """Made-up figures: the settled error spans six decades (so a log axis), the stall margin
    crosses zero (so a linear one)."""
    if run == NOT_FLOWN:
        return dict.fromkeys(FIGURES) | {"status": "failed", "reason": "bridge did not start"}
    return {
        "status": "flown", "reason": "", "ok": run != NEVER_CONVERGED, "converged": run != NEVER_CONVERGED,
        "worst_settled_error_m": 10.0 ** (run - 6), "worst_final_error_m": 0.5 * run,
        "worst_convergence_time_s": None if run == NEVER_CONVERGED else 4.0 * run,
        "min_stall_margin_mps": run - 5.0, "min_separation_m": 20.0 + run, "setpoints_rejected": 0,
        "real_time_factor": 30.0, "wall_time_s": 2.0,
    }


def write_results(folder, text=CAMPAIGN):
    """A campaign folder with results.csv as formation campaign writes it; the variants."""
    (folder / "c.toml").write_text(text)
    campaign = load_campaign(folder / "c.toml")
    variants = campaign.variants()
    rows = [{"run": v.index, "sample": v.sample, "seed": campaign.seed, **v.parameters} | outcome_row(v.index)
            for v in variants]
    out = folder / "out"
    out.mkdir()
    write_tables(out, columns(campaign), rows)
    return out, variants


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    return write_results(tmp_path_factory.mktemp("campaign"))


@pytest.fixture(scope="module")
def figures(campaign):
    return campaign_figures(read_results(campaign[0]))


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")  # the figures' artists stay readable after closing


def drawn(ax):
    """The points of each scatter on ``ax`` by its gid (class, or class:no_value)."""
    return {c.get_gid(): np.asarray(c.get_offsets()) for c in ax.collections}


def panels(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def test_the_table_is_read_as_written_keys_between_seed_and_status(campaign):
    out, variants = campaign
    results = read_results(out)
    assert [p.key for p in results.parameters] == KEYS
    assert results.runs == tuple(range(12))
    assert results.classes[:2] == ("not_flown", "check_failed") and set(results.classes[2:]) == {"passed"}
    k1, north, aircraft = results.parameters
    assert k1.cells == tuple(v.parameters["gains.k1_mps"] for v in variants) and k1.levels is None
    assert k1.grid() and not k1.drawn
    assert north.drawn and not north.grid()  # one value per sample, shared by every grid point
    assert aircraft.levels == ("c172p", "unicycle")
    assert results.outcomes["worst_convergence_time_s"][:3] == (None, None, 8.0)


def test_one_figure_per_outcome_a_panel_per_key_and_a_map_per_pair(figures):
    assert sorted(figures) == sorted([f"outcome_{name}.png" for name in OUTCOMES] + [
        "map_gains.k1_mps_vs_vehicles.left.north_m.png", "map_gains.k1_mps_vs_vehicles.left.aircraft.png",
        "map_vehicles.left.north_m_vs_vehicles.left.aircraft.png"])
    fig = figures["outcome_worst_settled_error_m.png"]
    assert [ax.get_xlabel() for ax in panels(fig)] == ["gains.k1_mps (m/s)", "vehicles.left.north_m (m)",
                                                       "vehicles.left.aircraft"]
    assert {ax.get_ylabel() for ax in panels(fig)} == {"worst settled formation error (m)"}


def test_every_run_is_drawn_in_its_class_the_valueless_on_the_top_edge(figures):
    for name in OUTCOMES:
        for ax in panels(figures[f"outcome_{name}.png"]):
            points = drawn(ax)
            assert sum(len(p) for p in points.values()) == 12, name  # none dropped
            assert len(points["not_flown:no_value"]) == 1 and len(points["passed"]) == 10
    times = panels(figures["outcome_worst_convergence_time_s.png"])[0]
    points = drawn(times)
    assert "check_failed" not in points and len(points["check_failed:no_value"]) == 1
    # y in axes units (1 = the top edge); x inside the axis's limits
    edge = next(c for c in times.collections if c.get_gid() == "check_failed:no_value")
    assert edge.get_offset_transform() == times.get_xaxis_transform()
    assert edge.get_offsets()[0][1] == 1.0
    low, high = times.get_xlim()
    assert all(low < x < high for c in times.collections for x in np.asarray(c.get_offsets())[:, 0])
    legend = [t.get_text() for t in figures["outcome_worst_convergence_time_s.png"].legends[0].get_texts()]
    assert "flew, failed a check: no value, on the top edge (1)" in legend


def test_a_log_axis_where_an_outcome_spans_decades_only(figures):
    assert panels(figures["outcome_worst_settled_error_m.png"])[0].get_yscale() == "log"  # 1e-5 .. 1e5
    assert panels(figures["outcome_min_stall_margin_mps.png"])[0].get_yscale() == "linear"  # crosses zero
    assert panels(figures["outcome_min_separation_m.png"])[0].get_yscale() == "linear"  # 21 .. 31


def test_grid_points_stand_apart_in_a_strip_at_each_value(figures, campaign):
    _, variants = campaign
    k1_panel, north_panel, aircraft_panel = panels(figures["outcome_min_separation_m.png"])
    x = np.concatenate([p[:, 0] for p in drawn(k1_panel).values()])
    assert len(set(x.tolist())) == 12  # six runs at each k1, none on another
    # within 0.4 of the gap between the grid's values (2 m/s), centred on the value
    assert sorted(np.round(x / 2.0) * 2.0) == sorted(v.parameters["gains.k1_mps"] for v in variants)
    assert np.all(np.abs(x - np.round(x / 2.0) * 2.0) <= 0.4 * 2.0 / 2 + 1e-12)
    assert list(k1_panel.get_xticks()) == [4.0, 6.0]
    # the string grid on a categorical axis: its levels as tick labels, runs spread about them
    assert [t.get_text() for t in aircraft_panel.get_xticklabels()] == ["c172p", "unicycle"]
    assert aircraft_panel.get_xlim() == (-0.5, 1.5)
    x = np.concatenate([p[:, 0] for p in drawn(aircraft_panel).values()])
    assert len(set(x.tolist())) == 12 and np.all(np.abs(x - np.round(x)) <= 0.2 + 1e-12)
    # a random key's value moves by at most 0.5 % of its span (the same draw at each grid point)
    x = np.sort(np.concatenate([p[:, 0] for p in drawn(north_panel).values()]))
    values = np.sort([v.parameters["vehicles.left.north_m"] for v in variants])
    assert np.all(np.abs(x - values) <= 0.005 * (values[-1] - values[0]) + 1e-9)


def test_the_success_map_over_a_chosen_pair(campaign, tmp_path):
    out, variants = campaign
    written = plot_campaign(out, tmp_path / "figs", maps=["vehicles.left.north_m, gains.k1_mps"])
    maps = [p.name for p in written if p.name.startswith("map_")]
    assert maps == ["map_vehicles.left.north_m_vs_gains.k1_mps.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in written)
    fig = campaign_figures(read_results(out), maps=["vehicles.left.north_m,gains.k1_mps"])[maps[0]]
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("vehicles.left.north_m (m)", "gains.k1_mps (m/s)")
    points = drawn(ax)
    assert {k: len(v) for k, v in points.items()} == {"passed": 10, "check_failed": 1, "not_flown": 1}
    # each run at its own (north, k1): the two aircraft of a cell side by side along k1
    assert points["not_flown"][0][0] == variants[NOT_FLOWN].parameters["vehicles.left.north_m"]
    assert abs(points["not_flown"][0][1] - variants[NOT_FLOWN].parameters["gains.k1_mps"]) <= 0.4
    everything = np.concatenate(list(points.values()))
    assert len({tuple(p) for p in everything.tolist()}) == 12


@pytest.mark.parametrize(("maps", "message"), [
    (["gains.k1_mps"], "--map expects KEY_X,KEY_Y"),
    (["gains.k1_mps,"], "--map expects KEY_X,KEY_Y"),
    (["gains.k1_mps,wind.east_mps"], "varies no key 'wind.east_mps'; its varied keys: gains.k1_mps, "),
    (["gains.k1_mps,gains.k1_mps"], "two different varied keys"),
])
def test_a_map_that_cannot_be_drawn_is_refused(campaign, maps, message):
    with pytest.raises(PlotError, match=message):
        campaign_figures(read_results(campaign[0]), maps=maps)


def test_one_varied_key_gets_no_map_and_says_so(tmp_path):
    text = CAMPAIGN.split("[[vary]]")[0] + "[[vary]]" + CAMPAIGN.split("[[vary]]")[1]
    out, _ = write_results(tmp_path, text)
    notes = []
    written = plot_campaign(out, note=notes.append)
    assert sorted(p.name for p in written) == sorted(f"outcome_{name}.png" for name in OUTCOMES)
    assert all(p.parent == out / "figures" for p in written)
    assert notes == [f"no success map: {out / 'results.csv'} varies one key (gains.k1_mps); a map needs two"]


HEADER = "run,sample,seed,{keys}status,reason,ok,converged," + ",".join(FIGURES[4:])
GOOD = "0,0,1,{values}flown,,True,True,1.0,1.0,3.0,2.0,5.0,0,10.0,1.0"


def table(tmp_path, *lines):
    (tmp_path / "results.csv").write_text("\n".join(lines) + "\n")
    return tmp_path


def test_booleans_are_a_categorical_axis_false_first(tmp_path):
    out = table(tmp_path, HEADER.format(keys="wind.gusts,"), GOOD.format(values="True,"),
                GOOD.format(values="False,").replace("0,0,1", "1,0,1", 1))
    (flag,) = read_results(out).parameters
    assert flag.levels == ("False", "True") and list(flag.positions()) == [1.0, 0.0]


@pytest.mark.parametrize(("lines", "message"), [
    ([], "results.csv is empty: expected a header row"),
    ([HEADER.format(keys="k,")], "results.csv has no runs: only its header"),
    ([HEADER.format(keys="k,").replace(",min_separation_m", ""), GOOD.format(values="1,")[:-4]],
     "lacks the column\\(s\\) min_separation_m: expected the columns formation campaign writes"),
    ([HEADER.format(keys="k,"), GOOD.format(values="1,").replace("3.0", "soon")],
     "run 0, column worst_convergence_time_s: expected a number or nothing, got 'soon'"),
    ([HEADER.format(keys="k,"), GOOD.format(values="1,").replace("0,0,1", "first,0,1", 1)],
     "run first, column run: expected a number, got 'first'"),
    ([HEADER.format(keys="k,"), GOOD.format(values="1,").replace("flown", "landed")],
     "run 0: expected status flown with ok True or False, or status failed; got status 'landed'"),
    ([HEADER.format(keys="k,"), GOOD.format(values="1,")[:-4]], "line 2: expected 16 cells, as in its header"),
    ([HEADER.format(keys=""), GOOD.format(values="")], "has no varied keys \\(no column between seed and status\\)"),
])
def test_a_table_that_cannot_be_plotted_is_named_with_what_was_expected(tmp_path, lines, message):
    folder = table(tmp_path, *lines)
    with pytest.raises(PlotError, match=message) as err:
        plot_campaign(folder)
    assert str(folder / "results.csv") in str(err.value)
    assert not (folder / "figures").exists()


def test_a_folder_without_results_csv_is_not_a_campaign(tmp_path):
    with pytest.raises(PlotError, match=f"{tmp_path} has no results.csv: is it a folder written by formation"):
        plot_campaign(tmp_path)
    with pytest.raises(PlotError, match="is not a folder"):
        plot_campaign(tmp_path / "absent")


def test_formation_plot_dispatches_on_results_csv(campaign, tmp_path, capsys):
    out, _ = campaign
    pair = "gains.k1_mps,vehicles.left.aircraft"
    assert main(["plot", str(out), "--out", str(tmp_path / "figs"), "--map", pair]) == 0
    printed = capsys.readouterr().out.split()
    assert sorted(Path(p).name for p in printed) == sorted(
        [f"outcome_{name}.png" for name in OUTCOMES] + ["map_gains.k1_mps_vs_vehicles.left.aircraft.png"])
    assert all(Path(p).is_file() for p in printed)
    # a folder without results.csv is taken for a run folder, as before
    assert main(["plot", str(tmp_path)]) == 1
    assert "has no truth.npz: is it a folder written by formation run?" in capsys.readouterr().err
    assert main(["plot", str(tmp_path), "--map", "a,b"]) == 1
    assert "--map is for a folder written by formation campaign" in capsys.readouterr().err
    # a bad table: the message on stderr, exit 1, no traceback
    table(tmp_path, HEADER.format(keys="k,"))
    assert main(["plot", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("formation plot: ") and "has no runs" in err and "Traceback" not in err


def test_figures_are_titled_by_the_campaigns_name_from_its_record(tmp_path):
    out, _ = write_results(tmp_path)
    assert read_results(out).name == "out"  # no campaign.json: the folder's name
    (out / CAMPAIGN_RECORD).write_text(json.dumps({"name": "joinup"}))
    made = campaign_figures(read_results(out))
    assert made["outcome_worst_settled_error_m.png"]._suptitle.get_text().startswith("joinup: ")
