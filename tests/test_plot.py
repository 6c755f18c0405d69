"""Plots of a run (reglab.plots.time_series, reglab run --plot, reglab plot): the recording's panels and guides."""

from __future__ import annotations

import json
import math
import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import cli
from matplotlib.image import imread

import reglab
from reglab import ReglabError
from reglab.model.registry import lab_names, load_lab
from reglab.plots.time_series import DPI, WIDTH, check_plot_path, plot_guides, plot_panels, plot_run, run_figure
from reglab.simulation.run import RunResult
from reglab.simulation.trajectory import Trajectory

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def balance() -> RunResult:
    return reglab.run("pendulum", "balance")


def legend_texts(ax) -> list[str]:
    # Long labels wrap; compare them as one line.
    return [" ".join(t.get_text().split()) for t in ax.get_legend().get_texts()]


def by_gid(artists, gid):
    found = [a for a in artists if a.get_gid() == gid]
    assert found, f"no artist {gid!r}"
    return found


# ------------------------------------------------------------------ the figure
def test_one_axes_per_panel_with_the_scenario_titles(balance):
    figure = run_figure(balance)
    axes = figure.subfigs[0].axes
    # The lab's panels (one per state, one per input), then the controller's signals, which none names.
    assert [ax.get_title(loc="left") for ax in axes] == [
        "theta [rad]",
        "theta_dot [rad/s]",
        "torque [N m]",
        "controller signals",
    ]
    lab = load_lab("pendulum")
    assert [cols for _, cols in plot_panels(lab, lab.scenario("balance"), balance.trajectory)][:3] == [
        ["state.theta", "estimate.theta", "output.theta", "reference.theta_ref"],
        ["state.theta_dot", "estimate.theta_dot"],
        ["input.torque"],
    ]
    assert [line.get_gid() for line in axes[0].get_lines()] == [
        "state.theta",
        "estimate.theta",
        "output.theta",
        "reference.theta_ref",
    ]
    assert all(ax.get_xlim() == (0.0, 14.0) for ax in axes)
    assert axes[-1].get_xlabel() == "time t [s]"
    assert [ax.get_ylabel() for ax in axes[:3]] == ["[rad]", "[rad/s]", "[N m]"]
    heading = figure.get_suptitle()
    for word in ("pendulum / balance", "spec PASS", "ObserverStateFeedback", "parameters thesis", "seed 0"):
        assert word in heading


def test_legends_name_each_curve_with_its_unit_and_each_guide_with_its_requirement(balance):
    axes = run_figure(balance).subfigs[0].axes
    assert legend_texts(axes[0]) == [
        "state theta [rad]",
        "estimate theta [rad]",
        "output theta [rad]",
        "reference theta_ref [rad]",
        "settling band ±2 % (settling_time ≤ 6 s)",
    ]
    assert legend_texts(axes[2]) == ["input torque [N m]", "peak_torque ≤ 10 N m"]


def test_the_settling_band_is_the_spec_bound(balance):
    theta = run_figure(balance).subfigs[0].axes[0]
    (band,) = by_gid(theta.collections, "settling_time:state.theta")
    xy = band.get_paths()[0].vertices
    # The reference steps from 0 to 0.2 rad at t = 4 s; settled within 6 s means inside 0.2 +- 2 % of
    # the step from t = 10 s to the end.
    step, settling, band_width = 0.2, 6.0, 0.02
    assert xy[:, 1].min() == pytest.approx(step - band_width * step)
    assert xy[:, 1].max() == pytest.approx(step + band_width * step)
    assert (xy[:, 0].min(), xy[:, 0].max()) == pytest.approx((4.0 + settling, 14.0))
    low, high = theta.get_ylim()
    assert low < 0.0 and high > 0.204  # the band and the whole response are on the scale


def test_the_peak_bound_is_drawn_on_both_sides(balance):
    torque = run_figure(balance).subfigs[0].axes[2]
    levels = sorted(
        float(segment[0, 1])
        for lines in by_gid(torque.collections, "peak_torque:input.torque")
        for segment in lines.get_segments()
    )
    assert levels == [-10.0, 10.0]


def test_the_spec_table_lists_every_requirement(balance):
    (table_axes,) = run_figure(balance).subfigs[1].axes
    cells = {cell.get_text().get_text() for cell in table_axes.tables[0].get_celld().values()}
    assert {row.name for row in balance.spec} <= cells
    assert "≤ 10 N m" in cells and "6.192 N m" in cells and "pass" in cells


def test_a_bound_far_from_the_data_is_left_off_the_scale():
    result = reglab.run("two_masses")  # errors of 1e-10 m against a bound of 1e-6 m
    axes = run_figure(result).subfigs[0].axes
    errors = next(ax for ax in axes if "derived.x1_error" in [line.get_gid() for line in ax.get_lines()])
    assert "position_error ≤ 1e-06 m (off scale)" in legend_texts(errors)
    assert max(abs(v) for v in errors.get_ylim()) < 1e-8


def test_the_true_plant_and_initial_state_are_in_the_title():
    result = reglab.run("dc_motor", plant={"supply_voltage": 12.0}, initial={"omega": 0.3}, duration=1.0)
    figure = run_figure(result)
    assert "true plant supply_voltage = 12 V" in figure.get_suptitle()
    assert "initial omega = 0.3 rad/s" in figure.get_suptitle()
    assert "1 s of the scenario's 7 s" in figure.get_suptitle()
    voltage = next(ax for ax in figure.subfigs[0].axes if ax.get_title(loc="left") == "voltage [V]")
    assert "supply ±12 V" in legend_texts(voltage)  # the actuator limit of the plant that ran


