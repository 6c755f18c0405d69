"""The thesis's figures, regenerated from reglab's own runs: ``reglab figures --out DIR``.

Each figure runs the lab's scenario (nominal parameters, seed 0) and draws what the thesis's figure
shows, with the numbers reglab measures in the caption.  Where reglab differs from the thesis on purpose
(a nonlinear pendulum needs a small reference; the thesis's fig 3.9 is labelled with derivatives of the
estimates) the caption says so.  The lab pages (``docs/labs/``) show these files.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reglab.errors import ReglabError

__all__ = ["FIGURES", "ThesisFigure", "figure_names", "write_figures"]

WIDTH = 7.5  # in: fits an A4 page with margins
COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


@dataclass(frozen=True)
class ThesisFigure:
    """One regenerated figure: its file name, the thesis figure it re-makes and how it is drawn.

    ``draw`` returns the matplotlib Figure and its caption (which quotes the numbers the run measured).
    """

    name: str
    thesis: str
    title: str
    draw: Callable[[], tuple[Any, str]]


def _figure(rows: int, title: str, *, height: float = 2.1, sharex: bool = True):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(WIDTH, 0.7 + height * rows), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    figure.suptitle(title, fontsize=11)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return figure, list(axes)


def _run(lab: str, scenario: str | None = None, **kwargs: Any):
    from reglab.simulation.run import run

    return run(lab, scenario, **kwargs)


# ----------------------------------------------------------------- Lab 2: feedforward (figs 3.4, 3.5)
def _fig_3_4() -> tuple[Any, str]:
    result = _run("feedforward", "pid")
    t, traj, m = result.trajectory.time, result.trajectory, result.metrics
    figure, (ax_y, ax_u) = _figure(2, "Fig 3.4: the PID alone, u = F (r - y)")
    ax_y.plot(t, traj["reference.r"], color="k", lw=1, ls="--", label="reference r")
    ax_y.plot(t, traj["output.y"], color=COLORS[0], label="output y")
    ax_y.set_ylabel("y (-)")
    ax_y.legend(loc="lower right")
    ax_u.plot(t, traj["input.u"], color=COLORS[1], label="input u")
    ax_u.set_ylabel("u (-)")
    ax_u.set_xlabel("time (s)")
    ax_u.legend(loc="upper right")
    caption = (
        f"reglab: overshoot {m['overshoot']:.2f} %, 2 % settling {m['settling_time']:.3f} s after the step "
        "(the thesis's figure shows the overshoot, without numbers)."
    )
    return figure, caption


def _fig_3_5() -> tuple[Any, str]:
    result = _run("feedforward", "feedforward")
    t, traj, m = result.trajectory.time, result.trajectory, result.metrics
    figure, (ax_y, ax_u) = _figure(2, "Fig 3.5: reference model and feedforward, u = F (Gm r - y) + Ff r")
    ax_y.plot(t, traj["reference.r"], color="k", lw=1, ls="--", label="reference r")
    ax_y.plot(t, traj["derived.model_output"], color=COLORS[2], lw=3, alpha=0.5, label="Gm r")
    ax_y.plot(t, traj["output.y"], color=COLORS[0], label="output y")
    ax_y.set_ylabel("y (-)")
    ax_y.legend(loc="lower right")
    ax_u.plot(t, traj["input.u"], color=COLORS[1], label="u")
    ax_u.plot(t, traj["signal.feedforward"], color=COLORS[4], lw=1, ls="--", label="Ff r")
    ax_u.plot(t, traj["signal.feedback"], color=COLORS[5], lw=1, ls=":", label="F (Gm r - y)")
    ax_u.set_ylabel("u (-)")
    ax_u.set_xlabel("time (s)")
    ax_u.legend(loc="upper right")
    caption = (
        f"reglab: y stays within {m['model_error_max']:.2g} of Gm r (the sampled Ff r, 1 ms), overshoot "
        f"{m['overshoot']:.3f} %, settling {m['settling_time']:.2f} s. The input jumps to Ff's direct term, 10."
    )
    return figure, caption


# ------------------------------------------------------------------ Lab 3: pendulum (fig 3.7)
def _fig_3_7() -> tuple[Any, str]:
    result = _run("pendulum", "balance")
    t, traj, m = result.trajectory.time, result.trajectory, result.metrics
    figure, (ax_a, ax_w, ax_u) = _figure(3, "Fig 3.7: states and their estimates (inverted pendulum, LQ + Kalman)")
    ax_a.plot(t, traj["reference.theta_ref"], color="k", lw=1, ls="--", label="reference")
    ax_a.plot(t, traj["output.theta"], color="0.7", lw=0.8, label="measured theta")
    ax_a.plot(t, traj["state.theta"], color=COLORS[0], label="theta")
    ax_a.plot(t, traj["estimate.theta"], color=COLORS[1], ls="--", label="estimate")
    ax_a.set_ylabel("theta (rad)")
    ax_a.legend(loc="lower right", ncols=2)
    ax_w.plot(t, traj["state.theta_dot"], color=COLORS[0], label="theta'")
    ax_w.plot(t, traj["estimate.theta_dot"], color=COLORS[1], ls="--", label="estimate")
    ax_w.set_ylabel("theta' (rad/s)")
    ax_w.legend(loc="upper right")
    ax_u.plot(t, traj["input.torque"], color=COLORS[2], label="torque U")
    ax_u.set_ylabel("U (N m)")
    ax_u.set_xlabel("time (s)")
    ax_u.legend(loc="upper right")
    caption = (
        "The thesis steps a linear model to r = 3; reglab's pendulum is the nonlinear MuJoCo rod, started at "
        f"0.1 rad and stepped to 0.2 rad. Settling {m['settling_time']:.2f} s, velocity-estimate RMS error "
        f"{m['estimate_error_rms']:.3g} rad/s."
    )
    return figure, caption


# --------------------------------------------------------------- Lab 4: four tanks (figs 3.9, 3.12, 3.13)
def _fig_3_9() -> tuple[Any, str]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from reglab.labs.tanks import TanksLab

    lab = TanksLab()
    omega, gains = lab.task.observer_frequency_response()
    figure = Figure(figsize=(WIDTH, 5.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 2, sharex=True)
    figure.suptitle("Fig 3.9: the Kalman observer's frequency response (four tanks)", fontsize=11)
    for column, (source, unit) in enumerate((("u1", "m/V"), ("y1", "m/m"))):
        ax_m, ax_p = axes[0, column], axes[1, column]
        for i in range(4):
            g = gains[f"{source}->x{i + 1}"]
            if np.max(np.abs(g)) < 1e-12:
                continue  # no path from this input to this estimate
            label = f"x{i + 1} estimate"
            ax_m.semilogx(omega, 20 * np.log10(np.abs(g)), color=COLORS[i], label=label)
            ax_p.semilogx(omega, np.degrees(np.unwrap(np.angle(g))), color=COLORS[i], label=label)
        ax_m.set_title(f"from {'pump voltage u1' if source == 'u1' else 'measured level y1'}", fontsize=10)
        ax_m.set_ylabel(f"gain (dB, {unit})")
        ax_p.set_ylabel("phase (deg)")
        ax_p.set_xlabel("frequency (rad/s)")
        ax_m.legend(loc="lower left", fontsize=8)
        for ax in (ax_m, ax_p):
            ax.grid(True, alpha=0.3, which="both")
    caption = (
        "The observer sampled at 1 s, up to the Nyquist frequency "
        f"{omega[-1]:.2f} rad/s. Left, from a pump (what the thesis plots; its caption names the estimates' "
        f"derivatives); right, from a measured level: {20 * np.log10(abs(gains['y1->x1'][0])):.1f} dB at low "
        f"frequency, {20 * np.log10(abs(gains['y1->x1'][-1])):.1f} dB at the Nyquist frequency, a mild low-pass "
        "that filters the sensors' noise. "
        "The thesis's set is symmetric: u2 and y2 give the same curves with x1, x2 and x3, x4 swapped."
    )
    return figure, caption


def _tanks(scenario: str, number: str, title: str) -> tuple[Any, str]:
    result = _run("tanks", scenario)
    t, traj, m = result.trajectory.time, result.trajectory, result.metrics
    figure, (ax_x, ax_u) = _figure(2, f"Fig {number}: {title}")
    for i in range(4):
        ax_x.plot(t, traj[f"state.x{i + 1}"], color=COLORS[i], label=f"x{i + 1}")
    ax_x.plot(t, traj["reference.x1_ref"], color="k", lw=1, ls="--", label="reference r1 = r2")
    ax_x.set_ylabel("level (m)")
    ax_x.legend(loc="lower right", ncols=3)
    for i in range(2):
        ax_u.plot(t, traj[f"input.u{i + 1}"], color=COLORS[i], label=f"pump u{i + 1}")
    ax_u.set_ylabel("pump (V)")
    ax_u.set_xlabel("time (s)")
    ax_u.legend(loc="upper right")
    caption = (
        f"Static error of the lower levels {m['static_error']:.3g} % of r, settled (2 %) at "
        f"{m['settling_time']:.0f} s; from empty tanks, LQ + Kalman designed at x0 = 1.27421 m."
    )
    return figure, caption


def _fig_3_12() -> tuple[Any, str]:
    return _tanks("operating-point", "3.12", "r1 = r2 = 1.27421 m, the operating point: the levels converge")


def _fig_3_13() -> tuple[Any, str]:
    figure, caption = _tanks("far", "3.13", "r1 = r2 = 4 m, far from the operating point: a static error")
    return figure, caption + " The thesis calls the error 'fairly large'; it is about one percent."


# ------------------------------------------------------------------ Lab 5: the arm (figs 3.19, 3.20)
def _fig_3_19() -> tuple[Any, str]:
    result = _run("fivebar", "reach")
    t, traj, m = result.trajectory.time, result.trajectory, result.metrics
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(WIDTH, 3.6), layout="constrained")
    FigureCanvasAgg(figure)
    ax_xy, ax_e = figure.subplots(1, 2, width_ratios=[1, 1.4])
    figure.suptitle("Figs 3.19-3.20: the arm's tip swings in to the target (task-space PID through H^-1)", fontsize=11)
    for row, color in ((0, "0.6"), (len(t) - 1, COLORS[0])):
        p1 = (traj["output.x1"][row], traj["output.y1"][row])
        p2 = (traj["output.x2"][row], traj["output.y2"][row])
        tip = (traj["output.x3"][row], traj["output.y3"][row])
        for a, b in ((0.0, 0.0), p1), (p1, tip), ((0.0, 0.0), p2), (p2, tip):
            ax_xy.plot([a[0], b[0]], [a[1], b[1]], color=color, lw=3, solid_capstyle="round")
    ax_xy.plot(traj["output.x3"], traj["output.y3"], color=COLORS[1], lw=1, label="tip path")
    ax_xy.plot(traj["reference.x_ref"][-1], traj["reference.y_ref"][-1], "k+", ms=12, mew=2, label="target")
    ax_xy.set_aspect("equal")
    ax_xy.set_xlabel("x (m)")
    ax_xy.set_ylabel("y (m)")
    ax_xy.legend(loc="lower left", fontsize=8)
    ax_xy.grid(True, alpha=0.3)
    ax_e.semilogy(t, np.maximum(traj["derived.tip_error"], 1e-9), color=COLORS[0], label="tip error")
    ax_e.axhline(1e-3, color="r", ls="--", lw=1, label="1 mm")
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel("|tip - target| (m)")
    ax_e.legend(loc="upper right")
    ax_e.grid(True, alpha=0.3, which="both")
    caption = (
        f"Start (grey) and end (blue) of the reach; within 1 mm for good after {m['time_to_target']:.2f} s, "
        f"largest torque {m['peak_torque']:.0f} N m, the loop held to {m['peak_loop_violation']:.1g} m."
    )
    return figure, caption


# ------------------------------------------------------------------ Lab 6: Furuta swing-up (reglab's own)
def _fig_furuta() -> tuple[Any, str]:
    result = _run("furuta", "swingup")
    t, traj, m = result.trajectory.time, result.trajectory, result.metrics
    figure, (ax_a, ax_e, ax_u) = _figure(3, "Furuta pendulum: energy swing-up, then LQ balance")
    ax_a.plot(t, traj["derived.x2_wrapped"], color=COLORS[0], label="pendulum x2 (0: upright)")
    ax_a.plot(t, traj["state.x1"], color=COLORS[1], label="arm x1")
    ax_a.axhline(0.0, color="k", lw=0.8)
    ax_a.set_ylabel("angle (rad)")
    ax_a.legend(loc="lower right")
    ax_e.plot(t, traj["derived.E_pendulum"], color=COLORS[2], label="pendulum energy")
    ax_e.set_ylabel("energy (J)")
    ax_e.legend(loc="lower right")
    ax_u.plot(t, traj["input.drive"], color=COLORS[3], label="drive")
    mode = traj["signal.mode"]
    ax_u.fill_between(t, 0, 1, where=mode > 0.5, color="0.85", transform=ax_u.get_xaxis_transform(), label="balance")
    ax_u.set_ylabel("drive")
    ax_u.set_xlabel("time (s)")
    ax_u.legend(loc="upper right")
    caption = (
        f"Caught upright after {m['capture_time']:.2f} s and held {m['upright_hold']:.1f} s; the thesis shows no "
        "figure of the swing-up, so this one is reglab's."
    )
    return figure, caption


# ------------------------------------------------------------------------------ pictures of the models
def _picture(lab_name: str) -> Callable[[], tuple[Any, str]]:
    def draw() -> tuple[Any, str]:
        import mujoco
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from reglab.model.registry import load_lab

        lab = load_lab(lab_name)
        model = lab.model
        if model is None:
            raise ReglabError(f"lab {lab_name} has no MuJoCo model to picture")
        data = mujoco.MjData(model)
        start = lab.initial_state(lab.scenario(None))
        nq, nv = model.nq, model.nv
        data.qpos[:], data.qvel[:], data.act[:] = start[:nq], start[nq : nq + nv], start[nq + nv :]
        mujoco.mj_forward(model, data)
        try:
            renderer = mujoco.Renderer(model, 400, 640)
        except Exception as exc:  # no OpenGL context: headless without EGL, or no display
            raise ReglabError(
                f"rendering the {lab_name} model needs OpenGL ({str(exc).splitlines()[0]}); headless, run with "
                "MUJOCO_GL=egl"
            ) from None
        camera = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, camera)
        camera.azimuth, camera.elevation, scale = lab.presentation.picture_view
        # Aim at the mechanism, not at the floor: the centre and the reach of the moving bodies' geoms.
        moving = [g for g in range(model.ngeom) if model.geom_bodyid[g] > 0]
        if moving:
            centres = data.geom_xpos[moving]
            centre = centres.mean(axis=0)
            reach = float(np.max(np.linalg.norm(centres - centre, axis=1) + model.geom_rbound[moving]))
            camera.lookat[:] = centre
            camera.distance = 2.6 * reach
        camera.distance *= scale
        renderer.update_scene(data, camera)
        image = renderer.render()
        renderer.close()
        figure = Figure(figsize=(WIDTH, WIDTH * 400 / 640), layout="constrained")
        FigureCanvasAgg(figure)
        ax = figure.add_subplot()
        ax.imshow(image)
        ax.set_axis_off()
        mjcf = lab.plant.mjcf
        return figure, f"The {lab_name} model ({mjcf}) at the start of its default scenario, rendered by MuJoCo."

    return draw


_PICTURED = ("dc_motor", "pendulum", "tanks", "fivebar", "furuta", "belt_drive", "two_masses")

FIGURES: tuple[ThesisFigure, ...] = (
    ThesisFigure("fig-3.4-pid-alone", "3.4", "PID alone", _fig_3_4),
    ThesisFigure("fig-3.5-feedforward", "3.5", "reference model and feedforward", _fig_3_5),
    ThesisFigure("fig-3.7-pendulum-estimates", "3.7", "pendulum states and estimates", _fig_3_7),
    ThesisFigure("fig-3.9-tanks-observer-bode", "3.9", "four-tank observer, Bode", _fig_3_9),
    ThesisFigure("fig-3.12-tanks-operating-point", "3.12", "four tanks at the operating point", _fig_3_12),
    ThesisFigure("fig-3.13-tanks-far", "3.13", "four tanks far from the operating point", _fig_3_13),
    ThesisFigure("fig-3.19-arm-reach", "3.19-3.20", "the arm's reach", _fig_3_19),
    ThesisFigure("fig-furuta-swingup", "", "Furuta swing-up and balance", _fig_furuta),
    *(ThesisFigure(f"picture-{name}", "", f"the {name} model", _picture(name)) for name in _PICTURED),
)


def figure_names() -> list[str]:
    return [f.name for f in FIGURES]


def write_figures(
    out_dir: str | Path, names: Sequence[str] | None = None, *, progress: Callable[[str], None] | None = None
) -> dict[str, tuple[Path, str]]:
    """Draw the figures (all, or those ``names`` names) into ``out_dir`` as PNGs.

    Returns ``{name: (path, caption)}``.  ``progress`` is told each figure's name as it starts.
    """
    chosen = list(FIGURES) if not names else [f for f in FIGURES if f.name in names or f.thesis in names]
    unknown = sorted(set(names or ()) - {f.name for f in FIGURES} - {f.thesis for f in FIGURES if f.thesis})
    if unknown:
        raise ReglabError(f"no figure {', '.join(unknown)}; the figures are {', '.join(figure_names())}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ReglabError(f"--out {str(out)!r} is a file; give a folder for the figures")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReglabError(f"cannot create the folder {str(out)!r}: {exc.strerror}") from None
    written = {}
    for k, fig in enumerate(chosen, 1):
        if progress is not None:
            progress(f"figure {k}/{len(chosen)}: {fig.name}")
        figure, caption = fig.draw()
        path = out / f"{fig.name}.png"
        figure.savefig(path, dpi=110)
        written[fig.name] = (path, caption)
    return written
