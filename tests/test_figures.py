"""``reglab figures``: the thesis's figures from reglab's runs, with the numbers the runs measured."""

from __future__ import annotations

import re

import control
import numpy as np
import pytest
from matplotlib.image import imread
from reglab.analysis import lti_step_info

from reglab.cli.commands import main
from reglab.plots.thesis_figures import FIGURES

PNG = b"\x89PNG\r\n\x1a\n"
THESIS = {"3.4", "3.5", "3.9", "3.12", "3.13", "3.19-3.20"}  # the list, and the arm's reach


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    assert main(["figures", "--out", str(out)]) == 0
    return out


def test_every_figure_is_written_as_a_png(drawn):
    assert THESIS <= {f.thesis for f in FIGURES}
    assert any("furuta" in f.name for f in FIGURES)
    for fig in FIGURES:
        data = (drawn / f"{fig.name}.png").read_bytes()
        assert data.startswith(PNG)
        pixels = imread(drawn / f"{fig.name}.png")
        assert pixels.std() > 0.05, f"{fig.name} is blank"  # curves, labels or a rendered model, not one colour
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert width == round(7.5 * 110)  # A4 width at 110 dpi
        assert 300 < height < 1200


def test_the_pid_figure_quotes_the_overshoot_the_continuous_loop_has(capsys, tmp_path):
    assert main(["figures", "--out", str(tmp_path), "3.4"]) == 0
    caption = capsys.readouterr().out
    overshoot = float(re.search(r"overshoot ([0-9.]+) %", caption).group(1))
    s = control.tf("s")
    G = (10 * s + 20) / (s**3 + 5 * s**2 + 14 * s + 24)
    F = (0.711 * s**2 + 2.043 * s + 5.33) / (0.1 * s**2 + s)
    continuous = lti_step_info(control.feedback(F * G, 1)).overshoot
    # The 1 ms hold costs the sampled loop a few hundredths of a percentage point (labs/feedforward.py).
    assert overshoot == pytest.approx(continuous, abs=0.1)
    assert list(tmp_path.iterdir()) == [tmp_path / "fig-3.4-pid-alone.png"]


def test_the_observer_figure_is_python_controls_frequency_response():
    from reglab.model.registry import load_lab

    lab = load_lab("tanks")
    ctrl = lab.task.default_controller(lab.scenario(None))
    omega = np.array([1e-3, 0.1, 1.0])
    _, gains = lab.task.observer_frequency_response(omega=omega)
    K = ctrl.kalman_design.gain
    observer = control.ss(ctrl.Ad - K @ ctrl.C, np.hstack([ctrl.Bd, K]), np.eye(4), 0, ctrl.sample_time)
    response = observer.frequency_response(omega)
    # Input 2 is y1; output 0 the x1 estimate.
    np.testing.assert_allclose(gains["y1->x1"], response.complex[0, 2], rtol=1e-10)
    np.testing.assert_allclose(gains["u1->x3"], response.complex[2, 0], rtol=1e-10)


@pytest.mark.parametrize(("argv", "message"), [(["3.99"], "no figure 3.99"), ([], "is a file")])
def test_bad_input_is_one_line(argv, message, tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("")
    out = str(tmp_path / "figs") if argv else str(target)
    assert main(["figures", "--out", out, *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