def _synthetic_result(lab, scenario) -> RunResult:
    """A run of ``scenario`` with every column a lab's run may have, without simulating it."""
    columns = lab.columns()
    signals = sorted({c for _, c in lab.signal_columns(scenario)} | {f"signal.linear_{s}" for s in lab.states.names})
    layout: dict[str, tuple[list[str], list[str]]] = {}
    for column in [c for c in columns if c != "time"] + signals:
        group, _, name = column.partition(".")
        names, units = layout.setdefault(group, ([], []))
        names.append(name)
        units.append(columns.get(column, ""))
    trajectory = Trajectory.allocate(11, scenario.duration / 10, layout)
    for group in trajectory.groups:
        trajectory.values(group)[:] = np.linspace(0.0, 1.0, 11)[:, None]
    definitions = scenario.metric_definitions(lab)
    spec = scenario.spec.evaluate({m.name: math.nan for m in definitions}, definitions)
    return RunResult(
        lab=lab.name,
        scenario=scenario.name,
        parameter_set=lab.parameter_set,
        params=lab.params.as_dict(),
        seed=0,
        duration=scenario.duration,
        sample_time=scenario.duration / 10,
        controller="Synthetic",
        trajectory=trajectory,
        metrics={},
        spec=spec,
    )


@pytest.mark.parametrize("name", lab_names())
def test_every_scenario_of_every_lab_has_its_lines_in_its_panels(name):
    lab = load_lab(name)
    for scenario in lab.scenarios.values():
        result = _synthetic_result(lab, scenario)
        panels = plot_panels(lab, scenario, result.trajectory)
        shown = [c for _, columns in panels for c in columns]
        assert len(shown) == len(set(shown)), "a column in two panels"
        guides = plot_guides(lab, scenario, result.trajectory, result.spec)
        drawn = {line.name for guide in guides for line in guide.lines}
        assert drawn == {line.name for line in scenario.lines(lab) if line.start < scenario.duration}
        assert all(guide.signal in shown for guide in guides)
        figure = run_figure(result, lab=lab, scenario=scenario)
        assert len(figure.subfigs[0].axes) == len(panels)


def test_an_open_loop_comparison_shows_no_reference():
    lab = load_lab("tanks")
    scenario = lab.scenario("linear-vs-nonlinear")
    panels = plot_panels(lab, scenario, _synthetic_result(lab, scenario).trajectory)
    columns = [c for _, cols in panels for c in cols]
    assert not any(c.startswith("reference.") for c in columns)
    assert panels[0][1][-2:] == ["signal.linear_x1", "signal.linear_x2"]  # the prediction beside the states


# ------------------------------------------------------------------- the files
def test_plot_run_writes_a_png_an_a4_page_wide(balance, tmp_path):
    path = plot_run(balance, tmp_path / "balance.png")
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 50_000
    width, height = struct.unpack(">II", data[16:24])  # the IHDR chunk
    assert width == round(WIDTH * DPI) and height > width
    assert imread(path).shape[:2] == (height, width)


@pytest.mark.parametrize(("suffix", "magic"), [(".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_plot_run_writes_pdf_and_svg(balance, tmp_path, suffix, magic):
    path = plot_run(balance, tmp_path / f"balance{suffix}")
    assert path.read_bytes()[: len(magic)] == magic


@pytest.mark.parametrize(
    ("path", "said"),
    [
        ("missing/x.png", "the folder 'missing' of plot path 'missing/x.png' does not exist"),
        ("x.jpg", "must end in .png, .pdf or .svg; got '.jpg'"),
        ("x", "must end in .png, .pdf or .svg; got no suffix"),
        ("folder.png", "is a folder"),
    ],
)
def test_bad_plot_paths_say_what_is_wrong(tmp_path, monkeypatch, path, said):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder.png").mkdir()
    with pytest.raises(ReglabError, match=re.escape(said)):
        check_plot_path(path)


# --------------------------------------------------------------------- the CLI
def test_run_with_plot_writes_the_recording_and_the_plot(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = cli(capsys, "run", "pendulum", "--plot", "balance.png")
    assert code == 0
    assert (tmp_path / "runs" / "pendulum.rrd").is_file()
    assert (tmp_path / "balance.png").read_bytes()[:8] == PNG_SIGNATURE
    assert "plot: balance.png" in out and "recording: runs/pendulum.rrd" in out


def test_plot_runs_without_a_recording(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = cli(capsys, "plot", "pendulum", "--duration", "5", "--seed", "3", "--out", "short.svg", "--json")
    assert code == 1  # 5 s is too short to measure the settling time: the spec fails
    data = json.loads(out)
    assert data["plot"] == "short.svg" and data["recording"] is None and data["seed"] == 3
    assert (tmp_path / "short.svg").is_file()
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("command", ["run", "plot"])
@pytest.mark.parametrize(
    ("path", "said"),
    [("missing/x.png", "does not exist"), ("x.jpeg", "must end in .png, .pdf or .svg")],
)
def test_a_bad_plot_path_is_refused_before_anything_runs(capsys, tmp_path, monkeypatch, command, path, said):
    monkeypatch.chdir(tmp_path)

    def no_run(*args, **kwargs):
        raise AssertionError("simulated despite a bad plot path")

    monkeypatch.setattr(reglab.simulation.run, "run", no_run)
    option = "--plot" if command == "run" else "--out"
    start = time.perf_counter()
    code, out, err = cli(capsys, command, "pendulum", option, path)
    assert code == 2 and out == ""
    assert err.startswith("reglab: error: ") and said in err and err.count("\n") == 1
    assert time.perf_counter() - start < 2.0
    assert list(Path(tmp_path).iterdir()) == []  # no recording, no plot


def test_plot_needs_its_out(capsys):
    code, _, err = cli(capsys, "plot", "pendulum")
    assert code == 2 and "--out" in err and err.count("\n") == 1
